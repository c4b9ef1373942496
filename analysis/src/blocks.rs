//! Block averaging (Flyvbjerg & Petersen 1989): the standard error of the mean of a correlated
//! series, with the block size chosen by a plateau criterion, an effective sample count, and a
//! drift test on the block means.
//!
//! For block sizes b = 1, 2, 4, … (while at least `min_blocks` blocks remain) the estimate
//! s(b) = sd(block means)/√n_b has its own uncertainty δ(b) = s(b)/√(2(n_b − 1)). For a
//! correlated series s(b) grows with b until the blocks are longer than the correlation time,
//! then stays flat. The plateau starts at the smallest b whose s(b) is not exceeded by the
//! s(b′) of any larger block size by more than 2δ(b′); the standard error is read one doubling
//! later, at 2b (where the residual bias of a block size near the correlation time has halved;
//! on AR(1) series this reads 2–4 % low, against 7–10 % at b itself). When only the largest
//! block size satisfies the criterion (including a series so short that there is only one
//! block size) the plateau was not reached and [`BlockAverage::plateau_found`] is false.
//!
//! Drift: a least-squares line through the block means at the chosen size; its slope divided by
//! the slope's standard error is `drift_t`. |drift_t| above the threshold means the block means
//! still drift beyond their error, i.e. the steady state is too short to trust.

use crate::case::Estimate;
use crate::error::AnalysisError;

/// Result of block-averaging one series.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BlockAverage {
    /// Mean of the whole series (all samples, not only whole blocks).
    pub mean: f64,
    /// Standard error of the mean at the chosen block size.
    pub se: f64,
    /// Effective number of independent samples, var(x)/se².
    pub n_eff: f64,
    /// Chosen block size, samples.
    pub block_size: usize,
    /// Number of whole blocks at that size.
    pub n_blocks: usize,
    /// True when s(b) reached a plateau.
    pub plateau_found: bool,
    /// Slope of the block means over its standard error (0 when undefined).
    pub drift_t: f64,
}

impl BlockAverage {
    /// The estimate (mean, se, n_eff).
    pub fn estimate(&self) -> Estimate {
        Estimate {
            mean: self.mean,
            se: self.se,
            n_eff: self.n_eff,
        }
    }

    /// True when the block means drift beyond `threshold` standard errors of the slope.
    pub fn drifting(&self, threshold: f64) -> bool {
        self.drift_t.abs() > threshold
    }
}

/// Mean of a slice, in index order.
pub fn mean(x: &[f64]) -> f64 {
    if x.is_empty() {
        return f64::NAN;
    }
    x.iter().sum::<f64>() / x.len() as f64
}

/// Unbiased sample variance (n − 1), NaN below two samples.
pub fn sample_variance(x: &[f64]) -> f64 {
    if x.len() < 2 {
        return f64::NAN;
    }
    let m = mean(x);
    x.iter().map(|v| (v - m) * (v - m)).sum::<f64>() / (x.len() - 1) as f64
}

/// Means of consecutive whole blocks of `block_size` samples (a trailing partial block is
/// dropped).
pub fn block_means(x: &[f64], block_size: usize) -> Vec<f64> {
    if block_size == 0 {
        return Vec::new();
    }
    x.chunks_exact(block_size).map(mean).collect()
}

/// s(b): the standard error of the mean estimated from blocks of size `block_size`.
fn blocked_se(x: &[f64], block_size: usize) -> (f64, usize) {
    let means = block_means(x, block_size);
    let n_b = means.len();
    ((sample_variance(&means) / n_b as f64).sqrt(), n_b)
}

/// t statistic of the slope of a least-squares line through `y` against its index.
pub fn drift_t(y: &[f64]) -> f64 {
    trend(y).1
}

/// The slope (per index step) of a least-squares line through `y` against its index, and the
/// slope's t statistic (slope / its standard error; 0 for fewer than three values).
pub fn trend(y: &[f64]) -> (f64, f64) {
    let n = y.len();
    if n < 3 {
        return (0.0, 0.0);
    }
    let k_mean = (n - 1) as f64 / 2.0;
    let y_mean = mean(y);
    let mut sxx = 0.0;
    let mut sxy = 0.0;
    for (k, &v) in y.iter().enumerate() {
        let dk = k as f64 - k_mean;
        sxx += dk * dk;
        sxy += dk * (v - y_mean);
    }
    let slope = sxy / sxx;
    let intercept = y_mean - slope * k_mean;
    let ss_res: f64 = y
        .iter()
        .enumerate()
        .map(|(k, &v)| {
            let r = v - intercept - slope * k as f64;
            r * r
        })
        .sum();
    let se_slope = (ss_res / (n - 2) as f64 / sxx).sqrt();
    let t = if se_slope > 0.0 {
        slope / se_slope
    } else if slope == 0.0 {
        0.0
    } else {
        f64::INFINITY.copysign(slope)
    };
    (slope, t)
}

