//! The contact law against the paper's Table 1 and Eq. 1 from first principles (E, ν, ρ and the
//! radii, never the law's own fields): k_n, k_t, η_n, η_t, the normal and tangential forces;
//! the spring's turn with the contact normal; the torques' sign and the pair's angular
//! momentum balance.

use granrheo_sim::contact::{pair_force, PairForce, PairKinematics};
use granrheo_sim::material::sphere_mass_kg;
use granrheo_sim::{ContactLaw, NormalFloor};
use granrheo_tests::contact;

const R_I: f64 = 1.0e-3;
const R_J: f64 = 1.2e-3;
const DT: f64 = 1e-7;

/// Table 1 for two spheres of one material: (k_n, k_t, m_eff), from E, ν and ρ.
fn table_1(youngs_pa: f64, poisson: f64, m_i: f64, m_j: f64) -> (f64, f64, f64) {
    let e_eff = 1.0 / (2.0 * (1.0 - poisson * poisson) / youngs_pa);
    let g = youngs_pa / (2.0 * (1.0 + poisson));
    let g_eff = 1.0 / (1.0 / g + 1.0 / g);
    let r_eff = 1.0 / (1.0 / R_I + 1.0 / R_J);
    let m_eff = 1.0 / (1.0 / m_i + 1.0 / m_j);
    (
        4.0 / 3.0 * r_eff.sqrt() * e_eff,
        8.0 * r_eff.sqrt() * g_eff,
        m_eff,
    )
}

/// Sphere i above sphere j along `n` (unit), overlapping by `delta`.
fn kin(n: [f64; 3], delta: f64, v_rel: [f64; 3], omega_i: [f64; 3]) -> PairKinematics {
    let d = R_I + R_J - delta;
    PairKinematics {
        branch: n.map(|c| c * d),
        r_i: R_I,
        r_j: R_J,
        v_rel,
        omega_i,
        omega_j: [0.0; 3],
    }
}

/// One frictional step of `law` on the pair (radii R_I, R_J; masses `m`), with the law's own
/// k_n and η_n for it.
fn step(law: &ContactLaw, m: (f64, f64), k: &PairKinematics, xi: &mut [f64; 3]) -> PairForce {
    let (k_n, eta_n) = law.pair_constants(R_I, R_J, m.0, m.1);
    pair_force(law, k_n, eta_n, k, xi, DT, true)
}

