//! The time-step bound that validation enforces is below the measured divergence of the stuck
//! tangential oscillator, and the oscillator does diverge a little above the measured point.

use granrheo_sim::validate::TANGENTIAL_STABILITY_TABLE;
use granrheo_sim::{
    max_stable_dt_fraction, rayleigh_time_s, ContactLaw, NormalFloor, SphereKind, SphereState,
    System, SystemConfig, TopWallMode,
};
use granrheo_tests::contact;

/// A sphere squeezed between a bottom and a top glued sphere at overlap q d on each side,
/// sticking (μ_p = 1000, far beyond what validation allows, so it never slips), nudged tangentially; true when it diverges within 20 000 steps.
fn diverges(q: f64, dt_fraction: f64, alpha: f64) -> bool {
    let c = contact(1e4, alpha, NormalFloor::Unclamped, 1e3);
    let (d, r) = (2e-3, 1e-3);
    let gap = 2.0 * d - 2.0 * q * d;
    let l = 10.0 * d;
    let sp = |tag, kind, z, vx| SphereState {
        tag,
        kind,
        radius_m: r,
        pos_m: [l / 2.0, l / 2.0, z],
        vel_m_s: [vx, 0.0, 0.0],
        omega_rad_s: [0.0; 3],
    };
    let spheres = [
        sp(0, SphereKind::BottomWall, 0.0, 0.0),
        sp(1, SphereKind::Mobile, 0.5 * gap, 1e-4),
        sp(2, SphereKind::TopWall, gap, 0.0),
    ];
    let cfg = SystemConfig {
        lx_m: l,
        ly_m: l,
        material: c.material,
        law: ContactLaw::new(&c, alpha),
        dt_s: dt_fraction * rayleigh_time_s(&c.material, d),
        skin_m: 0.25e-3,
        threads: 1,
        max_overlap_fraction: 0.5,
        kinetic_energy_limit_j: f64::INFINITY,
        wall_speed_m_s: 0.0,
        top_wall: TopWallMode::Fixed,
        z_bottom_m: 0.0,
        z_top_m: gap,
        top_wall_vz_m_s: 0.0,
    };
    let mut s = System::new(cfg, &spheres).unwrap();
    for _ in 0..200 {
        if s.advance(100).is_err() {
            return true;
        }
        let v = s.spheres(false)[1].vel_m_s;
        if (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt() > 1.0 {
            return true;
        }
    }
    false
}

#[test]
fn tangential_mode_bound_is_measured_and_enforced_with_margin() {
    for &(alpha, c) in TANGENTIAL_STABILITY_TABLE
        .iter()
        .filter(|e| e.0 == 0.0 || e.0 == 0.9 || e.0 == 2.2)
    {
        for q in [0.02f64, 0.1] {
            let measured = c / q.sqrt().sqrt();
            assert!(
                !diverges(q, 0.97 * measured, alpha),
                "α = {alpha}, q = {q}: stable just below {measured}"
            );
            assert!(
                diverges(q, 1.1 * measured, alpha),
                "α = {alpha}, q = {q}: diverges above {measured}"
            );
            let bound = max_stable_dt_fraction(alpha, q);
            assert!(bound < measured && !diverges(q, bound, alpha));
        }
    }
}
