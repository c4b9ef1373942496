//! What do two cores give one process? Times, in alternated rounds, the reference
//! cell at one engine thread, two independent copies of it each on its own OS thread (one
//! engine thread each), and one copy at two engine threads. The twins need no synchronisation,
//! so their speed-up is what the two cores and the memory allow this process at the time; the
//! engine's two-thread speed-up against it is what the domain pass loses (docs/measurements.md
//! §26).
//!
//! `cargo run --release --example twin_probe -- STEPS ROUNDS`

use std::time::Instant;

use granrheo_pipeline::bench::{reference_cell, reference_rate};

fn main() {
    let a: Vec<String> = std::env::args().collect();
    let steps: u64 = a.get(1).and_then(|s| s.parse().ok()).unwrap_or(10_000);
    let rounds: usize = a.get(2).and_then(|s| s.parse().ok()).unwrap_or(3);
    let (cell, _) = reference_cell(1).expect("cell");
    let n = cell.spheres.len() as f64;
    let one = |threads: usize| reference_rate(&cell, threads, steps).expect("steps");
    for r in 0..rounds {
        let r1 = one(1);
        let t0 = Instant::now();
        std::thread::scope(|s| {
            let h: Vec<_> = (0..2).map(|_| s.spawn(|| one(1))).collect();
            for h in h {
                h.join().unwrap();
            }
        });
        let twin = 2.0 * n * steps as f64 / t0.elapsed().as_secs_f64();
        let r2 = one(2);
        println!(
            "round {r}: 1 thread {r1:.3e}, twins {twin:.3e} ({:.2}x), 2 threads {r2:.3e} ({:.2}x)",
            twin / r1,
            r2 / r1
        );
    }
}
