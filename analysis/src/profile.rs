//! Mean velocity profile ū(z), velocity fluctuations u′ = u − ū(z), granular temperature
//! T_g = ⟨u′_i u′_i⟩/3 and the bulk shear rate from the slope of ū_x(z).
//!
//! The gap between the walls' reference planes is cut into `n_bins` equal bins of the height
//! ζ = z − z_bottom. ū(z) between bins is the straight line through neighbouring bins'
//! (mean ζ, mean u) points (extended linearly beyond the end bins), so a linear shear profile
//! leaves no spurious fluctuation. Estimating ū from the same spheres removes about one degree
//! of freedom per bin; T_g is corrected by N/(N − K) (N spheres, K occupied bins in the slab),
//! which is exact for piecewise-constant bin means and a close approximation here.

use crate::records::{SnapshotFrame, KIND_MOBILE};
use crate::slab::Slab;

/// Binned mean velocity of one snapshot (or averaged over snapshots), heights from the
/// bottom wall's reference plane.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct VelocityProfile {
    /// Mean height ζ = z − z_bottom of the spheres in each bin, m (NaN for empty bins).
    pub height_m: Vec<f64>,
    /// Mean velocity in each bin, m/s (NaN for empty bins).
    pub velocity_m_s: Vec<[f64; 3]>,
    /// Spheres per bin (averaged over snapshots when the profile is a mean).
    pub count: Vec<f64>,
}

impl VelocityProfile {
    /// Number of bins.
    pub fn len(&self) -> usize {
        self.count.len()
    }

    /// True when there are no bins.
    pub fn is_empty(&self) -> bool {
        self.count.is_empty()
    }

    /// ū(ζ) by linear interpolation between occupied bins (linear extension beyond the end
    /// bins; constant when only one bin is occupied). None when no bin is occupied.
    pub fn mean_velocity_at(&self, height_m: f64) -> Option<[f64; 3]> {
        self.interpolate(&self.occupied_bins(), height_m)
    }

    /// Indices of the bins holding at least one sphere.
    fn occupied_bins(&self) -> Vec<usize> {
        (0..self.len()).filter(|&k| self.count[k] > 0.0).collect()
    }

    fn interpolate(&self, occupied: &[usize], height_m: f64) -> Option<[f64; 3]> {
        match occupied.len() {
            0 => None,
            1 => Some(self.velocity_m_s[occupied[0]]),
            n => {
                // Segment whose right end is the first occupied bin above ζ (clamped).
                let pos = occupied.partition_point(|&k| self.height_m[k] < height_m);
                let right = pos.clamp(1, n - 1);
                let (k0, k1) = (occupied[right - 1], occupied[right]);
                let (z0, z1) = (self.height_m[k0], self.height_m[k1]);
                let w = if z1 > z0 {
                    (height_m - z0) / (z1 - z0)
                } else {
                    0.0
                };
                let (u0, u1) = (self.velocity_m_s[k0], self.velocity_m_s[k1]);
                Some([
                    u0[0] + w * (u1[0] - u0[0]),
                    u0[1] + w * (u1[1] - u0[1]),
                    u0[2] + w * (u1[2] - u0[2]),
                ])
            }
        }
    }
}

/// ū(z) of a profile, ready for repeated evaluation (the occupied bins found once).
#[derive(Clone, Debug)]
pub struct MeanFlow<'a> {
    profile: &'a VelocityProfile,
    occupied: Vec<usize>,
}

impl<'a> MeanFlow<'a> {
    /// Prepares `profile` for evaluation.
    pub fn new(profile: &'a VelocityProfile) -> Self {
        MeanFlow {
            profile,
            occupied: profile.occupied_bins(),
        }
    }

    /// Fluctuating velocity u′ = u − ū(z) of sphere row `i` of `frame`, m/s (u itself when
    /// the profile is empty).
    pub fn fluctuation(&self, frame: &SnapshotFrame, i: usize) -> [f64; 3] {
        let s = &frame.spheres;
        let zeta = s.pos_m[i][2] - frame.z_bottom_m;
        let mean = self
            .profile
            .interpolate(&self.occupied, zeta)
            .unwrap_or([0.0; 3]);
        let u = s.vel_m_s[i];
        [u[0] - mean[0], u[1] - mean[1], u[2] - mean[2]]
    }
}

/// Number of equal bins of about `bin_width_m` that cover a gap of `height_m` (at least 1).
pub fn bin_count(height_m: f64, bin_width_m: f64) -> usize {
    if !(height_m > 0.0 && bin_width_m > 0.0) {
        return 1;
    }
    ((height_m / bin_width_m).round() as usize).max(1)
}

