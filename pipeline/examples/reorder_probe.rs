//! Does re-tagging the spheres in spatial order pay once shear has scrambled the initial order?
//!
//! Loads a cached packing and a case of a manifest, shears it for a fraction of the run, then
//! times the same number of steps on two systems built from the same sheared state: tags in
//! the sheared order (the packing's spatial sort, scrambled by the flow) and tags re-sorted in
//! the packing's spatial order (z slab, y row, x). Prints particle-steps per second of both.
//!
//! `cargo run --release --example reorder_probe -- MANIFEST CASE_ID PACKING.parquet STRAIN STEPS`

use std::path::Path;
use std::time::Instant;

use granrheo_pipeline::bench::sheared_case;
use granrheo_sim::{shear_system, Packing};

fn rate(packing: &Packing, spec: &granrheo_sim::ShearSpec, steps: u64) -> f64 {
    let (mut sys, _) = shear_system(packing, spec).expect("shear system");
    sys.advance(200).expect("warm-up");
    let t0 = Instant::now();
    sys.advance(steps).expect("timed steps");
    (sys.len() as f64 * steps as f64) / t0.elapsed().as_secs_f64()
}

fn main() {
    let a: Vec<String> = std::env::args().collect();
    let [_, manifest, case_id, packing_file, strain, steps] = &a[..] else {
        eprintln!("usage: reorder_probe MANIFEST CASE_ID PACKING.parquet STRAIN STEPS");
        std::process::exit(2);
    };
    let strain: f64 = strain.parse().expect("strain");
    let steps: u64 = steps.parse().expect("steps");
    let (packing, spec, sys, seconds) = sheared_case(
        Path::new(manifest),
        case_id,
        Path::new(packing_file),
        strain,
    )
    .expect("sheared case");
    let shear_steps = sys.step_index();
    println!(
        "sheared {strain} strain ({shear_steps} steps) in {seconds:.1} s: {:.3e} particle-steps/s, {} neighbour rebuilds",
        sys.len() as f64 * shear_steps as f64 / seconds,
        sys.neighbour_rebuilds()
    );
    println!(
        "{} spheres, {:.2} Verlet pairs and {:.2} contacts per sphere",
        sys.len(),
        sys.verlet_pair_count() as f64 / sys.len() as f64,
        sys.contact_stats().0 as f64 / sys.len() as f64
    );
    let state = sys.spheres(true);
    let sheared = Packing {
        lx_m: packing.lx_m,
        ly_m: packing.ly_m,
        z_bottom_m: packing.z_bottom_m,
        z_top_m: sys.z_top_m(),
        top_wall_vz_m_s: 0.0,
        spheres: state,
        steps: packing.steps,
        final_kinetic_energy_j: 0.0,
    };
    // Re-tagged in the packing's spatial order (each kind on its own, as the pack stage sorts).
    let resorted = granrheo_sim::pack::tile(&sheared, 1, 1);
    for round in 0..2 {
        println!(
            "round {round}: sheared order {:.3e}, re-sorted {:.3e} particle-steps/s ({steps} steps each)",
            rate(&sheared, &spec, steps),
            rate(&resorted, &spec, steps)
        );
    }
}
