//! Two engine threads on a tall cell against the flat reference cell, in one invocation.
//!
//! The reference cell of `bench engine` is ≈ 5 d̄ tall and 26 × 13 d̄ wide, so the cut between
//! two domains (a plane across z, the order of the tags) crosses its largest face. A tall cell
//! with about as many spheres (`size_study_h20`: 10 × 10 d̄, ≈ 21 d̄ tall) is cut across a
//! face 3.4 times smaller. Loads a cached packing and a case of a manifest, shears it for
//! STRAIN, then in each round times STEPS steps of that state and of the reference cell at one
//! and two threads, with the round trip of a cache line between the two cores before and after
//! (docs/measurements.md §27, §28).
//!
//! `cargo run --release --example tall_cell_probe -- MANIFEST CASE_ID PACKING.parquet STRAIN STEPS ROUNDS`

use std::path::Path;

use granrheo_pipeline::bench::{
    core_link_round_trip_ns, reference_cell, reference_rate, shear_rate, sheared_case,
};
use granrheo_sim::{Packing, ShearSpec};

/// Particle-steps per second of `steps` steps of `spec` from `cell` at `threads` threads.
fn rate(cell: &Packing, spec: &ShearSpec, threads: usize, steps: u64) -> f64 {
    let mut spec = *spec;
    spec.numerics.threads = threads;
    shear_rate(cell, &spec, steps).expect("timed steps")
}

fn main() {
    let a: Vec<String> = std::env::args().collect();
    let [_, manifest, case_id, packing_file, strain, steps, rounds] = &a[..] else {
        eprintln!("usage: tall_cell_probe MANIFEST CASE_ID PACKING.parquet STRAIN STEPS ROUNDS");
        std::process::exit(2);
    };
    let strain: f64 = strain.parse().expect("strain");
    let steps: u64 = steps.parse().expect("steps");
    let rounds: usize = rounds.parse().expect("rounds");
    let (packing, spec, sys, _) = sheared_case(
        Path::new(manifest),
        case_id,
        Path::new(packing_file),
        strain,
    )
    .expect("sheared case");
    let tall = Packing {
        z_top_m: sys.z_top_m(),
        top_wall_vz_m_s: 0.0,
        spheres: sys.spheres(true),
        final_kinetic_energy_j: 0.0,
        ..packing.clone()
    };
    let (flat, _) = reference_cell(1).expect("reference cell");
    println!(
        "tall cell: {} spheres, {:.1} × {:.1} mm, {:.1} mm tall; reference cell: {} spheres",
        tall.spheres.len(),
        tall.lx_m * 1e3,
        tall.ly_m * 1e3,
        (tall.z_top_m - tall.z_bottom_m) * 1e3,
        flat.spheres.len()
    );
    for r in 0..rounds {
        let before = core_link_round_trip_ns(200_000);
        let t1 = rate(&tall, &spec, 1, steps);
        let t2 = rate(&tall, &spec, 2, steps);
        let f1 = reference_rate(&flat, 1, steps).expect("reference");
        let f2 = reference_rate(&flat, 2, steps).expect("reference");
        let after = core_link_round_trip_ns(200_000);
        println!(
            "round {r}: tall {t1:.3e} / {t2:.3e} ({:.2}x)  reference {f1:.3e} / {f2:.3e} ({:.2}x)  [round trip {before:.0} / {after:.0} ns]",
            t2 / t1,
            f2 / f1
        );
    }
}
