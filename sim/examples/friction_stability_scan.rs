//! Scan behind `validate::FRICTION_STABILITY_TABLE`: the largest stable dt (in Rayleigh times of
//! a d_min sphere) of a real sheared cell as a function of μ_p. The stuck-contact probe
//! (`stability_scan`) bounds one sphere between two walls; in a dense packing with μ_p ≳ 1 the
//! sticking contacts couple the spheres' rotations, and faster modes appear that it misses.
//!
//! The probe (`stability::sheared_cell_survives`): 7 × 7 d̄ footprint, 200 mobile spheres
//! (smoke's cell), α = 0.9, σ_n = 100 Pa, packed frictionless, sheared at I ≈ 0.1 from the
//! packing for 1 strain; a dt is stable when no guard trips. The scan bisects dt per μ_p.
//! Run: `cargo run --release -p granrheo-sim --example friction_stability_scan [KAPPA [Q]]`
//! (defaults κ = 1e4, overlap guard Q = 0.01; the table used 1e4 0.01 and 1e3 0.05).

use granrheo_sim::stability::{sheared_cell_survives, stability_cell_packing};
use granrheo_sim::MAX_DT_FRACTION;

fn main() {
    let arg = |i: usize, default: f64| {
        std::env::args()
            .nth(i)
            .and_then(|a| a.parse().ok())
            .unwrap_or(default)
    };
    let (kappa, q) = (arg(1, 1e4), arg(2, 0.01));
    let packing = stability_cell_packing(kappa).expect("packing");
    println!("kappa {kappa:e}, guard q = {q}: largest stable dt fraction over 1 strain at I = 0.1");
    for mu_p in [0.0, 0.1, 0.4, 0.7, 1.0, 1.5, 2.0, 3.0, 5.0, 10.0] {
        let (mut lo, mut hi) = (0.02f64, MAX_DT_FRACTION);
        if sheared_cell_survives(&packing, kappa, q, mu_p, hi) {
            println!("mu_p {mu_p}: stable up to {hi} (scan limit)");
            continue;
        }
        for _ in 0..8 {
            let m = 0.5 * (lo + hi);
            if sheared_cell_survives(&packing, kappa, q, mu_p, m) {
                lo = m
            } else {
                hi = m
            }
        }
        println!("mu_p {mu_p}: stable at {lo:.4}, unstable at {hi:.4}");
    }
}
