//! Item 5: an elastic frictionless gas (α = 0, μ_p = 0) conserves total energy (kinetic +
//! Hertz elastic) within 1e-4 relative over 1e5 steps at the default dt; the drift order in dt
//! is reported. Speeds up to 0.05 m/s, the scale of the velocity fluctuations in the shear cell.

use granrheo_sim::{NormalFloor, System};
use granrheo_tests::{contact, gas_config, random_gas};

fn max_energy_error(dt_fraction: f64, steps: u64) -> (f64, u64) {
    let c = contact(1e4, 0.0, NormalFloor::Unclamped, 0.0);
    let l = 25e-3;
    let spheres = random_gas(5, 100, l, 1.0e-3, 0.05, 0.0, 0.0);
    let mut sys = System::new(gas_config(&c, l, dt_fraction, 1), &spheres).unwrap();
    let total = |s: &System| {
        let (t, r) = s.kinetic_energy_j();
        t + r + s.normal_elastic_energy_j()
    };
    let e0 = total(&sys);
    let mut worst = 0.0f64;
    let mut contacts = 0;
    let chunk = 50;
    for _ in 0..steps / chunk {
        sys.advance(chunk).unwrap();
        contacts = contacts.max(sys.contact_stats().0);
        worst = worst.max((total(&sys) - e0).abs() / e0);
    }
    (worst, contacts)
}

#[test]
fn elastic_gas_conserves_energy_over_1e5_steps() {
    let (err, contacts) = max_energy_error(0.2, 100_000);
    let (err_half, _) = max_energy_error(0.1, 200_000);
    eprintln!(
        "energy error over the same time: dt = 0.2 t_R → {err:.3e}, dt = 0.1 t_R → {err_half:.3e}, order ≈ {:.2}",
        (err / err_half).log2()
    );
    assert!(contacts > 0);
    assert!(err < 1e-4, "relative energy error {err:e}");
    assert!(
        err_half < err,
        "halving dt must reduce the error ({err_half:e} vs {err:e})"
    );
}
