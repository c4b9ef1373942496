//! Adaptive sampling: has a shear run sampled enough?
//!
//! A run is checked at fixed strain intervals (the pipeline's recorder calls [`assess`] with
//! the samples recorded so far, so the decision depends only on recorded data and is as
//! deterministic as the run). It may stop when
//! - the wall series are stationary by the observe stage's own trust criteria, evaluated with
//!   [`STOP_MIN_BLOCKS`] blocks and the default drift threshold: the steady-state onset is not
//!   at the detector's search limit, the blocked standard errors of τ, σ_n and H reached their
//!   plateau, and none of their block means drifts beyond 3 standard errors of the slope;
//! - the steady window is at least [`MIN_STEADY_STRAIN`] long;
//! - the relative standard error of μ_eff is at most the target.
//!
//! Slow dilation is what made the tall high-I cases fail (the cell starts at the packing's φ and
//! dilates for several strains: in quick's μ_p = 0.4, I = 0.3 case H still grows by 1.9 % from
//! strain 1.5 to 5.5 while μ_eff's block means show no clear trend). The H series carries it: its
//! block means drift (|t| ≫ 3) or its blocked se finds no plateau, so such a run does not stop
//! early however small μ_eff's se is, and at the cap it is reported as still drifting.

use crate::error::AnalysisError;
use crate::observe::{observe_case, CaseMeta, ObserveSettings, Wanted};
use crate::records::WallSeries;

/// Fewest blocks the stopping test's block averages use (the observe stage's default).
pub const STOP_MIN_BLOCKS: usize = 16;

/// Shortest steady window a run may stop on, in strain (one strain unit: the structure has
/// turned over at least once).
pub const MIN_STEADY_STRAIN: f64 = 1.0;

/// Why a shear run ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StopReason {
    /// No adaptive sampling: the whole protocol strain was run.
    FixedStrain,
    /// Stationary and μ_eff's relative se at or below the target before the cap.
    TargetMet,
    /// Stationary at the cap, the target not met.
    CapReached,
    /// At the cap and still drifting (or never stationary): the case is not trusted.
    DriftingAtCap,
}

impl StopReason {
    /// The name written in artifacts (`stop_reason` column).
    pub fn name(self) -> &'static str {
        match self {
            StopReason::FixedStrain => "fixed_strain",
            StopReason::TargetMet => "target_met",
            StopReason::CapReached => "cap_reached",
            StopReason::DriftingAtCap => "drifting_at_cap",
        }
    }

    /// The reason of a name written by [`StopReason::name`].
    pub fn from_name(name: &str) -> Option<StopReason> {
        [
            StopReason::FixedStrain,
            StopReason::TargetMet,
            StopReason::CapReached,
            StopReason::DriftingAtCap,
        ]
        .into_iter()
        .find(|r| r.name() == name)
    }
}

/// The stopping test's view of a run so far.
#[derive(Clone, Debug, PartialEq)]
pub struct Assessment {
    /// The wall series pass the trust criteria and the steady window is long enough.
    pub stationary: bool,
    /// se(μ_eff)/|μ_eff| over the steady window (∞ when it cannot be estimated).
    pub mu_rel_se: f64,
    /// Strain of the steady window.
    pub steady_strain: f64,
    /// Why the series are not stationary (empty when they are).
    pub reasons: Vec<String>,
}

impl Assessment {
    /// True when the run may stop with relative se target `target_mu_rel_se`.
    pub fn target_met(&self, target_mu_rel_se: f64) -> bool {
        self.stationary && self.mu_rel_se <= target_mu_rel_se
    }

    /// The reason a run that ends here (at the cap) ended.
    pub fn reason_at_cap(&self) -> StopReason {
        if self.stationary {
            StopReason::CapReached
        } else {
            StopReason::DriftingAtCap
        }
    }
}

