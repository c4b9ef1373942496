//! Scan behind `validate::TANGENTIAL_STABILITY_TABLE`: a sphere squeezed between a bottom and
//! a top glued sphere at overlap q d on each side, sticking (μ_p = 1000), nudged tangentially;
//! bisects the dt/t_R at which it diverges, for several α and q, and prints C = (dt/t_R) q^{1/4}.
//! Run: `cargo run --release -p granrheo-sim --example stability_scan`.

use granrheo_sim::*;
fn unstable(q: f64, f: f64, alpha: f64, mu: f64) -> bool {
    let contact = ContactSpec {
        material: Material {
            youngs_pa: youngs_from_kappa(1e4, 0.2, 100.0),
            poisson: 0.2,
            density_kg_m3: 2650.0,
        },
        dissipation: Dissipation::Alpha(alpha),
        normal_floor: NormalFloor::Unclamped,
        mu_p: mu,
    };
    stability::stuck_contact_diverges(&contact, alpha, q, f)
}

fn main() {
    for (alpha, mu) in [
        (0.0, 1e3),
        (0.3, 1e3),
        (0.6, 1e3),
        (0.9, 1e3),
        (1.2, 1e3),
        (1.6, 1e3),
        (2.2, 1e3),
        (0.9, 0.4),
    ] {
        for q in [0.02, 0.2] {
            let mut lo: f64 = 0.01;
            let mut hi = 10.0;
            for _ in 0..30 {
                let m = (lo * hi).sqrt();
                if unstable(q, m, alpha, mu) {
                    hi = m
                } else {
                    lo = m
                }
            }
            println!(
                "alpha {alpha} mu {mu} q {q}: critical dt fraction {lo:.4}  x q^0.25 = {:.4}",
                lo * q.powf(0.25)
            );
        }
    }
}
