//! Scan behind `validate::FRICTION_STABILITY_TABLE`: the largest stable dt (in Rayleigh times of
//! a d_min sphere) of a real sheared cell as a function of μ_p. The stuck-contact probe
//! (`stability_scan`) bounds one sphere between two walls; in a dense packing with μ_p ≳ 1 the
//! sticking contacts couple the spheres' rotations, and faster modes appear that it misses.
//!
//! Cell: 7 × 7 d̄ footprint, 200 mobile spheres (smoke's), κ = `KAPPA`, α = 0.9, σ_n = 100 Pa,
//! packed frictionless at dt 0.1, then sheared at I ≈ 0.1 from the packing for 1 strain. A dt
//! is stable when the shear ends without a guard trip; the scan bisects dt per μ_p.
//! Run: `cargo run --release -p granrheo-sim --example friction_stability_scan [KAPPA]`.

use granrheo_sim::*;

fn contact(kappa: f64, mu_p: f64) -> ContactSpec {
    ContactSpec {
        material: Material {
            youngs_pa: youngs_from_kappa(kappa, 0.2, 100.0),
            poisson: 0.2,
            density_kg_m3: 2650.0,
        },
        dissipation: Dissipation::Alpha(0.9),
        normal_floor: NormalFloor::Unclamped,
        mu_p,
    }
}

fn numerics(dt_fraction: f64) -> Numerics {
    Numerics {
        dt_fraction,
        skin_m: 2.5e-4,
        threads: 1,
        // Small, so that validation's probe bound (∝ q^{-1/4}) sits at its 0.5 cap and the
        // scan can reach it; an instability still trips this guard within a few steps.
        max_overlap_fraction: 0.01,
    }
}

const WALL: WallControl = WallControl {
    mass_factor: 1.0,
    damping_ratio: 0.5,
    contact_mass: WallContactMass::Body,
};

fn stable(packing: &Packing, kappa: f64, mu_p: f64, dt_fraction: f64) -> bool {
    let h = packing.z_top_m - packing.z_bottom_m;
    let d_mean = 2.25e-3;
    let u_w = 0.1 * h * (100.0f64 / 2650.0).sqrt() / d_mean;
    let spec = ShearSpec {
        contact: contact(kappa, mu_p),
        sigma_n_pa: 100.0,
        wall_speed_m_s: u_w,
        numerics: numerics(dt_fraction),
        wall: WALL,
        strain_total: 1.0,
        record: RecordRequest::default(),
    };
    shear(packing, &spec, &mut NullRecorder).is_ok()
}

fn main() {
    let kappa: f64 = std::env::args()
        .nth(1)
        .and_then(|a| a.parse().ok())
        .unwrap_or(1e4);
    let pack_spec = PackSpec {
        contact: contact(kappa, 0.0),
        sizes: SizeDistribution {
            d_min_m: 2.0e-3,
            d_max_m: 2.5e-3,
        },
        cell: CellSpec {
            lx_m: 0.01575,
            ly_m: 0.01575,
            n_mobile: 200,
        },
        sigma_n_pa: 100.0,
        seed: 1,
        numerics: numerics(0.1),
        wall: WALL,
        ke_per_sphere_tolerance: 1e-6,
        max_steps: 5_000_000,
    };
    let packing = pack(&pack_spec).expect("packing");
    println!("kappa {kappa:e}: largest stable dt fraction over 1 strain at I = 0.1");
    for mu_p in [0.0, 0.1, 0.4, 0.7, 1.0, 1.5, 2.0, 3.0, 5.0, 10.0] {
        let (mut lo, mut hi) = (0.02f64, MAX_DT_FRACTION);
        if stable(&packing, kappa, mu_p, hi) {
            println!("mu_p {mu_p}: stable up to {hi} (scan limit)");
            continue;
        }
        for _ in 0..8 {
            let m = 0.5 * (lo + hi);
            if stable(&packing, kappa, mu_p, m) {
                lo = m
            } else {
                hi = m
            }
        }
        println!("mu_p {mu_p}: stable at {lo:.4}, unstable at {hi:.4}");
    }
}
