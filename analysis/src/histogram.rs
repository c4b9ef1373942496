//! Probability densities of contact-force magnitudes and their exponential tail.
//!
//! A histogram of values x_k (already divided by a force unit: the mean ⟨f⟩, or ⟨m_p⟩g) over
//! bins [e_j, e_{j+1}) has density P_j = n_j / (N (e_{j+1} − e_j)), so Σ P_j Δ_j = 1 over the
//! values in range. Linear bins span [0, max x]; logarithmic bins span [min x, max x] over the
//! strictly positive values (zero tangential forces of frictionless contacts are left out of
//! the log histogram, and its N counts only the positive values). Negative values — a slightly
//! attractive f_n of an opening contact under the unclamped normal law — are left out of both,
//! so N counts the values in range and the density integrates to 1 over them.
//!
//! The tail rate λ of P(x) ≈ A e^{−λx} is the slope of a weighted least-squares line through
//! (x_j, ln P_j) over the linear bins with centre x_j ≥ `tail_from` and at least
//! [`TAIL_MIN_COUNT`] counts, weighted by n_j (var ln P_j ≈ 1/n_j for Poisson counts).

use crate::error::AnalysisError;

/// Fewest counts a bin needs to enter the tail fit.
pub const TAIL_MIN_COUNT: u64 = 5;

/// Which force a histogram describes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum ForceQuantity {
    /// |f| = √(f_n² + |f_t|²).
    Total,
    /// f_n.
    Normal,
    /// |f_t|.
    Tangential,
}

impl ForceQuantity {
    /// Short name (`f`, `f_n`, `f_t`).
    pub fn name(self) -> &'static str {
        match self {
            ForceQuantity::Total => "f",
            ForceQuantity::Normal => "f_n",
            ForceQuantity::Tangential => "f_t",
        }
    }
}

/// The force unit a histogram's abscissa is divided by.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum ForceUnit {
    /// The mean of the same quantity, ⟨f⟩.
    Mean,
    /// The mean mobile-sphere weight ⟨m_p⟩g (g = 9.81 m/s²).
    MeanWeight,
}

/// Bin layout.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Binning {
    /// Equal widths from 0.
    Linear,
    /// Equal widths in ln x over the positive values.
    Logarithmic,
}

/// A probability density of a normalised force.
#[derive(Clone, Debug, PartialEq)]
pub struct ForceHistogram {
    /// The force described.
    pub quantity: ForceQuantity,
    /// The unit the abscissa is divided by.
    pub unit: ForceUnit,
    /// Bin layout.
    pub binning: Binning,
    /// The unit's value, N.
    pub unit_n: f64,
    /// Bin edges (len = bins + 1), in units of `unit_n`.
    pub edges: Vec<f64>,
    /// Counts per bin.
    pub counts: Vec<u64>,
    /// Probability density per bin (per unit of the normalised abscissa).
    pub density: Vec<f64>,
    /// Values counted.
    pub n_values: u64,
}

impl ForceHistogram {
    /// Σ P_j Δ_j (1 when any value was counted).
    pub fn integral(&self) -> f64 {
        self.density
            .iter()
            .zip(self.edges.windows(2))
            .map(|(p, e)| p * (e[1] - e[0]))
            .sum()
    }

    /// Bin centres (arithmetic for linear bins, geometric for logarithmic ones).
    pub fn centres(&self) -> Vec<f64> {
        self.edges
            .windows(2)
            .map(|e| match self.binning {
                Binning::Linear => 0.5 * (e[0] + e[1]),
                Binning::Logarithmic => (e[0] * e[1]).sqrt(),
            })
            .collect()
    }
}

