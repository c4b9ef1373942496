//! The stability map of issue 11: dt fraction × κ × μ_p × σ_n × polydispersity. Each point is a
//! 200-sphere cell (7 × 7 d̄, packed frictionless) sheared 1 strain at I ≈ 0.1; it either runs
//! with every sampled scalar finite (`stable`, with its largest overlap in d_min) or is stopped
//! by the engine's guard with its typed error; a non-finite sample with no guard tripped would
//! be a defect and is reported as such. Three slices through the reference point (κ = 1e4,
//! σ_n = 100 Pa, d_max/d_min = 1.25): κ ∈ {1e3, 1e4, 1e5}; σ_n ∈ {1, 10, 100, 1000} Pa at
//! κ = 1e4; d_max/d_min ∈ {1, 1.25, 2, 3} at κ = 1e4. Prints a Markdown table per slice.
//! Run: `cargo run --release -p granrheo-sim --example stability_map`

use granrheo_sim::stability::{map_packing, map_point, MapCell, MapOutcome};
use granrheo_sim::SimError;

const DT: [f64; 5] = [0.1, 0.2, 0.3, 0.4, 0.5];
const MU_P: [f64; 5] = [0.0, 1e-5, 0.4, 1.0, 10.0];

fn outcome(o: &MapOutcome) -> String {
    match o {
        MapOutcome::Stable { max_overlap_d } => format!("stable ({max_overlap_d:.4})"),
        MapOutcome::Stopped(SimError::Unstable { quantity, step, .. }) => {
            format!("guard: {quantity} at step {step}")
        }
        MapOutcome::Stopped(e) => format!("error: {e}"),
        MapOutcome::NonFinite { step } => format!("**NON-FINITE at step {step}**"),
    }
}

fn slice(title: &str, cells: &[(String, MapCell)]) {
    println!("\n### {title}\n");
    print!("| cell | μ_p |");
    for dt in DT {
        print!(" dt = {dt} t_R |");
    }
    println!("\n|---|---|{}", "---|".repeat(DT.len()));
    for (label, cell) in cells {
        let packing = match map_packing(cell) {
            Ok(p) => p,
            Err(e) => {
                println!("| {label} | — | packing failed: {e} |");
                continue;
            }
        };
        for mu_p in MU_P {
            print!("| {label} | {mu_p} |");
            for dt in DT {
                print!(" {} |", outcome(&map_point(&packing, cell, mu_p, dt, 1.0)));
            }
            println!();
        }
    }
}

fn main() {
    let reference = MapCell {
        kappa: 1e4,
        sigma_n_pa: 100.0,
        d_min_m: 2.0e-3,
        d_max_m: 2.5e-3,
    };
    let kappa: Vec<(String, MapCell)> = [1e3, 1e4, 1e5]
        .iter()
        .map(|&k| {
            (
                format!("κ = {k:e}"),
                MapCell {
                    kappa: k,
                    ..reference
                },
            )
        })
        .collect();
    slice("κ (σ_n = 100 Pa, d_max/d_min = 1.25)", &kappa);
    let sigma: Vec<(String, MapCell)> = [1.0, 10.0, 1000.0]
        .iter()
        .map(|&s| {
            (
                format!("σ_n = {s} Pa"),
                MapCell {
                    sigma_n_pa: s,
                    ..reference
                },
            )
        })
        .collect();
    slice(
        "σ_n (κ = 1e4, d_max/d_min = 1.25; 100 Pa is the κ slice's middle row)",
        &sigma,
    );
    let poly: Vec<(String, MapCell)> = [1.0, 2.0, 3.0]
        .iter()
        .map(|&r| {
            (
                format!("d_max/d_min = {r}"),
                MapCell {
                    d_max_m: 2.0e-3 * r,
                    ..reference
                },
            )
        })
        .collect();
    slice(
        "polydispersity (κ = 1e4, σ_n = 100 Pa; 1.25 is the κ slice's middle row)",
        &poly,
    );
}
