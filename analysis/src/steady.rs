//! Onset of the steady state.
//!
//! Each monitored signal (τ(t), σ_n(t), H(t)) is truncated by the Marginal Standard Error Rule
//! (MSER, White 1997) applied to batch means of [`MSER_BATCH`] samples (MSER-5): the truncation
//! d minimises MSER(d) = Σ_{k>d} (y_k − ȳ_d)² / (n − d)² over the first half of the batches,
//! i.e. the squared standard error of the remaining mean (without a correlation factor), which
//! trades the bias of a kept transient against the noise of a shorter average. The onset of
//! the case is the latest of the signals' onsets. A minimum at the search limit means the
//! transient may not have ended (`at_search_limit`). A manifest override replaces detection by
//! the first sample whose strain reaches the given value.

use crate::error::AnalysisError;

/// Batch size of MSER-5.
pub const MSER_BATCH: usize = 5;

/// Onset of one signal.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SignalOnset {
    /// First steady sample.
    pub index: usize,
    /// True when the MSER minimum sat at the end of the search range (half the series).
    pub at_search_limit: bool,
}

/// The steady state of a case.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SteadyState {
    /// First sample of the steady state.
    pub onset_index: usize,
    /// Strain at that sample.
    pub onset_strain: f64,
    /// True when the onset came from the manifest rather than detection.
    pub overridden: bool,
    /// True when some signal's MSER minimum sat at the search limit.
    pub at_search_limit: bool,
}

/// MSER-5 truncation of `x` (see the module docs). Needs at least 4 batches.
pub fn mser_onset(x: &[f64]) -> Result<SignalOnset, AnalysisError> {
    let batches: Vec<f64> = x
        .chunks_exact(MSER_BATCH)
        .map(|c| c.iter().sum::<f64>() / MSER_BATCH as f64)
        .collect();
    let n = batches.len();
    if n < 4 {
        return Err(AnalysisError::TooFewSamples {
            have: x.len(),
            need: 4 * MSER_BATCH,
        });
    }
    // Suffix sums for O(n) evaluation; the values are shifted by the last batch to limit
    // cancellation.
    let shift = batches[n - 1];
    let mut suffix_sum = vec![0.0; n + 1];
    let mut suffix_sq = vec![0.0; n + 1];
    for k in (0..n).rev() {
        let y = batches[k] - shift;
        suffix_sum[k] = suffix_sum[k + 1] + y;
        suffix_sq[k] = suffix_sq[k + 1] + y * y;
    }
    let d_max = n / 2;
    let mut best = (f64::INFINITY, 0usize);
    for d in 0..=d_max {
        let m = (n - d) as f64;
        let ss = (suffix_sq[d] - suffix_sum[d] * suffix_sum[d] / m).max(0.0);
        let stat = ss / (m * m);
        if stat < best.0 {
            best = (stat, d);
        }
    }
    Ok(SignalOnset {
        index: best.1 * MSER_BATCH,
        at_search_limit: best.1 == d_max,
    })
}

/// Steady state from several simultaneous signals (the latest onset wins), or from an override
/// strain. `strain` is the strain column of the same samples.
pub fn steady_state(
    signals: &[&[f64]],
    strain: &[f64],
    override_strain: Option<f64>,
) -> Result<SteadyState, AnalysisError> {
    if strain.is_empty() {
        return Err(AnalysisError::TooFewSamples { have: 0, need: 1 });
    }
    if let Some(s0) = override_strain {
        let index =
            strain
                .iter()
                .position(|&s| s >= s0)
                .ok_or_else(|| AnalysisError::NoSteadyState {
                    reason: format!(
                        "onset override at strain {s0} lies beyond the last sample (strain {})",
                        strain[strain.len() - 1]
                    ),
                })?;
        return Ok(SteadyState {
            onset_index: index,
            onset_strain: strain[index],
            overridden: true,
            at_search_limit: false,
        });
    }
    let mut onset_index = 0usize;
    let mut at_limit = false;
    for signal in signals {
        if signal.len() != strain.len() {
            return Err(AnalysisError::ColumnLength {
                column: "steady-state signal",
                have: signal.len(),
                need: strain.len(),
            });
        }
        let onset = mser_onset(signal)?;
        onset_index = onset_index.max(onset.index);
        at_limit |= onset.at_search_limit;
    }
    Ok(SteadyState {
        onset_index,
        onset_strain: strain[onset_index],
        overridden: false,
        at_search_limit: at_limit,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testing::GaussianStream;

    /// Linear ramp from `amplitude` to 0 over strain [0, 1], then flat, plus unit noise.
    fn ramp_plus_noise(amplitude: f64, seed: u64) -> (Vec<f64>, Vec<f64>) {
        let mut g = GaussianStream::new(seed);
        let n = 5000;
        let strain: Vec<f64> = (0..n).map(|i| 5.0 * i as f64 / n as f64).collect();
        let x = strain
            .iter()
            .map(|&s| 1.0 + amplitude * (1.0 - s).max(0.0) + g.next())
            .collect();
        (x, strain)
    }

    #[test]
    fn onset_of_ramp_plus_noise_within_tolerance() {
        // The ramp (10σ at strain 0) ends at strain 1, sample 1000 of 5000. Stated tolerance:
        // the onset lies within [0.85, 1.10] in strain (observed 0.945–1.01 over these seeds);
        // keeping the last 15 % of the ramp biases the mean by < 0.01σ.
        for seed in 0..10 {
            let (x, strain) = ramp_plus_noise(10.0, seed);
            let st = steady_state(&[&x], &strain, None).unwrap();
            assert!(
                (0.85..=1.10).contains(&st.onset_strain),
                "seed {seed}: onset strain {}",
                st.onset_strain
            );
            assert!(!st.at_search_limit);
        }
    }

    #[test]
    fn stationary_series_keeps_most_of_the_run() {
        for seed in 0..10 {
            let (x, strain) = ramp_plus_noise(0.0, 100 + seed);
            let st = steady_state(&[&x], &strain, None).unwrap();
            assert!(
                st.onset_strain < 0.5,
                "seed {seed}: onset {}",
                st.onset_strain
            );
        }
    }

    #[test]
    fn latest_signal_onset_wins() {
        let (a, strain) = ramp_plus_noise(10.0, 1);
        let flat: Vec<f64> = a.iter().map(|_| 1.0).collect();
        let st_a = steady_state(&[&a], &strain, None).unwrap();
        let st = steady_state(&[&flat, &a], &strain, None).unwrap();
        assert_eq!(st.onset_index, st_a.onset_index);
    }

    #[test]
    fn override_picks_first_sample_at_strain() {
        let strain: Vec<f64> = (0..100).map(|i| i as f64 * 0.1).collect();
        let st = steady_state(&[], &strain, Some(2.05)).unwrap();
        assert_eq!(st.onset_index, 21);
        assert!(st.overridden);
        assert!(matches!(
            steady_state(&[], &strain, Some(20.0)),
            Err(AnalysisError::NoSteadyState { .. })
        ));
    }
}