fn close(a: f64, b: f64, rel: f64) -> bool {
    (a - b).abs() <= rel * b.abs().max(1e-300)
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

#[test]
fn stiffnesses_damping_and_forces_are_the_papers_table_1_and_eq_1() {
    let alpha = 0.9;
    let c = contact(1e4, alpha, NormalFloor::Unclamped, 0.4);
    let (m_i, m_j) = (
        sphere_mass_kg(&c.material, R_I),
        sphere_mass_kg(&c.material, R_J),
    );
    let (k_n, k_t, m_eff) = table_1(c.material.youngs_pa, c.material.poisson, m_i, m_j);
    let (eta_n, eta_t) = (alpha * (m_eff * k_n).sqrt(), alpha * (m_eff * k_t).sqrt());
    let law = ContactLaw::new(&c, alpha);
    let (law_k_n, law_eta_n) = law.pair_constants(R_I, R_J, m_i, m_j);
    assert!(close(law_k_n, k_n, 1e-14), "k_n {law_k_n} vs {k_n}");
    assert!(close(law_eta_n, eta_n, 1e-14), "η_n {law_eta_n} vs {eta_n}");

    let delta = 1e-5;
    // Normal: approaching at u (δ̇ = u > 0): F_n = k_n δ^1.5 + η_n δ^0.25 u, repulsive.
    let u = 0.05;
    let mut xi = [0.0; 3];
    let f = step(
        &law,
        (m_i, m_j),
        &kin([0.0, 0.0, 1.0], delta, [0.0, 0.0, -u], [0.0; 3]),
        &mut xi,
    );
    let f_n = k_n * delta.powf(1.5) + eta_n * delta.powf(0.25) * u;
    assert!(close(f.f_n, f_n, 1e-12), "F_n {} vs {f_n}", f.f_n);
    assert!(close(f.force_on_i[2], f_n, 1e-12));

    // Tangential, undamped: one step at v_t from a relaxed spring leaves ξ = v_t dt and
    // F_t = −k_t δ^0.5 ξ.
    let undamped = ContactLaw::new(&c, 0.0);
    let v_t = 0.02;
    let mut xi = [0.0; 3];
    let f = step(
        &undamped,
        (m_i, m_j),
        &kin([0.0, 0.0, 1.0], delta, [v_t, 0.0, 0.0], [0.0; 3]),
        &mut xi,
    );
    assert!(close(xi[0], v_t * DT, 1e-12), "ξ {xi:?}");
    let f_t = -k_t * delta.sqrt() * v_t * DT;
    assert!(close(f.f_t[0], f_t, 1e-12), "F_t {} vs {f_t}", f.f_t[0]);

    // Tangential, damped: F_t = −k_t δ^0.5 ξ − η_t δ^0.25 v_t (below the Coulomb cap).
    let mut xi = [0.0; 3];
    let f = step(
        &law,
        (m_i, m_j),
        &kin([0.0, 0.0, 1.0], delta, [v_t, 0.0, 0.0], [0.0; 3]),
        &mut xi,
    );
    let f_t = -k_t * delta.sqrt() * v_t * DT - eta_t * delta.powf(0.25) * v_t;
    assert!(f_t.abs() < 0.4 * f.f_n, "the check must sit below the cap");
    assert!(close(f.f_t[0], f_t, 1e-12), "F_t {} vs {f_t}", f.f_t[0]);
}

/// When the contact normal turns, the spring is carried into the new tangent plane at its old
/// length (no tangential force appears or vanishes from the turn alone).
#[test]
fn the_spring_turns_with_the_contact_normal_at_its_length() {
    let c = contact(1e4, 0.0, NormalFloor::Unclamped, 0.4);
    let law = ContactLaw::new(&c, 0.0);
    let m = sphere_mass_kg(&c.material, R_I);
    let k_n = law.pair_constants(R_I, R_J, m, m).0;
    let delta = 1e-5;
    let s = 2e-8;
    for theta in [1e-3f64, 0.05, 0.3] {
        let mut xi = [s, 0.0, 0.0];
        let n = [theta.sin(), 0.0, theta.cos()];
        let f = step(&law, (m, m), &kin(n, delta, [0.0; 3], [0.0; 3]), &mut xi);
        let along_n = xi[0] * n[0] + xi[1] * n[1] + xi[2] * n[2];
        let len = (xi[0] * xi[0] + xi[1] * xi[1] + xi[2] * xi[2]).sqrt();
        assert!(along_n.abs() < 1e-12 * s, "θ = {theta}: ξ·n = {along_n}");
        assert!(close(len, s, 1e-12), "θ = {theta}: |ξ| = {len}");
        // It stays in the plane of the turn, pointing the way it did.
        assert!(xi[1] == 0.0 && xi[0] > 0.0, "θ = {theta}: ξ = {xi:?}");
        let ft = f.f_t.iter().map(|x| x * x).sum::<f64>().sqrt();
        assert!(close(ft, law.kt_over_kn * k_n * delta.sqrt() * s, 1e-12));
    }
}

/// A sphere spinning on another: the tangential force opposes the contact point's velocity,
/// each sphere's torque is −R n × F_t and slows its own spin, and the pair's angular momentum
/// about any point changes only by −δ n × F_t (the force acts at each sphere's own surface
/// point, δ apart).
#[test]
fn torques_oppose_the_spin_and_balance_the_pairs_angular_momentum() {
    let c = contact(1e4, 0.9, NormalFloor::Unclamped, 0.4);
    let law = ContactLaw::new(&c, 0.9);
    let m = sphere_mass_kg(&c.material, R_I);
    let delta = 1e-5;
    let omega = [0.0, 30.0, 0.0];
    let n = [0.0, 0.0, 1.0];
    let mut xi = [0.0; 3];
    let k = kin(n, delta, [0.0; 3], omega);
    let f = step(&law, (m, m), &k, &mut xi);
    // Contact point velocity of i relative to j: −R_i ω_i × n, along −x here.
    let v_c = cross(omega, n).map(|x| -R_I * x);
    assert!(v_c[0] < 0.0);
    assert!(f.f_t[0] > 0.0, "F_t opposes v_c: {:?}", f.f_t);
    let tau_pr = cross(n, f.f_t).map(|x| -x);
    for (got, want) in f.torque_per_radius.iter().zip(tau_pr) {
        assert!((got - want).abs() <= 1e-15 * f.f_t[0].abs());
    }
    let tau_i = f.torque_per_radius.map(|x| R_I * x);
    let tau_j = f.torque_per_radius.map(|x| R_J * x);
    assert!(
        tau_i[0] * omega[0] + tau_i[1] * omega[1] + tau_i[2] * omega[2] < 0.0,
        "the torque slows i's spin"
    );
    // dL/dt about the origin: r_i × F + r_j × (−F) + τ_i + τ_j = b × F + τ_i + τ_j.
    let b_x_f = cross(k.branch, f.force_on_i);
    let expected = cross(n, f.f_t).map(|x| -delta * x);
    for a in 0..3 {
        let got = b_x_f[a] + tau_i[a] + tau_j[a];
        assert!(
            (got - expected[a]).abs() <= 1e-9 * (R_I * f.f_t[0]).abs(),
            "component {a}: {got} vs {}",
            expected[a]
        );
    }
}
