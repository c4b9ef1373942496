//! Long-run drift (issue 11): a 50-strain steady shear has no secular drift in σ_n, H or μ_eff
//! by a trend test on its block means (the elastic gas's 10⁶ steps are in `energy`).
//!
//! Measured (16 Dec): in the shear
//! cell H is the slowest signal: per-strain block means are correlated over several strains
//! (their trend t reads −3.2 on 45 blocks), so the test uses 5-strain blocks (t = −1.9 for H:
//! 9 blocks scatter ±1 % about the mean with no significant trend).

use granrheo_analysis::blocks::trend;
use granrheo_sim::{shear, RecordRequest};
use granrheo_tests::{small_packing, small_shear_spec, KeepAll};

/// Largest relative change of the fitted line across the 9 blocks (40 strains between the first
/// and last block centres), beside the trend
/// test: a drift of this size would bias any campaign's means. What this small cell can
/// resolve (the fitted change's standard error, change / t, 22 Dec): ±2.5 % for σ_n, ±0.6 %
/// for H, ±4.4 % for μ_eff, so the bound is ≥ 2.3 of those for each; the trend test (|t| < 3)
/// is the sharper check where the noise is small (H).
const MAX_CHANGE: f64 = 0.10;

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
        let (slope, t) = trend(&y);
        let mean = y.iter().sum::<f64>() / y.len() as f64;
        // The fitted line's change from the first block's centre to the last's (8 block steps,
        // 40 strains), relative.
        let change = slope * 8.0 / mean;
        eprintln!(
            "{name}: mean {mean:.5e} over strains 5–50, trend t = {t:+.2} on 9 blocks, fitted change {:+.2} %",
            100.0 * change
        );
        assert!(t.abs() < 3.0, "{name} drifts: t = {t:.2}");
        assert!(
            change.abs() < MAX_CHANGE,
            "{name} changes by {:+.2} %",
            100.0 * change
        );
    }
}