/// Assesses the samples of a run so far (module docs). Too few samples for the block averages
/// is "not stationary", not an error.
pub fn assess(series: &WallSeries, meta: &CaseMeta) -> Result<Assessment, AnalysisError> {
    let settings = ObserveSettings {
        min_blocks: STOP_MIN_BLOCKS,
        wanted: Wanted::WALLS_ONLY,
        ..ObserveSettings::default()
    };
    let obs = match observe_case(series, &[], meta, &settings) {
        Ok(obs) => obs,
        Err(AnalysisError::TooFewSamples { have, need }) => {
            return Ok(Assessment {
                stationary: false,
                mu_rel_se: f64::INFINITY,
                steady_strain: 0.0,
                reasons: vec![format!("{have} samples, the test needs {need}")],
            })
        }
        Err(e) => return Err(e),
    };
    let last = series.strain.last().copied().unwrap_or(0.0);
    let steady_strain = last - obs.steady.onset_strain;
    let mut reasons = obs.untrusted_reasons;
    if steady_strain < MIN_STEADY_STRAIN {
        reasons.push(format!(
            "steady window {steady_strain:.2} strain, shorter than {MIN_STEADY_STRAIN}"
        ));
    }
    let mu = obs.row.mu_eff;
    let mu_rel_se = if mu.se.is_finite() && mu.mean != 0.0 {
        mu.se / mu.mean.abs()
    } else {
        f64::INFINITY
    };
    Ok(Assessment {
        stationary: reasons.is_empty(),
        mu_rel_se,
        steady_strain,
        reasons,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testing::{case_meta as meta, synthetic_walls};

    /// μ_eff = 0.4 with 5 % white noise on the forces; H = 20 mm growing by `dilation`
    /// (relative) per unit strain, with 0.1 % noise; `n` samples over `strain` strain.
    fn series(n: usize, strain: f64, dilation: f64, seed: u64) -> WallSeries {
        synthetic_walls(n, strain, |_| 1.0, |e| 1.0 + dilation * e, seed)
    }

    #[test]
    fn a_stationary_run_meets_a_target_its_se_reaches() {
        // 2000 white-noise samples: μ_eff's relative se ≈ √2 · 0.05 / √2000 ≈ 0.0016.
        let a = assess(&series(2000, 4.0, 0.0, 1), &meta()).unwrap();
        assert!(a.stationary, "{:?}", a.reasons);
        assert!((0.0010..0.0025).contains(&a.mu_rel_se), "{}", a.mu_rel_se);
        assert!(a.target_met(0.003));
        assert!(!a.target_met(0.0005));
        assert_eq!(a.reason_at_cap(), StopReason::CapReached);
    }

    #[test]
    fn slow_dilation_is_not_stationary_however_precise_mu_is() {
        // H grows 0.5 % per strain (quick's I = 0.3 case: 1.9 % over 4 strains) under 0.1 %
        // noise: the H drift test must refuse to stop although μ_eff is flat and precise.
        let a = assess(&series(2000, 4.0, 0.005, 2), &meta()).unwrap();
        assert!(!a.stationary);
        assert!(a.mu_rel_se < 0.003);
        assert!(!a.target_met(0.01));
        assert!(
            a.reasons.iter().any(|r| r.starts_with("height")),
            "{:?}",
            a.reasons
        );
        assert_eq!(a.reason_at_cap(), StopReason::DriftingAtCap);
    }

    #[test]
    fn a_short_window_or_few_samples_does_not_stop() {
        let a = assess(&series(2000, 0.8, 0.0, 3), &meta()).unwrap();
        assert!(!a.stationary);
        assert!(a.reasons.iter().any(|r| r.contains("steady window")));
        let b = assess(&series(10, 2.0, 0.0, 4), &meta()).unwrap();
        assert!(!b.stationary && b.mu_rel_se.is_infinite());
    }

    #[test]
    fn reason_names_round_trip() {
        for r in [
            StopReason::FixedStrain,
            StopReason::TargetMet,
            StopReason::CapReached,
            StopReason::DriftingAtCap,
        ] {
            assert_eq!(StopReason::from_name(r.name()), Some(r));
        }
        assert_eq!(StopReason::from_name("bored"), None);
    }
}
