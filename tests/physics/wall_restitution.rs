//! Issue 16: a mobile sphere hitting a glued wall sphere sees the contact law's restitution.
//! A glued sphere moves with its wall, so the pair's m_eff is m_i for the prescribed bottom wall
//! and m_i M_w/(m_i + M_w) for the pressure-controlled top wall; with the glued sphere's own mass
//! instead, wall contacts are damped at ≈ α/√2 (e ≈ 0.39 at α = 0.9).

use granrheo_sim::material::{resolve_alpha, sphere_mass_kg};
use granrheo_sim::{
    hertz_contact_time_s, impact, ContactLaw, ContactSpec, Impact, ImpactOutcome, ImpactPartner,
    NormalFloor, WallContactMass,
};
use granrheo_tests::contact;

const D_M: f64 = 2e-3;

/// Time step t_c/200 at impact speed `v`, t_c the Hertz time of the pair with the true reduced
/// mass (t_c ∝ m_eff^{2/5}; m_eff = m/2 for two free spheres, m for a prescribed wall, 5m/6 for
/// a top wall of M_w = 5 m), so that every partner is integrated at the same dt/t_c.
fn fine_dt(c: &ContactSpec, partner: ImpactPartner, v: f64) -> f64 {
    let law = ContactLaw::new(c, resolve_alpha(c.dissipation, c.normal_floor).unwrap());
    let m = sphere_mass_kg(&c.material, 0.5 * D_M);
    let m_eff = match partner {
        ImpactPartner::FreeSphere => 0.5 * m,
        ImpactPartner::BottomWall => m,
        ImpactPartner::TopWall { mass_kg } => m * mass_kg / (m + mass_kg),
    };
    let free = hertz_contact_time_s(&law, &c.material, 0.5 * D_M, 0.5 * D_M, v);
    free * (m_eff / (0.5 * m)).powf(0.4) / 200.0
}

fn hit(
    c: &ContactSpec,
    partner: ImpactPartner,
    mass: WallContactMass,
    vn: f64,
    vt: f64,
) -> ImpactOutcome {
    let imp = Impact {
        d_m: D_M,
        normal_speed_m_s: vn,
        tangential_speed_m_s: vt,
        dt_s: fine_dt(c, partner, vn.hypot(vt)),
    };
    impact(c, partner, mass, &imp).expect("impact ends")
}

#[test]
fn wall_restitution_bottom_wall_is_the_binary_collision_value() {
    let unclamped = contact(1e4, 0.9, NormalFloor::Unclamped, 0.0);
    let clamped = contact(1e4, 0.9, NormalFloor::ClampedAtZero, 0.0);
    for v in [0.01, 0.1, 1.0] {
        let e = hit(
            &unclamped,
            ImpactPartner::BottomWall,
            WallContactMass::Body,
            v,
            0.0,
        );
        eprintln!(
            "bottom wall, unclamped, v = {v} m/s: e = {:.5}",
            e.normal_restitution
        );
        assert!(
            (e.normal_restitution - 0.2513).abs() < 0.002,
            "{e:?} at v = {v}"
        );
        let e = hit(
            &clamped,
            ImpactPartner::BottomWall,
            WallContactMass::Body,
            v,
            0.0,
        );
        eprintln!(
            "bottom wall, clamped, v = {v} m/s: e = {:.5}",
            e.normal_restitution
        );
        assert!(
            (e.normal_restitution - 0.362).abs() < 0.003,
            "{e:?} at v = {v}"
        );
    }
    // The glued sphere's own mass under-damps the wall: the law's m/2 against the true m is
    // the body-mass law at α' = α √(1/2) ≈ 0.64 (e ≈ 0.39).
    let e = hit(
        &unclamped,
        ImpactPartner::BottomWall,
        WallContactMass::GluedSphere,
        0.1,
        0.0,
    );
    let same = hit(
        &contact(
            1e4,
            equivalent_alpha(0.9, 0.5, 1.0),
            NormalFloor::Unclamped,
            0.0,
        ),
        ImpactPartner::BottomWall,
        WallContactMass::Body,
        0.1,
        0.0,
    );
    eprintln!(
        "bottom wall, glued-sphere mass: e = {:.5}; body mass at α √(1/2): {:.5}",
        e.normal_restitution, same.normal_restitution
    );
    assert!(
        (e.normal_restitution - same.normal_restitution).abs() < 0.002,
        "{e:?} {same:?}"
    );
    assert!((e.normal_restitution - 0.39).abs() < 0.01, "{e:?}");
}

