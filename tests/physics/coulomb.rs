//! Item 3: Coulomb sliding and sticking of the tangential spring, on the contact kernel.

use granrheo_sim::contact::{pair_force, PairKinematics};
use granrheo_sim::material::sphere_mass_kg;
use granrheo_sim::{ContactLaw, NormalFloor};
use granrheo_tests::contact;

fn setup(mu: f64) -> (ContactLaw, f64, f64, f64) {
    let c = contact(1e4, 0.9, NormalFloor::Unclamped, mu);
    let law = ContactLaw::new(&c, 0.9);
    let m = sphere_mass_kg(&c.material, 1e-3);
    // A mobile sphere pressed on a (heavier) wall sphere.
    let (k_n, eta_n) = law.pair_constants(1e-3, 1.2e-3, m, 10.0 * m);
    (law, k_n, eta_n, 1e-6)
}

fn kin(delta: f64, v_t: [f64; 3]) -> PairKinematics {
    PairKinematics {
        branch: [0.0, 0.0, 2.2e-3 - delta],
        r_i: 1e-3,
        r_j: 1.2e-3,
        v_rel: v_t,
        omega_i: [0.0; 3],
        omega_j: [0.0; 3],
    }
}

#[test]
fn dragged_sphere_slides_at_mu_times_normal_force() {
    let (law, k_n, eta_n, dt) = setup(0.4);
    let delta = 2e-5;
    let f_n_expected = k_n * delta * delta.sqrt();
    let mut xi = [0.0; 3];
    let mut slid = 0;
    for step in 0..20_000 {
        // Drag along a direction that turns slowly, so the spring must follow it.
        let a = step as f64 * 1e-4;
        let f = pair_force(
            &law,
            k_n,
            eta_n,
            &kin(delta, [1e-2 * a.cos(), 1e-2 * a.sin(), 0.0]),
            &mut xi,
            dt,
            true,
        );
        assert!((f.f_n - f_n_expected).abs() <= 1e-12 * f_n_expected);
        let ft = (f.f_t[0].powi(2) + f.f_t[1].powi(2) + f.f_t[2].powi(2)).sqrt();
        assert!(ft <= 0.4 * f.f_n * (1.0 + 1e-12));
        if step > 2000 {
            assert!(
                (ft / (0.4 * f.f_n) - 1.0).abs() < 1e-9,
                "sliding |F_t| = {ft}, μ F_n = {}",
                0.4 * f.f_n
            );
            // F_t opposes the sliding velocity.
            assert!(f.f_t[0] * a.cos() + f.f_t[1] * a.sin() < 0.0);
            slid += 1;
        }
        // The spring stays in the tangent plane.
        assert!(xi[2].abs() < 1e-18);
    }
    assert!(slid > 0);
}

#[test]
fn below_threshold_the_contact_sticks_with_the_spring_force() {
    let (law, k_n, eta_n, dt) = setup(0.4);
    let delta = 2e-5;
    let f_n = k_n * delta * delta.sqrt();
    let k_t = law.kt_over_kn * k_n * delta.sqrt();
    // Displace by 10 % of the sliding threshold, then hold still.
    let threshold = 0.4 * f_n / k_t;
    let steps = 100;
    let v = 0.1 * threshold / (steps as f64 * dt);
    let mut xi = [0.0; 3];
    for _ in 0..steps {
        pair_force(
            &law,
            k_n,
            eta_n,
            &kin(delta, [v, 0.0, 0.0]),
            &mut xi,
            dt,
            true,
        );
    }
    let disp = v * dt * steps as f64;
    assert!(
        (xi[0] / disp - 1.0).abs() < 1e-12,
        "spring {} vs displacement {disp}",
        xi[0]
    );
    for _ in 0..1000 {
        let f = pair_force(&law, k_n, eta_n, &kin(delta, [0.0; 3]), &mut xi, dt, true);
        let expected = -k_t * xi[0];
        assert!((f.f_t[0] / expected - 1.0).abs() < 1e-12);
        assert!(
            (xi[0] / disp - 1.0).abs() < 1e-12,
            "stuck spring must not relax"
        );
        assert!(f.f_t[0].abs() < 0.4 * f_n);
    }
}

#[test]
fn frictionless_contact_has_no_tangential_force_or_torque() {
    let (law, k_n, eta_n, dt) = setup(0.0);
    let mut xi = [0.0; 3];
    let f = pair_force(
        &law,
        k_n,
        eta_n,
        &kin(2e-5, [1e-2, 3e-3, 0.0]),
        &mut xi,
        dt,
        false,
    );
    assert_eq!(f.f_t, [0.0; 3]);
    assert_eq!(f.torque_per_radius, [0.0; 3]);
    assert_eq!(xi, [0.0; 3]);
}