/// Histogram of `values` (already normalised) with `bins` bins (see the module docs).
pub fn histogram(
    values: &[f64],
    bins: usize,
    binning: Binning,
    quantity: ForceQuantity,
    unit: ForceUnit,
    unit_n: f64,
) -> Result<ForceHistogram, AnalysisError> {
    if bins == 0 {
        return Err(AnalysisError::InvalidInput {
            name: "histogram bins",
            value: "0".into(),
            allowed: "≥ 1",
        });
    }
    let used: Vec<f64> = match binning {
        Binning::Linear => values
            .iter()
            .copied()
            .filter(|v| v.is_finite() && *v >= 0.0)
            .collect(),
        Binning::Logarithmic => values
            .iter()
            .copied()
            .filter(|v| v.is_finite() && *v > 0.0)
            .collect(),
    };
    if used.is_empty() {
        return Err(AnalysisError::TooFewSamples { have: 0, need: 1 });
    }
    let max = used.iter().copied().fold(f64::MIN, f64::max);
    let min = used.iter().copied().fold(f64::MAX, f64::min);
    let edges: Vec<f64> = match binning {
        Binning::Linear => {
            let top = if max > 0.0 { max } else { 1.0 };
            (0..=bins).map(|j| top * j as f64 / bins as f64).collect()
        }
        Binning::Logarithmic => {
            let (lo, hi) = if max > min {
                (min.ln(), max.ln())
            } else {
                (min.ln() - 0.5, min.ln() + 0.5)
            };
            (0..=bins)
                .map(|j| {
                    if j == 0 {
                        lo.exp().min(min)
                    } else if j == bins {
                        hi.exp().max(max)
                    } else {
                        (lo + (hi - lo) * j as f64 / bins as f64).exp()
                    }
                })
                .collect()
        }
    };
    let mut counts = vec![0u64; bins];
    for &v in &used {
        // Upper edge belongs to the last bin; search keeps log bins exact.
        let j = edges
            .partition_point(|&e| e <= v)
            .saturating_sub(1)
            .min(bins - 1);
        counts[j] += 1;
    }
    let n = used.len() as u64;
    let density = counts
        .iter()
        .zip(edges.windows(2))
        .map(|(&c, e)| c as f64 / (n as f64 * (e[1] - e[0])))
        .collect();
    Ok(ForceHistogram {
        quantity,
        unit,
        binning,
        unit_n,
        edges,
        counts,
        density,
        n_values: n,
    })
}

/// Exponential tail rate λ of a linear-bin histogram (module docs); NaN with fewer than three
/// usable bins.
pub fn tail_rate(hist: &ForceHistogram, tail_from: f64) -> f64 {
    let centres = hist.centres();
    let rows: Vec<(f64, f64, f64)> = (0..hist.counts.len())
        .filter(|&j| centres[j] >= tail_from && hist.counts[j] >= TAIL_MIN_COUNT)
        .map(|j| (hist.counts[j] as f64, centres[j], hist.density[j].ln()))
        .collect();
    if rows.len() < 3 {
        return f64::NAN;
    }
    let w: f64 = rows.iter().map(|r| r.0).sum();
    let x_mean = rows.iter().map(|r| r.0 * r.1).sum::<f64>() / w;
    let y_mean = rows.iter().map(|r| r.0 * r.2).sum::<f64>() / w;
    let sxx: f64 = rows
        .iter()
        .map(|r| r.0 * (r.1 - x_mean) * (r.1 - x_mean))
        .sum();
    let sxy: f64 = rows
        .iter()
        .map(|r| r.0 * (r.1 - x_mean) * (r.2 - y_mean))
        .sum();
    -sxy / sxx
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testing::GaussianStream;

    fn exponential_samples(n: usize, rate: f64, seed: u64) -> Vec<f64> {
        let mut g = GaussianStream::new(seed);
        (0..n).map(|_| g.exponential() / rate).collect()
    }

    #[test]
    fn histograms_integrate_to_one() {
        let x = exponential_samples(10_000, 1.0, 1);
        for binning in [Binning::Linear, Binning::Logarithmic] {
            let h = histogram(&x, 37, binning, ForceQuantity::Total, ForceUnit::Mean, 1.0).unwrap();
            assert!(
                (h.integral() - 1.0).abs() < 1e-12,
                "{binning:?}: {}",
                h.integral()
            );
            assert_eq!(h.counts.iter().sum::<u64>(), 10_000);
        }
    }

    #[test]
    fn log_histogram_skips_zeros() {
        let x = [0.0, 0.0, 1.0, 2.0, 4.0];
        let h = histogram(
            &x,
            4,
            Binning::Logarithmic,
            ForceQuantity::Tangential,
            ForceUnit::Mean,
            1.0,
        )
        .unwrap();
        assert_eq!(h.n_values, 3);
        assert!((h.integral() - 1.0).abs() < 1e-12);
    }

    #[test]
    fn tail_rate_recovered_from_exponential_samples() {
        // x = f/⟨f⟩ of an exponential P(f) is Exp(1): λ = 1. With 2e5 samples the fitted
        // slope is within 3 % (its statistical error is ≈ 1 %).
        for seed in 0..3 {
            let f = exponential_samples(200_000, 2.5, 10 + seed);
            let mean = f.iter().sum::<f64>() / f.len() as f64;
            let x: Vec<f64> = f.iter().map(|v| v / mean).collect();
            let h = histogram(
                &x,
                60,
                Binning::Linear,
                ForceQuantity::Normal,
                ForceUnit::Mean,
                mean,
            )
            .unwrap();
            let lambda = tail_rate(&h, 1.0);
            assert!((lambda - 1.0).abs() < 0.03, "seed {seed}: λ = {lambda}");
        }
    }
}
