//! Solid fraction in a slab a ≤ z ≤ b with exact sphere–slab intersection volumes.
//!
//! The part of a sphere (centre z_c, radius r) between two planes is a sum of spherical caps:
//! V = ∫ π (r² − t²) dt over t = z − z_c ∈ [max(a − z_c, −r), min(b − z_c, r)], with the
//! antiderivative π (r² t − t³/3).

use crate::records::{SnapshotFrame, KIND_MOBILE};

/// A slab a ≤ z ≤ b, m.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Slab {
    /// Lower plane, m.
    pub z_low_m: f64,
    /// Upper plane, m.
    pub z_high_m: f64,
}

impl Slab {
    /// Thickness, m (0 when empty).
    pub fn thickness_m(&self) -> f64 {
        (self.z_high_m - self.z_low_m).max(0.0)
    }

    /// True when z lies inside (planes included).
    pub fn contains(&self, z: f64) -> bool {
        z >= self.z_low_m && z <= self.z_high_m
    }

    /// The bulk slab of a snapshot: the gap minus bands of `band_m` at each wall plane.
    /// Empty (zero thickness) when the bands overlap.
    pub fn bulk(frame: &SnapshotFrame, band_m: f64) -> Slab {
        Slab {
            z_low_m: frame.z_bottom_m + band_m,
            z_high_m: frame.z_top_m - band_m,
        }
    }

    /// The whole gap between the walls' reference planes.
    pub fn gap(frame: &SnapshotFrame) -> Slab {
        Slab {
            z_low_m: frame.z_bottom_m,
            z_high_m: frame.z_top_m,
        }
    }

    /// Length of the segment [z0, z1] (either order) inside the slab, as a fraction of its
    /// length; for a segment of zero length 1 or 0 as its point is inside or not.
    pub fn segment_fraction(&self, z0: f64, z1: f64) -> f64 {
        let (lo, hi) = if z0 <= z1 { (z0, z1) } else { (z1, z0) };
        if hi == lo {
            return if self.contains(lo) { 1.0 } else { 0.0 };
        }
        let inside = (hi.min(self.z_high_m) - lo.max(self.z_low_m)).max(0.0);
        inside / (hi - lo)
    }
}

/// Volume of a sphere of radius `r` centred at `z_c` lying inside `slab`, m³ (exact).
pub fn sphere_slab_volume(z_c: f64, r: f64, slab: Slab) -> f64 {
    let t0 = (slab.z_low_m - z_c).max(-r);
    let t1 = (slab.z_high_m - z_c).min(r);
    if t1 <= t0 {
        return 0.0;
    }
    let f = |t: f64| r * r * t - t * t * t / 3.0;
    std::f64::consts::PI * (f(t1) - f(t0))
}

/// Mobile-sphere volume inside `slab`, m³.
pub fn mobile_volume_in_slab(frame: &SnapshotFrame, slab: Slab) -> f64 {
    let s = &frame.spheres;
    (0..s.len())
        .filter(|&i| s.kind[i] == KIND_MOBILE)
        .map(|i| sphere_slab_volume(s.pos_m[i][2], s.radius_m[i], slab))
        .sum()
}

/// Solid fraction of the mobile spheres in `slab`: their volume inside over Lx·Ly·thickness.
/// NaN for an empty slab.
pub fn solid_fraction(frame: &SnapshotFrame, slab: Slab) -> f64 {
    let volume = frame.lx_m * frame.ly_m * slab.thickness_m();
    if volume <= 0.0 {
        return f64::NAN;
    }
    mobile_volume_in_slab(frame, slab) / volume
}

/// Side of the columns [`column_solid_fractions`] splits the footprint into, in d̄: wide enough
/// that assigning each sphere wholly to the column of its centre adds little noise.
pub const COLUMN_SIDE_D: f64 = 3.0;

/// The footprint's split into columns of side ≥ [`COLUMN_SIDE_D`] d̄: (n_x, n_y).
pub fn column_grid(lx_m: f64, ly_m: f64, mean_diameter_m: f64) -> (usize, usize) {
    let n = |l: f64| ((l / (COLUMN_SIDE_D * mean_diameter_m)).floor() as usize).max(1);
    (n(lx_m), n(ly_m))
}

