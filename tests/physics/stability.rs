//! The time-step bound that validation enforces is below the measured divergence of the stuck
//! tangential oscillator, and the oscillator does diverge a little above the measured point.

use granrheo_sim::stability::stuck_contact_diverges;
use granrheo_sim::validate::TANGENTIAL_STABILITY_TABLE;
use granrheo_sim::{max_stable_dt_fraction, NormalFloor};
use granrheo_tests::contact;

/// The stuck-contact probe of `granrheo_sim::stability` with μ_p = 1000 (far beyond what
/// validation allows, so it never slips); true when it diverges within 20 000 steps.
fn diverges(q: f64, dt_fraction: f64, alpha: f64) -> bool {
    let c = contact(1e4, alpha, NormalFloor::Unclamped, 1e3);
    stuck_contact_diverges(&c, alpha, q, dt_fraction)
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

/// The friction bound of validation (sim::validate::FRICTION_STABILITY_TABLE) is below the
/// measured divergence of the sheared probe cell, and the cell does diverge a little above the
/// table value, at the κ it was measured at (1e4) and at the κ the scaling carries it to (1e3).
#[test]
fn friction_bound_is_measured_and_enforced_with_margin() {
    use granrheo_sim::max_stable_dt_fraction_friction;
    use granrheo_sim::stability::{sheared_cell_survives, stability_cell_packing};
    for (kappa, q) in [(1e3, 0.05), (1e4, 0.01)] {
        let packing = stability_cell_packing(kappa).expect("packing");
        for mu_p in [2.0, 10.0] {
            let bound = max_stable_dt_fraction_friction(mu_p, kappa);
            let measured = bound / granrheo_sim::validate::STABILITY_SAFETY;
            assert!(
                sheared_cell_survives(&packing, kappa, q, mu_p, bound),
                "κ = {kappa}, μ_p = {mu_p}: unstable at the bound {bound}"
            );
            assert!(
                !sheared_cell_survives(&packing, kappa, q, mu_p, 1.15 * measured),
                "κ = {kappa}, μ_p = {mu_p}: stable at 1.15 × the table's {measured}"
            );
        }
    }
    // Below μ_p = 1 the squeezed-sphere bound is the one that applies.
    assert!(max_stable_dt_fraction_friction(1.0, 1e4).is_infinite());
    assert!(max_stable_dt_fraction_friction(0.4, 1e3).is_infinite());
}

/// A stability-map point either runs with every sample finite or stops with the guard's typed
/// error, never a NaN (docs/stability-map.md): both ends at κ = 1e3, μ_p = 10.
#[test]
fn stability_map_points_are_stable_or_stopped_with_a_typed_error() {
    use granrheo_sim::stability::{map_packing, map_point, MapCell, MapOutcome};
    let cell = MapCell {
        kappa: 1e3,
        sigma_n_pa: 100.0,
        d_min_m: 2.0e-3,
        d_max_m: 2.5e-3,
    };
    let packing = map_packing(&cell).unwrap();
    match map_point(&packing, &cell, 10.0, 0.1, 1.0) {
        MapOutcome::Stable { max_overlap_d } => {
            assert!(
                max_overlap_d > 0.0 && max_overlap_d < 0.1,
                "{max_overlap_d}"
            )
        }
        other => panic!("dt 0.1 at μ_p = 10, κ = 1e3 must be stable: {other:?}"),
    }
    match map_point(&packing, &cell, 10.0, 0.5, 1.0) {
        MapOutcome::Stopped(granrheo_sim::SimError::Unstable { quantity, .. }) => {
            assert_eq!(quantity, "overlap/diameter")
        }
        other => panic!("dt 0.5 at μ_p = 10 must trip the guard: {other:?}"),
    }
}