/// The Tsuji damping η_n = α √(m_eff k_n) δ^{1/4} with the law's m_eff, on a pair whose true
/// reduced mass is m_true, is the same normal impact as the law at α √(m_eff / m_true) with the
/// true mass: in δ / δ_max and t / t_c only that product appears.
fn equivalent_alpha(alpha: f64, law_m_eff: f64, true_m_eff: f64) -> f64 {
    alpha * (law_m_eff / true_m_eff).sqrt()
}

#[test]
fn wall_restitution_top_wall_uses_the_wall_body_mass() {
    let c = contact(1e4, 0.9, NormalFloor::Unclamped, 0.0);
    // M_w = 5 m_i: distinct from both m_i (m_eff = m_i/2, the glued-sphere reading) and ∞.
    let m = sphere_mass_kg(&c.material, 0.5 * D_M);
    let top = ImpactPartner::TopWall { mass_kg: 5.0 * m };
    for v in [0.01, 0.1, 1.0] {
        let e = hit(&c, top, WallContactMass::Body, v, 0.0);
        eprintln!(
            "top wall M_w = 5 m, v = {v} m/s: e = {:.5}",
            e.normal_restitution
        );
        assert!(
            (e.normal_restitution - 0.2513).abs() < 0.002,
            "{e:?} at v = {v}"
        );
        // The wall equation takes exactly the pair force: z momentum is conserved.
        assert!(
            e.momentum_change_z_kg_m_s.abs() < 1e-9 * e.momentum_z_kg_m_s.abs(),
            "{e:?}"
        );
    }
    // The glued sphere's mass gives the law m/2 where the pair's true reduced mass is 5m/6.
    let e = hit(&c, top, WallContactMass::GluedSphere, 0.1, 0.0);
    let alpha = equivalent_alpha(0.9, 0.5 * m, m * 5.0 / 6.0);
    let same = hit(
        &contact(1e4, alpha, NormalFloor::Unclamped, 0.0),
        top,
        WallContactMass::Body,
        0.1,
        0.0,
    );
    eprintln!(
        "top wall, glued-sphere mass: e = {:.5}; body mass at α = {alpha:.4}: {:.5}",
        e.normal_restitution, same.normal_restitution
    );
    assert!(
        (e.normal_restitution - same.normal_restitution).abs() < 0.002,
        "{e:?} {same:?}"
    );
    // And so clearly above the body-mass value 0.2513.
    assert!(e.normal_restitution > 0.3, "{e:?}");
}

/// A sphere on a fixed body and two equal free spheres have the same ratio of tangential to
/// normal effective mass (2/7: 1/m_t = 1/m + R²/I per free body), and η_t/η_n = √(k_t/k_n) in
/// both; so at the same v_t/v_n their normal and tangential restitutions must agree when the wall
/// contact's m_eff is the body's. (Up to the turn of the line of centres during the contact,
/// ∝ v_t t_c / d, which differs as t_c does: a slow impact keeps it below 1e-3 in e.)
#[test]
fn wall_restitution_oblique_impact_has_the_binary_tangential_damping() {
    for mu_p in [0.4, 10.0] {
        let c = contact(1e4, 0.9, NormalFloor::Unclamped, mu_p);
        for ratio in [0.1, 0.5, 2.0] {
            let (vn, vt) = (0.01, 0.01 * ratio);
            let free = hit(&c, ImpactPartner::FreeSphere, WallContactMass::Body, vn, vt);
            let wall = hit(&c, ImpactPartner::BottomWall, WallContactMass::Body, vn, vt);
            let glued = hit(
                &c,
                ImpactPartner::BottomWall,
                WallContactMass::GluedSphere,
                vn,
                vt,
            );
            eprintln!(
                "μ_p = {mu_p}, v_t/v_n = {ratio}: e_n free {:.4} wall {:.4} glued {:.4}; e_t free {:.4} wall {:.4} glued {:.4}",
                free.normal_restitution,
                wall.normal_restitution,
                glued.normal_restitution,
                free.tangential_restitution,
                wall.tangential_restitution,
                glued.tangential_restitution
            );
            assert!(
                (wall.normal_restitution - free.normal_restitution).abs() < 1e-3,
                "{wall:?} vs {free:?}"
            );
            assert!(
                (wall.tangential_restitution - free.tangential_restitution).abs() < 1e-3,
                "{wall:?} vs {free:?}"
            );
            // The glued sphere's own mass damps the wall contact less in both directions.
            assert!(glued.normal_restitution > free.normal_restitution + 0.1);
        }
    }
}
