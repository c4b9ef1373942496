//! Item 5 and issue 11: an elastic frictionless gas (α = 0, μ_p = 0) keeps its total energy
//! (kinetic + Hertz elastic) over 10⁶ steps, with the secular drift stated and the order of the
//! error in dt measured. Speeds up to 0.05 m/s, the scale of the velocity fluctuations in the
//! shear cell.
//!
//! Measured (16 Dec): the largest |ΔE|/E over 10⁶ steps at dt = 0.2 t_R is 5.5e-5, the secular
//! drift +3.7e-6; at 0.1 t_R over the same time 7.1e-6 and −1.0e-6: the largest error falls as
//! dt^2.95 (collisions dominate it; velocity Verlet's bound is O(dt²)).

use granrheo_sim::{NormalFloor, System};
use granrheo_tests::{contact, gas_config, random_gas};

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
