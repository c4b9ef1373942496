//! Is the host's slow phase the link between the two cores? Each round measures the
//! round trip of one cache line bounced between two spinning threads (what every flag and
//! every line one domain writes and the other reads costs), then the reference cell at one and
//! at two engine threads. A round trip that jumps when the two-thread speed-up falls says the
//! two virtual CPUs sit on cores that share no cache at that time (docs/measurements.md §27).
//!
//! `cargo run --release --example core_link_probe -- STEPS ROUNDS` (STEPS 0: the round trip
//! alone, once)

use granrheo_pipeline::bench::{core_link_round_trip_ns, reference_cell, reference_rate};

fn main() {
    let a: Vec<String> = std::env::args().collect();
    let steps: u64 = a.get(1).and_then(|s| s.parse().ok()).unwrap_or(4_000);
    let rounds: usize = a.get(2).and_then(|s| s.parse().ok()).unwrap_or(10);
    if steps == 0 {
        println!("round trip {:.0} ns", core_link_round_trip_ns(200_000));
        return;
    }
    let (cell, _) = reference_cell(1).expect("cell");
    let rate = |threads: usize| reference_rate(&cell, threads, steps).expect("steps");
    for r in 0..rounds {
        let before = core_link_round_trip_ns(200_000);
        let r1 = rate(1);
        let r2 = rate(2);
        let after = core_link_round_trip_ns(200_000);
        println!(
            "round {r}: round trip {before:.0} / {after:.0} ns, 1 thread {r1:.3e}, 2 threads {r2:.3e} ({:.2}x)",
            r2 / r1
        );
    }
}
