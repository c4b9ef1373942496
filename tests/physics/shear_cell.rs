//! Item 8: in steady shear the top and bottom walls carry the same shear force (within 2 %),
//! and the time-averaged normal stress on the top wall equals σ_n (within 1 %). The average
//! runs over strain 1–6: the wall's damping adds c_w Δz/T to the mean force, which only a long
//! window makes small.

use granrheo_sim::{shear, RecordRequest};
use granrheo_tests::{small_packing, small_shear_spec, KeepAll, SIGMA_N_PA};

#[test]
fn steady_shear_balances_wall_forces_and_holds_sigma_n() {
    let packing = small_packing(21);
    let area = packing.lx_m * packing.ly_m;
    let rec = RecordRequest {
        sample_every_steps: 2,
        bulk_stress: false,
        ..Default::default()
    };
    let spec = small_shear_spec(0.4, 0.1, 6.0, 1, rec);
    let mut keep = KeepAll::default();
    let summary = shear(&packing, &spec, &mut keep).unwrap();
    assert!(summary.steps > 50_000);
    let steady: Vec<_> = keep.samples.iter().filter(|s| s.strain >= 1.0).collect();
    let n = steady.len() as f64;
    let mean =
        |f: &dyn Fn(&granrheo_sim::Sample) -> f64| steady.iter().map(|s| f(s)).sum::<f64>() / n;
    let top_x = mean(&|s| s.top_force_n[0]);
    let bot_x = mean(&|s| s.bottom_force_n[0]);
    let top_z = mean(&|s| s.top_force_n[2]);
    let bot_z = mean(&|s| s.bottom_force_n[2]);
    let mu = -top_x / top_z;

    eprintln!(
        "steady shear: τ_top = {:.3} Pa, τ_bottom = {:.3} Pa, σ_top = {:.3} Pa, σ_bottom = {:.3} Pa, μ_eff = {mu:.3}",
        -top_x / area,
        bot_x / area,
        top_z / area,
        -bot_z / area
    );
    assert!(
        top_x < 0.0 && bot_x > 0.0,
        "walls must be dragged back: {top_x}, {bot_x}"
    );
    assert!(
        (top_x + bot_x).abs() / top_x.abs() < 0.02,
        "shear forces {top_x} vs {bot_x}"
    );
    assert!(
        (top_z / area / SIGMA_N_PA - 1.0).abs() < 0.01,
        "normal stress {} Pa",
        top_z / area
    );
    assert!(mu > 0.2 && mu < 0.8, "μ_eff = {mu}");
}

#[test]
fn bulk_stress_agrees_with_the_walls_on_average() {
    let packing = small_packing(22);
    let area = packing.lx_m * packing.ly_m;
    let rec = RecordRequest {
        sample_every_steps: 20,
        bulk_stress: true,
        ..Default::default()
    };
    let spec = small_shear_spec(0.4, 0.1, 2.0, 1, rec);
    let mut keep = KeepAll::default();
    shear(&packing, &spec, &mut keep).unwrap();
    let steady: Vec<_> = keep.samples.iter().filter(|s| s.strain >= 0.8).collect();
    let n = steady.len() as f64;
    let szz = steady
        .iter()
        .map(|s| s.bulk_stress_pa.unwrap()[8])
        .sum::<f64>()
        / n;
    let sxz = steady
        .iter()
        .map(|s| s.bulk_stress_pa.unwrap()[2])
        .sum::<f64>()
        / n;
    let wall_z = steady.iter().map(|s| s.top_force_n[2]).sum::<f64>() / n / area;
    let wall_x = steady.iter().map(|s| s.top_force_n[0]).sum::<f64>() / n / area;
    eprintln!("bulk σ_zz = {szz:.2} Pa vs wall {wall_z:.2} Pa; bulk σ_xz = {sxz:.2} Pa vs wall {wall_x:.2} Pa");
    // Love–Weber over the gap between the walls' centre planes carries the same mean load.
    assert!((szz / wall_z - 1.0).abs() < 0.05);
    assert!((sxz / wall_x - 1.0).abs() < 0.1);
}
