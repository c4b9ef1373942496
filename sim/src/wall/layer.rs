//! Rough walls: one layer of glued spheres, randomly and densely placed in a periodic
//! L_x × L_y plane, with no hole a d_min sphere could pass.
//!
//! Construction: (1) random sequential adsorption of disks (diameters from the size
//! distribution, centres in the wall's plane) for 40 attempts per disk that would fit by area;
//! (2) hole filling on a grid of spacing h = d_min/40: the clearance c(p) = min_k(|p − c_k| − R_k)
//! is the radius of the largest sphere centred at p in the plane that overlaps no wall sphere. A
//! sphere of diameter d_min can pass the wall only if its centre can cross the plane, i.e. only
//! if some point has c ≥ d_min/2. While the grid maximum of c is ≥ d_min/2 − h (c is 1-Lipschitz,
//! so this bounds the true maximum by d_min/2 − h + h/√2 < d_min/2), a sphere is glued at the
//! maximum, of radius min(c, R) with R drawn from the distribution — smaller than d_min/2 only
//! for the last thin holes.

use crate::neighbor::min_image;
use crate::rng::CaseRng;
use crate::spec::{SizeDistribution, WallLayer};

/// A glued sphere in the wall's plane: (x, y, radius), m.
pub type Disk = (f64, f64, f64);

/// Grid spacing of the hole search, as a fraction of d_min.
pub const HOLE_GRID_FRACTION: f64 = 1.0 / 40.0;

/// Builds one rough wall layer (x, y in [0, L)).
pub fn rough_monolayer(rng: &mut CaseRng, sizes: &SizeDistribution, lx: f64, ly: f64) -> Vec<Disk> {
    layer(rng, sizes, lx, ly, &WallLayer::NO_PASSABLE_HOLES)
}

/// Builds one wall layer as `spec` says (x, y in [0, L)). [`WallLayer::NO_PASSABLE_HOLES`]
/// draws exactly what [`rough_monolayer`] always drew.
pub fn layer(
    rng: &mut CaseRng,
    sizes: &SizeDistribution,
    lx: f64,
    ly: f64,
    spec: &WallLayer,
) -> Vec<Disk> {
    let (r_lo, r_hi) = (0.5 * sizes.d_min_m, 0.5 * sizes.d_max_m);
    let r_mean = 0.5 * (r_lo + r_hi);
    let radius = |rng: &mut CaseRng| {
        if spec.monodisperse {
            r_mean
        } else {
            rng.uniform_in(r_lo, r_hi)
        }
    };
    let attempts = (spec.rsa_attempts_per_disk * lx * ly / (std::f64::consts::PI * r_mean * r_mean))
        .ceil() as usize;
    // Bucket grid for overlap tests, cell ≥ d_max.
    let nbx = ((lx / sizes.d_max_m).floor() as usize).max(1);
    let nby = ((ly / sizes.d_max_m).floor() as usize).max(1);
    let mut buckets: Vec<Vec<u32>> = vec![Vec::new(); nbx * nby];
    let mut disks: Vec<Disk> = Vec::new();
    let bucket_of = |x: f64, y: f64| -> (usize, usize) {
        (
            ((x / lx * nbx as f64) as usize).min(nbx - 1),
            ((y / ly * nby as f64) as usize).min(nby - 1),
        )
    };
    let neighbours = |bx: usize, by: usize| -> Vec<usize> {
        let mut v = Vec::with_capacity(9);
        for dy in [-1i64, 0, 1] {
            for dx in [-1i64, 0, 1] {
                let kx = (bx as i64 + dx).rem_euclid(nbx as i64) as usize;
                let ky = (by as i64 + dy).rem_euclid(nby as i64) as usize;
                let k = ky * nbx + kx;
                if !v.contains(&k) {
                    v.push(k);
                }
            }
        }
        v
    };
    for _ in 0..attempts {
        let x = rng.uniform_in(0.0, lx);
        let y = rng.uniform_in(0.0, ly);
        let r = radius(rng);
        let (bx, by) = bucket_of(x, y);
        let free = neighbours(bx, by).into_iter().all(|b| {
            buckets[b].iter().all(|&k| {
                let (xk, yk, rk) = disks[k as usize];
                let dx = min_image(x - xk, lx);
                let dy = min_image(y - yk, ly);
                dx * dx + dy * dy >= (r + rk) * (r + rk)
            })
        });
        if free {
            buckets[by * nbx + bx].push(disks.len() as u32);
            disks.push((x, y, r));
        }
    }
    // Hole filling on the clearance grid.
    let h_target = HOLE_GRID_FRACTION * sizes.d_min_m;
    let gx = (lx / h_target).ceil() as usize;
    let gy = (ly / h_target).ceil() as usize;
    let (hx, hy) = (lx / gx as f64, ly / gy as f64);
    let h = hx.max(hy);
    let mut clearance = vec![f64::INFINITY; gx * gy];
    let reach = r_hi + 2.0 * h;
    let stamp = |clearance: &mut Vec<f64>, d: Disk| {
        let (xc, yc, rc) = d;
        let span = rc + reach;
        let ix0 = ((xc - span) / hx).floor() as i64;
        let ix1 = ((xc + span) / hx).ceil() as i64;
        let iy0 = ((yc - span) / hy).floor() as i64;
        let iy1 = ((yc + span) / hy).ceil() as i64;
        for iy in iy0..=iy1 {
            let py = iy as f64 * hy;
            let ky = iy.rem_euclid(gy as i64) as usize;
            let dy = py - yc;
            for ix in ix0..=ix1 {
                let px = ix as f64 * hx;
                let kx = ix.rem_euclid(gx as i64) as usize;
                let dx = px - xc;
                let c = (dx * dx + dy * dy).sqrt() - rc;
                let slot = &mut clearance[ky * gx + kx];
                if c < *slot {
                    *slot = c;
                }
            }
        }
    };
    for &d in &disks {
        stamp(&mut clearance, d);
    }
    // 1.0 × r_lo is r_lo exactly: the default threshold is what it always was.
    let threshold = spec.hole_fill_fraction * r_lo - h;
    loop {
        let mut best = (f64::NEG_INFINITY, 0usize);
        for (k, &c) in clearance.iter().enumerate() {
            if c > best.0 {
                best = (c, k);
            }
        }
        if best.0 < threshold {
            break;
        }
        let r_draw = radius(rng);
        let r = best.0.min(r_draw);
        let (kx, ky) = (best.1 % gx, best.1 / gx);
        let d = (kx as f64 * hx, ky as f64 * hy, r);
        disks.push(d);
        stamp(&mut clearance, d);
    }
    disks
}

/// Largest clearance (radius of the largest in-plane sphere overlapping no disk) found on a
/// grid of spacing `h_m`, m — for tests of the no-hole property.
pub fn max_clearance_m(disks: &[Disk], lx: f64, ly: f64, h_m: f64) -> f64 {
    let gx = (lx / h_m).ceil() as usize;
    let gy = (ly / h_m).ceil() as usize;
    let (hx, hy) = (lx / gx as f64, ly / gy as f64);
    let mut worst = f64::NEG_INFINITY;
    for iy in 0..gy {
        for ix in 0..gx {
            let (px, py) = ((ix as f64 + 0.5) * hx, (iy as f64 + 0.5) * hy);
            let mut c = f64::INFINITY;
            for &(x, y, r) in disks {
                let dx = min_image(px - x, lx);
                let dy = min_image(py - y, ly);
                c = c.min((dx * dx + dy * dy).sqrt() - r);
            }
            worst = worst.max(c);
        }
    }
    worst
}
