//! Long-run drift (issue 11): an elastic gas over 10⁶ steps keeps its energy, with the drift
//! stated and its order in dt measured; a 50-strain steady shear has no secular drift in σ_n,
//! H or μ_eff by a trend test on its block means.
//!
//! Measured (16 Dec): the gas's largest |ΔE|/E over 10⁶ steps at dt = 0.2 t_R is 5.5e-5, its
//! secular drift +3.7e-6; at 0.1 t_R over the same time 7.1e-6 and −1.0e-6: the largest error
//! falls as dt^2.95 (collisions dominate it; velocity Verlet's bound is O(dt²)). In the shear
//! cell H is the slowest signal: per-strain block means are correlated over several strains
//! (their trend t reads −3.2 on 45 blocks), so the test uses 5-strain blocks (t = −1.9 for H:
//! 9 blocks scatter ±1 % about the mean with no significant trend).

use granrheo_analysis::blocks::drift_t;
use granrheo_sim::{shear, NormalFloor, RecordRequest, System};
use granrheo_tests::{contact, gas_config, random_gas, small_packing, small_shear_spec, KeepAll};

/// Energy error of the elastic frictionless gas over `steps` steps at `dt_fraction`: the
/// largest |E − E₀|/E₀ and the secular drift, the least-squares slope of (E − E₀)/E₀ against
/// time times the run's duration (so the two are comparable); and the most contacts seen.
fn energy_error(dt_fraction: f64, steps: u64) -> (f64, f64, u64) {
    let c = contact(1e4, 0.0, NormalFloor::Unclamped, 0.0);
    let l = 25e-3;
    let spheres = random_gas(5, 100, l, 1.0e-3, 0.05, 0.0, 0.0);
    let mut sys = System::new(gas_config(&c, l, dt_fraction, 1), &spheres).unwrap();
    let total = |s: &System| {
        let (t, r) = s.kinetic_energy_j();
        t + r + s.normal_elastic_energy_j()
    };
    let e0 = total(&sys);
    let (mut worst, mut contacts) = (0.0f64, 0);
    let chunk = 500;
    let mut errors = Vec::new();
    for _ in 0..steps / chunk {
        sys.advance(chunk).unwrap();
        contacts = contacts.max(sys.contact_stats().0);
        let e = (total(&sys) - e0) / e0;
        worst = worst.max(e.abs());
        errors.push(e);
    }
    let n = errors.len() as f64;
    let k_mean = (n - 1.0) / 2.0;
    let e_mean = errors.iter().sum::<f64>() / n;
    let (mut sxy, mut sxx) = (0.0, 0.0);
    for (k, e) in errors.iter().enumerate() {
        sxy += (k as f64 - k_mean) * (e - e_mean);
        sxx += (k as f64 - k_mean).powi(2);
    }
    let drift = sxy / sxx * n;
    (worst, drift, contacts)
}

#[test]
fn elastic_gas_keeps_its_energy_over_a_million_steps() {
    let (err, drift, contacts) = energy_error(0.2, 1_000_000);
    let (err_half, drift_half, _) = energy_error(0.1, 2_000_000);
    let order = (err / err_half).log2();
    eprintln!(
        "10⁶ steps at dt = 0.2 t_R: max |ΔE|/E = {err:.3e}, secular drift {drift:+.3e}; \
         the same time at 0.1 t_R: {err_half:.3e}, drift {drift_half:+.3e}; order of the max error ≈ {order:.2}"
    );
    assert!(contacts > 0);
    assert!(err < 1e-4, "relative energy error {err:e} over 10⁶ steps");
    assert!(drift.abs() < 1e-4, "secular drift {drift:e} over 10⁶ steps");
    assert!(
        (1.8..=3.5).contains(&order),
        "at least second order in dt (velocity Verlet); measured {order:.2}"
    );
}

#[test]
fn fifty_strains_of_steady_shear_have_no_secular_drift() {
    let packing = small_packing(11);
    let rec = RecordRequest {
        sample_every_steps: 200,
        ..RecordRequest::default()
    };
    let mut keep = KeepAll::default();
    shear(
        &packing,
        &small_shear_spec(0.4, 0.3, 50.0, 1, rec),
        &mut keep,
    )
    .unwrap();
    let area = packing.lx_m * packing.ly_m;
    // 5-strain block means after 5 strains of transient (H stays correlated over several
    // strains: shorter blocks are not independent and overstate the trend).
    let mut blocks: Vec<[f64; 3]> = Vec::new();
    for first in (5..50).step_by(5) {
        let inside: Vec<&granrheo_sim::Sample> = keep
            .samples
            .iter()
            .filter(|s| s.strain >= first as f64 && s.strain < first as f64 + 5.0)
            .collect();
        let m = |f: &dyn Fn(&granrheo_sim::Sample) -> f64| {
            inside.iter().map(|s| f(s)).sum::<f64>() / inside.len() as f64
        };
        blocks.push([
            m(&|s| s.top_force_n[2] / area),
            m(&|s| s.height_m),
            m(&|s| -s.top_force_n[0] / s.top_force_n[2]),
        ]);
    }
    assert_eq!(blocks.len(), 9);
    for (k, name) in ["σ_n", "H", "μ_eff"].iter().enumerate() {
        let y: Vec<f64> = blocks.iter().map(|b| b[k]).collect();
        let t = drift_t(&y);
        let mean = y.iter().sum::<f64>() / y.len() as f64;
        eprintln!("{name}: mean {mean:.5e} over strains 5–50, trend t = {t:+.2} on 9 blocks");
        assert!(t.abs() < 3.0, "{name} drifts: t = {t:.2}");
    }
}