/// Solid fraction of the mobile spheres in `slab` within each of the n_x × n_y columns of the
/// footprint (row-major in x), each sphere counted in the column of its centre (its slab
/// volume exact in z). Their mean over columns is [`solid_fraction`]'s value up to the
/// centre assignment; their scatter measures the quenched structure one run cannot average.
pub fn column_solid_fractions(frame: &SnapshotFrame, slab: Slab, grid: (usize, usize)) -> Vec<f64> {
    let (nx, ny) = grid;
    let mut volume = vec![0.0; nx * ny];
    let s = &frame.spheres;
    let cell = |x: f64, l: f64, n: usize| ((x.rem_euclid(l) / l * n as f64) as usize).min(n - 1);
    for i in (0..s.len()).filter(|&i| s.kind[i] == KIND_MOBILE) {
        let p = s.pos_m[i];
        let k = cell(p[0], frame.lx_m, nx) * ny + cell(p[1], frame.ly_m, ny);
        volume[k] += sphere_slab_volume(p[2], s.radius_m[i], slab);
    }
    let column = frame.lx_m * frame.ly_m / (nx * ny) as f64 * slab.thickness_m();
    volume.iter().map(|v| v / column).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::records::SphereColumns;
    use std::f64::consts::PI;

    /// Simple cubic lattice of spheres of radius r, spacing 2r, n×n×layers, layer 0 at z = 0.
    fn simple_cubic(r: f64, n: usize, layers: usize) -> SnapshotFrame {
        let mut s = SphereColumns::default();
        let a = 2.0 * r;
        let mut tag = 0;
        for k in 0..layers {
            for j in 0..n {
                for i in 0..n {
                    s.tag.push(tag);
                    tag += 1;
                    s.kind.push(KIND_MOBILE);
                    s.radius_m.push(r);
                    s.pos_m
                        .push([(i as f64 + 0.5) * a, (j as f64 + 0.5) * a, k as f64 * a]);
                    s.vel_m_s.push([0.0; 3]);
                    s.omega_rad_s.push([0.0; 3]);
                }
            }
        }
        SnapshotFrame {
            lx_m: n as f64 * a,
            ly_m: n as f64 * a,
            z_bottom_m: -r,
            z_top_m: (layers as f64 - 0.5) * a,
            spheres: s,
            ..SnapshotFrame::default()
        }
    }

    #[test]
    fn column_fractions_of_a_lattice_are_its_solid_fraction() {
        // Simple cubic: every column of whole lattice cells holds φ = π/6 in a slab of whole
        // layers; the grid for a 12-sphere-wide box of d = 1 is 4 × 4 columns of 3 d.
        let r = 0.5;
        let frame = simple_cubic(r, 12, 4);
        let grid = column_grid(frame.lx_m, frame.ly_m, 2.0 * r);
        assert_eq!(grid, (4, 4));
        let slab = Slab {
            z_low_m: -r,
            z_high_m: 3.0 * 2.0 * r + r,
        };
        let columns = column_solid_fractions(&frame, slab, grid);
        assert_eq!(columns.len(), 16);
        for c in &columns {
            assert!((c - PI / 6.0).abs() < 1e-12, "{c}");
        }
        assert!((solid_fraction(&frame, slab) - PI / 6.0).abs() < 1e-12);
        // A box narrower than one column is one column.
        assert_eq!(column_grid(2.0, 7.0, 1.0), (1, 2));
    }

    #[test]
    fn cap_volumes_match_closed_forms() {
        let r = 1.3;
        let whole = 4.0 / 3.0 * PI * r * r * r;
        let all = Slab {
            z_low_m: -10.0,
            z_high_m: 10.0,
        };
        assert!((sphere_slab_volume(0.0, r, all) - whole).abs() < 1e-12 * whole);
        // Cap of height h: π h² (3r − h)/3.
        let h = 0.4;
        let cap = PI * h * h * (3.0 * r - h) / 3.0;
        let slab = Slab {
            z_low_m: r - h,
            z_high_m: 10.0,
        };
        assert!((sphere_slab_volume(0.0, r, slab) - cap).abs() < 1e-12 * cap);
        let outside = Slab {
            z_low_m: 2.0,
            z_high_m: 3.0,
        };
        assert_eq!(sphere_slab_volume(0.0, r, outside), 0.0);
    }

    #[test]
    fn lattice_solid_fraction_in_slab_matches_analytic() {
        let r = 1.0e-3;
        let frame = simple_cubic(r, 4, 6);
        // Whole periods at an arbitrary offset cut every sphere but still give π/6.
        let z0 = 0.37 * r;
        let periods = Slab {
            z_low_m: z0,
            z_high_m: z0 + 3.0 * 2.0 * r,
        };
        let phi = solid_fraction(&frame, periods);
        assert!((phi - PI / 6.0).abs() < 1e-12, "phi = {phi}");
        // From a layer's centre plane up r/2: caps π(r³/2 − r³/24) per (2r)² · r/2 → 11π/48.
        let half = Slab {
            z_low_m: 2.0 * 2.0 * r,
            z_high_m: 2.0 * 2.0 * r + 0.5 * r,
        };
        let phi = solid_fraction(&frame, half);
        assert!((phi - 11.0 * PI / 48.0).abs() < 1e-12, "phi = {phi}");
    }

    #[test]
    fn segment_fraction_is_the_inside_length() {
        let slab = Slab {
            z_low_m: 0.0,
            z_high_m: 1.0,
        };
        assert!((slab.segment_fraction(-1.0, 1.0) - 0.5).abs() < 1e-15);
        assert!((slab.segment_fraction(0.75, 0.25) - 1.0).abs() < 1e-15);
        assert_eq!(slab.segment_fraction(2.0, 3.0), 0.0);
        assert_eq!(slab.segment_fraction(0.5, 0.5), 1.0);
    }
}
