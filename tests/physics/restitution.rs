//! Item 2: restitution of the Tsuji law, unclamped and clamped, speed independence, e as input,
//! and e at the production time step.

use granrheo_sim::{
    alpha_from_restitution, binary_collision, hertz_contact_time_s, measure_restitution,
    restitution_from_alpha, restitution_from_alpha_ode, ContactLaw, ContactSpec, Dissipation,
    NormalFloor,
};
use granrheo_tests::contact;

fn e_at_fine_dt(c: &ContactSpec, v: f64) -> f64 {
    let alpha = granrheo_sim::material::resolve_alpha(c.dissipation, c.normal_floor).unwrap();
    let law = ContactLaw::new(c, alpha);
    let t_c = hertz_contact_time_s(&law, &c.material, 1e-3, 1e-3, v);
    binary_collision(c, 2e-3, v, t_c / 400.0)
        .unwrap()
        .restitution
}

#[test]
fn unclamped_alpha_09_gives_0_2513_at_every_speed() {
    let c = contact(1e4, 0.9, NormalFloor::Unclamped, 0.0);
    for v in [0.01, 0.1, 1.0, 10.0] {
        let e = e_at_fine_dt(&c, v);
        eprintln!("unclamped α = 0.9, v = {v} m/s: e = {e:.5}");
        assert!((e - 0.2513).abs() < 0.002, "e = {e} at v = {v}");
    }
    assert!((restitution_from_alpha(0.9) - 0.2513).abs() < 1e-4);
    assert!(
        (restitution_from_alpha_ode(0.9, NormalFloor::Unclamped) - restitution_from_alpha(0.9))
            .abs()
            < 1e-5
    );
}

#[test]
fn clamped_alpha_09_gives_about_0_362_at_every_speed() {
    let c = contact(1e4, 0.9, NormalFloor::ClampedAtZero, 0.0);
    for v in [0.01, 0.1, 1.0, 10.0] {
        let e = e_at_fine_dt(&c, v);
        eprintln!("clamped α = 0.9, v = {v} m/s: e = {e:.5}");
        assert!((e - 0.362).abs() < 0.003, "e = {e} at v = {v}");
    }
    let ode = restitution_from_alpha_ode(0.9, NormalFloor::ClampedAtZero);
    assert!((ode - 0.3617).abs() < 5e-4, "ODE clamped e = {ode}");
}

#[test]
fn restitution_given_as_input_is_reproduced() {
    for (floor, targets) in [
        (NormalFloor::Unclamped, [0.1, 0.2, 0.5, 0.8]),
        (NormalFloor::ClampedAtZero, [0.4, 0.5, 0.7, 0.9]),
    ] {
        for e_target in targets {
            let c = ContactSpec {
                dissipation: Dissipation::Restitution(e_target),
                ..contact(1e4, 0.0, floor, 0.0)
            };
            let e = e_at_fine_dt(&c, 0.1);
            let alpha = alpha_from_restitution(e_target, floor).unwrap();
            eprintln!("{floor:?}: e target {e_target} -> α = {alpha:.5}, measured e = {e:.5}");
            assert!(
                (e - e_target).abs() < 0.002,
                "{floor:?}: target {e_target}, measured {e}"
            );
        }
    }
}

#[test]
fn production_time_step_lowers_restitution_slightly() {
    let c = contact(1e4, 0.9, NormalFloor::Unclamped, 0.0);
    let fine = measure_restitution(&c, 2e-3, 0.002);
    let prod = measure_restitution(&c, 2e-3, 0.2);
    let cl = contact(1e4, 0.9, NormalFloor::ClampedAtZero, 0.0);
    let prod_cl = measure_restitution(&cl, 2e-3, 0.2);
    eprintln!("e(α=0.9, unclamped): dt = 0.002 t_R → {fine:.4}, dt = 0.2 t_R → {prod:.4}; clamped at 0.2 t_R → {prod_cl:.4}");
    assert!((fine - 0.2513).abs() < 0.002);
    // The lowering is first order in dt (22 Dec: e = 0.2488, 0.2459, 0.2401 unclamped and
    // 0.3598, 0.3579, 0.3539 clamped at 0.05, 0.1, 0.2 t_R): each doubling of dt doubles the
    // drop, so the production value is the first-order extrapolation from the two finer
    // steps, and the report's measured e (at the production dt) is ≈ 0.012 below the
    // fine-dt value for α = 0.9.
    for (law, at_prod) in [(&c, prod), (&cl, prod_cl)] {
        let e05 = measure_restitution(law, 2e-3, 0.05);
        let e10 = measure_restitution(law, 2e-3, 0.1);
        let ratio = (e10 - at_prod) / (e05 - e10);
        assert!(
            (1.8..2.3).contains(&ratio),
            "drop ratio {ratio}: not first order"
        );
        let extrapolated = e10 - 2.0 * (e05 - e10);
        assert!(
            (at_prod - extrapolated).abs() < 5e-4,
            "production-dt e = {at_prod}, first-order extrapolation {extrapolated}"
        );
    }
    assert!(
        (prod - (fine - 0.012)).abs() < 0.002,
        "production-dt e = {prod}"
    );
}