fn bin_of(height_m: f64, gap_m: f64, n_bins: usize) -> usize {
    let k = (height_m / gap_m * n_bins as f64).floor();
    if k < 0.0 {
        0
    } else {
        (k as usize).min(n_bins - 1)
    }
}

/// Binned mean velocity of the mobile spheres of one snapshot (spheres outside the gap go to
/// the end bins).
pub fn velocity_profile(frame: &SnapshotFrame, n_bins: usize) -> VelocityProfile {
    let n_bins = n_bins.max(1);
    let gap = frame.height_m();
    let s = &frame.spheres;
    let mut sum_z = vec![0.0; n_bins];
    let mut sum_u = vec![[0.0; 3]; n_bins];
    let mut count = vec![0.0; n_bins];
    for i in (0..s.len()).filter(|&i| s.kind[i] == KIND_MOBILE) {
        let zeta = s.pos_m[i][2] - frame.z_bottom_m;
        let k = bin_of(zeta, gap, n_bins);
        sum_z[k] += zeta;
        for (acc, v) in sum_u[k].iter_mut().zip(s.vel_m_s[i]) {
            *acc += v;
        }
        count[k] += 1.0;
    }
    let mut profile = VelocityProfile {
        height_m: vec![f64::NAN; n_bins],
        velocity_m_s: vec![[f64::NAN; 3]; n_bins],
        count,
    };
    for k in 0..n_bins {
        let c = profile.count[k];
        if c > 0.0 {
            profile.height_m[k] = sum_z[k] / c;
            profile.velocity_m_s[k] = [sum_u[k][0] / c, sum_u[k][1] / c, sum_u[k][2] / c];
        }
    }
    profile
}

/// Count-weighted mean of several snapshot profiles with the same number of bins.
pub fn mean_profile(profiles: &[VelocityProfile]) -> VelocityProfile {
    let n_bins = profiles.first().map_or(0, |p| p.len());
    let mut sum_z = vec![0.0; n_bins];
    let mut sum_u = vec![[0.0; 3]; n_bins];
    let mut total = vec![0.0; n_bins];
    for p in profiles.iter().filter(|p| p.len() == n_bins) {
        for k in 0..n_bins {
            let c = p.count[k];
            if c > 0.0 {
                sum_z[k] += c * p.height_m[k];
                for (acc, v) in sum_u[k].iter_mut().zip(p.velocity_m_s[k]) {
                    *acc += c * v;
                }
                total[k] += c;
            }
        }
    }
    let n = profiles.len().max(1) as f64;
    let mut out = VelocityProfile {
        height_m: vec![f64::NAN; n_bins],
        velocity_m_s: vec![[f64::NAN; 3]; n_bins],
        count: total.iter().map(|c| c / n).collect(),
    };
    for k in 0..n_bins {
        if total[k] > 0.0 {
            out.height_m[k] = sum_z[k] / total[k];
            out.velocity_m_s[k] = [
                sum_u[k][0] / total[k],
                sum_u[k][1] / total[k],
                sum_u[k][2] / total[k],
            ];
        }
    }
    out
}

/// Fluctuating velocity u′ = u − ū(z) of sphere row `i`, m/s (for many spheres use
/// [`MeanFlow`], which finds the occupied bins once).
pub fn fluctuation(frame: &SnapshotFrame, profile: &VelocityProfile, i: usize) -> [f64; 3] {
    MeanFlow::new(profile).fluctuation(frame, i)
}

/// Granular temperature T_g = ⟨u′_i u′_i⟩/3 of the mobile spheres whose centres lie in
/// `slab`, m²/s² (with the N/(N − K) correction of the module docs). NaN with fewer than two
/// spheres more than occupied bins.
pub fn granular_temperature(frame: &SnapshotFrame, profile: &VelocityProfile, slab: Slab) -> f64 {
    let s = &frame.spheres;
    let n_bins = profile.len().max(1);
    let gap = frame.height_m();
    let mut sum = 0.0;
    let mut n = 0usize;
    let mut occupied = vec![false; n_bins];
    let flow = MeanFlow::new(profile);
    for i in (0..s.len()).filter(|&i| s.kind[i] == KIND_MOBILE && slab.contains(s.pos_m[i][2])) {
        let u = flow.fluctuation(frame, i);
        sum += u[0] * u[0] + u[1] * u[1] + u[2] * u[2];
        n += 1;
        occupied[bin_of(s.pos_m[i][2] - frame.z_bottom_m, gap, n_bins)] = true;
    }
    let k = occupied.iter().filter(|&&o| o).count();
    if n < k + 2 {
        return f64::NAN;
    }
    sum / (3.0 * (n - k) as f64)
}

