//! The DeGiuli et al. flow regime of a case, as in the paper's Fig. 1(c).
//!
//! Source: E. DeGiuli, J. N. McElwaine and M. Wyart, "Phase diagram for inertial granular
//! flows", Phys. Rev. E 94, 012904 (2016), arXiv:1509.03512. In the (I, μ_p) plane, for
//! 10⁻⁴ ≲ I ≲ 10⁻¹, they find three regimes distinguished by the dominant dissipation:
//! *frictionless* (collisional dissipation, small μ_p), *frictional sliding* (sliding friction
//! dominates) and *rolling* (large μ_p at small I: contacts stop sliding and dissipation is
//! collisional again). Both boundaries move to larger μ_p as I grows.
//!
//! What is implemented, and how sure it is: the classification uses two power-law boundaries
//! in the plane,
//!
//! - frictionless when μ_p < A_fl · I^a_fl,
//! - rolling when μ_p > A_roll · I^a_roll (checked first),
//! - frictional sliding otherwise,
//!
//! with defaults A_fl = 1, a_fl = 1/2 and A_roll = 10, a_roll = 1/2. The exact published
//! boundary lines could not be consulted while writing this code; the defaults are an
//! approximate reading chosen to reproduce the qualitative diagram (positive slopes, rolling
//! only at large μ_p and small I) and the paper's own statement about its campaign (μ_p from
//! 10⁻⁵ to 0.4: most cases frictionless or sliding, a few at μ_p = 0.4 and the lowest I
//! rolling: with these defaults μ_p = 0.4 rolls below I ≈ 1.6·10⁻³). The boundaries are
//! parameters ([`RegimeBoundaries`]), part of the observe settings, so a better reading changes
//! only the observe stage.

use crate::case::FlowRegime;

/// Power-law regime boundaries μ_p = A I^a (module docs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RegimeBoundaries {
    /// A_fl: frictionless below μ_p = A_fl I^a_fl.
    pub frictionless_prefactor: f64,
    /// a_fl.
    pub frictionless_exponent: f64,
    /// A_roll: rolling above μ_p = A_roll I^a_roll.
    pub rolling_prefactor: f64,
    /// a_roll.
    pub rolling_exponent: f64,
}

impl Default for RegimeBoundaries {
    fn default() -> Self {
        RegimeBoundaries {
            frictionless_prefactor: 1.0,
            frictionless_exponent: 0.5,
            rolling_prefactor: 10.0,
            rolling_exponent: 0.5,
        }
    }
}

impl RegimeBoundaries {
    /// μ_p on the frictionless / frictional-sliding boundary at `inertial_number`.
    pub fn frictionless_boundary(&self, inertial_number: f64) -> f64 {
        self.frictionless_prefactor * inertial_number.powf(self.frictionless_exponent)
    }

    /// μ_p on the frictional-sliding / rolling boundary at `inertial_number`.
    pub fn rolling_boundary(&self, inertial_number: f64) -> f64 {
        self.rolling_prefactor * inertial_number.powf(self.rolling_exponent)
    }
}

/// Regime of a case with inertial number I and friction μ_p; None when I is not finite and
/// positive or μ_p is negative or not finite.
pub fn flow_regime(
    inertial_number: f64,
    mu_p: f64,
    boundaries: &RegimeBoundaries,
) -> Option<FlowRegime> {
    if !(inertial_number.is_finite() && inertial_number > 0.0 && mu_p.is_finite() && mu_p >= 0.0) {
        return None;
    }
    if mu_p > boundaries.rolling_boundary(inertial_number) {
        Some(FlowRegime::Rolling)
    } else if mu_p < boundaries.frictionless_boundary(inertial_number) {
        Some(FlowRegime::Frictionless)
    } else {
        Some(FlowRegime::FrictionalSliding)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn regimes_follow_the_stated_boundaries() {
        let b = RegimeBoundaries::default();
        // μ_p = 1e-5 is frictionless across the paper's range of I.
        for i in [1e-4, 1e-2, 0.5] {
            assert_eq!(flow_regime(i, 1e-5, &b), Some(FlowRegime::Frictionless));
        }
        // μ_p = 0.1: sliding below I = 0.01, frictionless above.
        assert_eq!(
            flow_regime(5e-3, 0.1, &b),
            Some(FlowRegime::FrictionalSliding)
        );
        assert_eq!(flow_regime(2e-2, 0.1, &b), Some(FlowRegime::Frictionless));
        // μ_p = 0.4: rolling below I = (0.04)² = 1.6e-3.
        assert_eq!(flow_regime(1e-3, 0.4, &b), Some(FlowRegime::Rolling));
        assert_eq!(
            flow_regime(2e-3, 0.4, &b),
            Some(FlowRegime::FrictionalSliding)
        );
        assert_eq!(flow_regime(f64::NAN, 0.4, &b), None);
    }
}
