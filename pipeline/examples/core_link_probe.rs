//! Is the host's slow phase the link between the two cores? Each round measures the
//! round trip of one cache line bounced between two spinning threads (what every flag and
//! every line one domain writes and the other reads costs), then the reference cell at one and
//! at two engine threads. A round trip that jumps when the two-thread speed-up falls says the
//! two virtual CPUs sit on cores that share no cache at that time (docs/measurements.md §27).
//!
//! `cargo run --release --example core_link_probe -- STEPS ROUNDS` (STEPS 0: the round trip
//! alone, once)

use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Instant;

use granrheo_pipeline::bench::{reference_cell, reference_rate};

/// One line of its own, so that the probe measures one line's transfers and nothing beside it.
#[repr(align(128))]
struct Line(AtomicU64);

/// Median round trip in ns of a line passed back and forth `trips` times, over 5 runs.
fn round_trip_ns(trips: u64) -> f64 {
    let mut runs: Vec<f64> = (0..5)
        .map(|_| {
            let line = Line(AtomicU64::new(0));
            let line = &line;
            std::thread::scope(|s| {
                s.spawn(move || {
                    for k in 0..trips {
                        while line.0.load(Ordering::Acquire) != 2 * k + 1 {
                            std::hint::spin_loop();
                        }
                        line.0.store(2 * k + 2, Ordering::Release);
                    }
                });
                let t0 = Instant::now();
                for k in 0..trips {
                    line.0.store(2 * k + 1, Ordering::Release);
                    while line.0.load(Ordering::Acquire) != 2 * k + 2 {
                        std::hint::spin_loop();
                    }
                }
                t0.elapsed().as_secs_f64() * 1e9 / trips as f64
            })
        })
        .collect();
    runs.sort_by(f64::total_cmp);
    runs[2]
}

fn main() {
    let a: Vec<String> = std::env::args().collect();
    let steps: u64 = a.get(1).and_then(|s| s.parse().ok()).unwrap_or(4_000);
    let rounds: usize = a.get(2).and_then(|s| s.parse().ok()).unwrap_or(10);
    if steps == 0 {
        println!("round trip {:.0} ns", round_trip_ns(200_000));
        return;
    }
    let (cell, _) = reference_cell(1).expect("cell");
    let rate = |threads: usize| reference_rate(&cell, threads, steps).expect("steps");
    for r in 0..rounds {
        let before = round_trip_ns(200_000);
        let r1 = rate(1);
        let r2 = rate(2);
        let after = round_trip_ns(200_000);
        println!(
            "round {r}: round trip {before:.0} / {after:.0} ns, 1 thread {r1:.3e}, 2 threads {r2:.3e} ({:.2}x)",
            r2 / r1
        );
    }
}