/// Bulk shear rate ∂ū_x/∂z, 1/s: count-weighted least-squares slope of the bins' ū_x against
/// their mean height, over the bins whose mean height lies in `slab`. NaN with fewer than two
/// such bins.
pub fn bulk_shear_rate(frame: &SnapshotFrame, profile: &VelocityProfile, slab: Slab) -> f64 {
    let rows: Vec<(f64, f64, f64)> = (0..profile.len())
        .filter(|&k| {
            profile.count[k] > 0.0 && slab.contains(profile.height_m[k] + frame.z_bottom_m)
        })
        .map(|k| {
            (
                profile.count[k],
                profile.height_m[k],
                profile.velocity_m_s[k][0],
            )
        })
        .collect();
    if rows.len() < 2 {
        return f64::NAN;
    }
    let w_sum: f64 = rows.iter().map(|r| r.0).sum();
    let z_mean = rows.iter().map(|r| r.0 * r.1).sum::<f64>() / w_sum;
    let u_mean = rows.iter().map(|r| r.0 * r.2).sum::<f64>() / w_sum;
    let sxx: f64 = rows
        .iter()
        .map(|r| r.0 * (r.1 - z_mean) * (r.1 - z_mean))
        .sum();
    let sxy: f64 = rows
        .iter()
        .map(|r| r.0 * (r.1 - z_mean) * (r.2 - u_mean))
        .sum();
    if sxx > 0.0 {
        sxy / sxx
    } else {
        f64::NAN
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::records::SphereColumns;
    use crate::testing::GaussianStream;

    /// Spheres uniformly in a gap [0, h] moving with u_x = γ̇ (z − h/2) plus Gaussian noise of
    /// standard deviation `sd` in every component.
    fn sheared_gas(n: usize, h: f64, rate: f64, sd: f64, seed: u64) -> SnapshotFrame {
        let mut g = GaussianStream::new(seed);
        let mut s = SphereColumns::default();
        for i in 0..n {
            let z = h * g.uniform();
            s.tag.push(i as u32);
            s.kind.push(KIND_MOBILE);
            s.radius_m.push(1e-3);
            s.pos_m.push([0.05 * g.uniform(), 0.03 * g.uniform(), z]);
            s.vel_m_s.push([
                rate * (z - h / 2.0) + sd * g.next(),
                sd * g.next(),
                sd * g.next(),
            ]);
            s.omega_rad_s.push([0.0; 3]);
        }
        SnapshotFrame {
            lx_m: 0.05,
            ly_m: 0.03,
            z_bottom_m: 0.0,
            z_top_m: h,
            spheres: s,
            ..SnapshotFrame::default()
        }
    }

    #[test]
    fn granular_temperature_of_gaussian_field_on_linear_profile() {
        // T_g = sd² exactly for an isotropic Gaussian; the profile (U = 0.2 m/s across the gap)
        // is 20× the noise, so a profile not removed would dominate.
        let (h, rate, sd) = (0.04, 5.0, 0.01);
        let frame = sheared_gas(100_000, h, rate, sd, 3);
        let profile = velocity_profile(&frame, 20);
        let slab = Slab {
            z_low_m: 0.004,
            z_high_m: 0.036,
        };
        let t_g = granular_temperature(&frame, &profile, slab);
        let expected = sd * sd;
        assert!(
            (t_g / expected - 1.0).abs() < 0.01,
            "T_g/expected = {}",
            t_g / expected
        );
        let gamma = bulk_shear_rate(&frame, &profile, slab);
        assert!((gamma / rate - 1.0).abs() < 0.01, "rate = {gamma}");
    }

    #[test]
    fn granular_temperature_is_unbiased_with_few_spheres_per_bin() {
        // 2000 spheres in 40 bins (≈ 40 per bin in the slab): subtracting the bin means
        // without the N/(N − K) correction would read ≈ 2 % low; corrected, the mean over 100
        // seeds is within 0.8 % (its own statistical error is ≈ 0.2 %).
        let seeds = 100;
        let mut sum = 0.0;
        for seed in 0..seeds {
            let frame = sheared_gas(2000, 0.04, 5.0, 0.01, 1000 + seed);
            let profile = velocity_profile(&frame, 40);
            let slab = Slab {
                z_low_m: 0.004,
                z_high_m: 0.036,
            };
            sum += granular_temperature(&frame, &profile, slab) / 1e-4;
        }
        let ratio = sum / seeds as f64;
        assert!((ratio - 1.0).abs() < 0.008, "T_g/expected = {ratio}");
    }

    #[test]
    fn interpolated_mean_is_exact_on_a_linear_profile() {
        let frame = sheared_gas(2_000, 0.02, 3.0, 0.0, 5);
        let profile = velocity_profile(&frame, 8);
        for i in 0..frame.spheres.len() {
            let u = fluctuation(&frame, &profile, i);
            assert!(u[0].abs() < 1e-12, "u' = {u:?}");
        }
    }
}