/// Block-averages `x` (see the module docs). Needs at least `min_blocks` ≥ 2 samples.
pub fn block_average(x: &[f64], min_blocks: usize) -> Result<BlockAverage, AnalysisError> {
    block_average_with(x, min_blocks, PLATEAU_SIGMAS, PLATEAU_OFFSET)
}

/// Error bars (δ of the larger block size) within which a larger block size must agree.
const PLATEAU_SIGMAS: f64 = 2.0;
/// Doublings past the plateau start at which the standard error is read.
const PLATEAU_OFFSET: usize = 1;

fn block_average_with(
    x: &[f64],
    min_blocks: usize,
    sigmas: f64,
    offset: usize,
) -> Result<BlockAverage, AnalysisError> {
    let min_blocks = min_blocks.max(2);
    if x.len() < min_blocks {
        return Err(AnalysisError::TooFewSamples {
            have: x.len(),
            need: min_blocks,
        });
    }
    if let Some(bad) = x.iter().find(|v| !v.is_finite()) {
        return Err(AnalysisError::InvalidInput {
            name: "series value",
            value: format!("{bad}"),
            allowed: "finite numbers",
        });
    }
    // Candidate block sizes 1, 2, 4, … with at least min_blocks blocks.
    let mut levels: Vec<(usize, f64, f64, usize)> = Vec::new(); // (b, s, δ, n_b)
    let mut b = 1usize;
    while x.len() / b >= min_blocks {
        let (s, n_b) = blocked_se(x, b);
        let delta = s / (2.0 * (n_b as f64 - 1.0)).sqrt();
        levels.push((b, s, delta, n_b));
        b *= 2;
    }
    let mut chosen = levels.len() - 1;
    let mut plateau_found = false;
    for i in 0..levels.len() {
        let s_i = levels[i].1;
        if levels[i + 1..]
            .iter()
            .all(|&(_, s, d, _)| s - sigmas * d <= s_i)
        {
            // A plateau needs at least one larger block size confirming it.
            plateau_found = i + 1 < levels.len();
            chosen = (i + offset).min(levels.len() - 1);
            break;
        }
    }
    let (block_size, s, _, n_blocks) = levels[chosen];
    let m = mean(x);
    let var = sample_variance(x);
    let n_eff = if s > 0.0 {
        (var / (s * s)).min(x.len() as f64)
    } else {
        x.len() as f64
    };
    let drift = drift_t(&block_means(x, block_size));
    Ok(BlockAverage {
        mean: m,
        se: s,
        n_eff,
        block_size,
        n_blocks,
        plateau_found,
        drift_t: drift,
    })
}

/// Block average of a quantity f(means) by the delta method: `value` is f at the means and
/// `residual` the linearised per-sample deviation Σ_j ∂f/∂x̄_j (x_j(t) − x̄_j), whose blocked
/// standard error is that of f.
pub fn delta_method(
    value: f64,
    residual: &[f64],
    min_blocks: usize,
) -> Result<BlockAverage, AnalysisError> {
    let mut avg = block_average(residual, min_blocks)?;
    avg.mean = value;
    Ok(avg)
}

/// Ratio R = x̄/ȳ of two simultaneous series with its blocked standard error (delta method).
pub fn ratio_of_means(
    numerator: &[f64],
    denominator: &[f64],
    min_blocks: usize,
) -> Result<BlockAverage, AnalysisError> {
    if numerator.len() != denominator.len() {
        return Err(AnalysisError::ColumnLength {
            column: "ratio denominator",
            have: denominator.len(),
            need: numerator.len(),
        });
    }
    let x_mean = mean(numerator);
    let y_mean = mean(denominator);
    if !(y_mean.is_finite() && y_mean != 0.0) {
        return Err(AnalysisError::InvalidInput {
            name: "ratio denominator mean",
            value: format!("{y_mean}"),
            allowed: "finite and non-zero",
        });
    }
    let r = x_mean / y_mean;
    let residual: Vec<f64> = numerator
        .iter()
        .zip(denominator)
        .map(|(x, y)| ((x - x_mean) - r * (y - y_mean)) / y_mean)
        .collect();
    delta_method(r, &residual, min_blocks)
}

