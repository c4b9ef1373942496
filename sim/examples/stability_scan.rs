//! Scan behind `validate::TANGENTIAL_STABILITY_TABLE`: a sphere squeezed between a bottom and
//! a top glued sphere at overlap q d on each side, sticking (μ_p = 1000), nudged tangentially;
//! bisects the dt/t_R at which it diverges, for several α and q, and prints C = (dt/t_R) q^{1/4}.
//! Run: `cargo run --release -p granrheo-sim --example stability_scan`.

use granrheo_sim::*;
fn unstable(q: f64, f: f64, alpha: f64, mu: f64) -> bool {
    let mat = Material {
        youngs_pa: youngs_from_kappa(1e4, 0.2, 100.0),
        poisson: 0.2,
        density_kg_m3: 2650.0,
    };
    let contact = ContactSpec {
        material: mat,
        dissipation: Dissipation::Alpha(alpha),
        normal_floor: NormalFloor::Unclamped,
        mu_p: mu,
    };
    let d = 2e-3;
    let r = 1e-3;
    let law = ContactLaw::new(&contact, alpha);
    let dt = f * rayleigh_time_s(&mat, d);
    let gap = 2.0 * d - 2.0 * q * d; // top centre z
    let l = 10.0 * d;
    let sp = |tag, kind, z, vx| SphereState {
        tag,
        kind,
        radius_m: r,
        pos_m: [l / 2.0, l / 2.0, z],
        vel_m_s: [vx, 0.0, 0.0],
        omega_rad_s: [0.0; 3],
    };
    let spheres = [
        sp(0, SphereKind::BottomWall, 0.0, 0.0),
        sp(1, SphereKind::Mobile, 0.5 * gap, 1e-4),
        sp(2, SphereKind::TopWall, gap, 0.0),
    ];
    let cfg = SystemConfig {
        lx_m: l,
        ly_m: l,
        material: mat,
        law,
        dt_s: dt,
        skin_m: 0.25e-3,
        threads: 1,
        max_overlap_fraction: 0.5,
        kinetic_energy_limit_j: f64::INFINITY,
        wall_speed_m_s: 0.0,
        top_wall: TopWallMode::Fixed,
        z_bottom_m: 0.0,
        z_top_m: gap,
        top_wall_vz_m_s: 0.0,
    };
    let mut s = System::new(cfg, &spheres).unwrap();
    for _ in 0..200 {
        if s.advance(100).is_err() {
            return true;
        }
        let v = s.spheres(false)[1].vel_m_s;
        if (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt() > 1.0 {
            return true;
        }
    }
    false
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