/// Combines independent relative errors of a product/quotient: for f = a·b or a/b,
/// se_f/|f| = √((se_a/a)² + (se_b/b)²). `n_eff` is the smaller of the two.
pub fn combine_independent(value: f64, parts: &[Estimate]) -> Estimate {
    let mut rel2 = 0.0;
    let mut n_eff = f64::INFINITY;
    for p in parts {
        let rel = p.se / p.mean;
        rel2 += rel * rel;
        n_eff = n_eff.min(p.n_eff);
    }
    Estimate {
        mean: value,
        se: value.abs() * rel2.sqrt(),
        n_eff,
    }
}

/// An estimate that could not be made: mean, se and n_eff all NaN.
pub fn nan_estimate() -> Estimate {
    Estimate {
        mean: f64::NAN,
        se: f64::NAN,
        n_eff: f64::NAN,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testing::GaussianStream;

    /// AR(1) x_t = φ x_{t−1} + ε_t with var(ε) = 1 − φ² (unit stationary variance).
    fn ar1(phi: f64, n: usize, seed: u64) -> Vec<f64> {
        let mut g = GaussianStream::new(seed);
        let sd = (1.0 - phi * phi).sqrt();
        let mut x = g.next(); // stationary start
        let mut out = Vec::with_capacity(n);
        for _ in 0..n {
            out.push(x);
            x = phi * x + sd * g.next();
        }
        out
    }

    #[test]
    fn block_se_of_ar1_matches_analytic() {
        // se² = σ² (1 + φ)/((1 − φ) n) for large n; σ² = 1.
        let phi = 0.8;
        let n = 1 << 14;
        let analytic = ((1.0 + phi) / ((1.0 - phi) * n as f64)).sqrt();
        let seeds = 40;
        let mut ratio_sum = 0.0;
        for seed in 0..seeds {
            let x = ar1(phi, n, 1000 + seed);
            let avg = block_average(&x, 16).unwrap();
            assert!(avg.plateau_found, "seed {seed}: no plateau");
            let ratio = avg.se / analytic;
            // One series: the estimate's own scatter is ≈ 6 %.
            assert!(
                (ratio - 1.0).abs() < 0.25,
                "seed {seed}: se/analytic = {ratio}"
            );
            ratio_sum += ratio;
        }
        let ratio = ratio_sum / seeds as f64;
        assert!((ratio - 1.0).abs() < 0.10, "mean se/analytic = {ratio}");
        // The naive (b = 1) error would be 3× too small: the tolerance separates them.
        assert!(analytic / (1.0 / (n as f64).sqrt()) > 2.9);
    }

    #[test]
    fn white_noise_n_eff_is_close_to_n() {
        let mut g = GaussianStream::new(7);
        let x: Vec<f64> = (0..4096).map(|_| g.next()).collect();
        let avg = block_average(&x, 16).unwrap();
        assert!(avg.n_eff > 0.6 * 4096.0, "n_eff = {}", avg.n_eff);
        assert!(!avg.drifting(3.0));
    }

    #[test]
    fn drifting_series_is_flagged() {
        let mut g = GaussianStream::new(11);
        let x: Vec<f64> = (0..4096).map(|i| g.next() + 2e-3 * i as f64).collect();
        let avg = block_average(&x, 16).unwrap();
        assert!(avg.drifting(3.0), "drift_t = {}", avg.drift_t);
    }

    #[test]
    fn single_block_size_is_no_plateau() {
        let mut g = GaussianStream::new(3);
        let x: Vec<f64> = (0..20).map(|_| g.next()).collect();
        let avg = block_average(&x, 16).unwrap();
        assert_eq!(avg.block_size, 1);
        assert!(!avg.plateau_found);
    }

    #[test]
    fn too_short_series_is_a_typed_error() {
        assert_eq!(
            block_average(&[1.0, 2.0], 8),
            Err(AnalysisError::TooFewSamples { have: 2, need: 8 })
        );
    }

    #[test]
    fn ratio_of_means_of_proportional_series_has_zero_error() {
        let y: Vec<f64> = (0..64).map(|i| 1.0 + (i as f64 * 0.37).sin()).collect();
        let x: Vec<f64> = y.iter().map(|v| 0.25 * v).collect();
        let r = ratio_of_means(&x, &y, 8).unwrap();
        assert!((r.mean - 0.25).abs() < 1e-14);
        assert!(r.se < 1e-14);
    }
}
