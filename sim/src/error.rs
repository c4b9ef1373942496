//! Typed engine errors. Every message names what went wrong with the numbers needed to fix it:
//! a parameter with its value and allowed range, or a step with the sphere tags and the quantity.

use std::fmt;

/// Everything the engine can refuse or stop on.
#[derive(Clone, Debug, PartialEq)]
pub enum SimError {
    /// A configuration value outside its allowed range (found before any work is done).
    InvalidParameter {
        /// Dotted name of the parameter, e.g. `numerics.dt_fraction`.
        parameter: &'static str,
        /// The value given.
        value: f64,
        /// The allowed range, in words.
        allowed: String,
    },
    /// A packing handed to the shear stage that the engine cannot use.
    InvalidPacking {
        /// What is wrong with it.
        reason: String,
    },
    /// A checkpoint that does not belong to the run it was to continue.
    InvalidCheckpoint {
        /// What does not fit.
        reason: String,
    },
    /// The numerical guard stopped the run.
    Unstable {
        /// Step index (since the start of the stage) at which the guard fired.
        step: u64,
        /// Tags of the spheres involved (one or two).
        tags: Vec<u32>,
        /// Which quantity failed: `non-finite state`, `overlap/diameter`, `kinetic energy`.
        quantity: &'static str,
        /// Its value.
        value: f64,
        /// The limit it crossed.
        limit: f64,
    },
    /// Random insertion could not place every sphere.
    InsertionFailed {
        /// Spheres placed.
        placed: usize,
        /// Spheres requested.
        requested: usize,
    },
    /// Compression reached its step limit before the kinetic-energy criterion was met.
    PackingNotSettled {
        /// Steps taken.
        steps: u64,
        /// Which phase ran out of steps: the approach of the top wall or the settling.
        phase: &'static str,
        /// Mobile kinetic energy per sphere at the end, in units of σ_n d̄³.
        kinetic_energy_per_sphere: f64,
        /// Top-wall kinetic energy per mobile sphere at the end, same units.
        wall_kinetic_energy_per_sphere: f64,
        /// The kinetic-energy tolerance asked for, same units.
        tolerance: f64,
        /// |F_z − σ_n A| / (σ_n A) on the top wall at the end.
        force_error: f64,
        /// The force tolerance of the settling test.
        force_tolerance: f64,
    },
}

impl fmt::Display for SimError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SimError::InvalidParameter { parameter, value, allowed } => {
                write!(f, "invalid parameter {parameter} = {value:e}: allowed {allowed}")
            }
            SimError::InvalidPacking { reason } => write!(f, "invalid packing: {reason}"),
            SimError::InvalidCheckpoint { reason } => write!(f, "invalid checkpoint: {reason}"),
            SimError::Unstable { step, tags, quantity, value, limit } => write!(
                f,
                "numerical guard at step {step}: {quantity} = {value:e} (limit {limit:e}) for sphere tag(s) {tags:?}"
            ),
            SimError::InsertionFailed { placed, requested } => write!(
                f,
                "random insertion placed only {placed} of {requested} spheres in the dilute column"
            ),
            SimError::PackingNotSettled {
                steps,
                phase,
                kinetic_energy_per_sphere: ke,
                wall_kinetic_energy_per_sphere: wall_ke,
                tolerance,
                force_error,
                force_tolerance,
            } => {
                // Name only the criteria that are still unmet, with their numbers (a NaN is
                // unmet: `is_some_and(is_lt)` is false for it).
                let below = |a: f64, b: f64| a.partial_cmp(&b).is_some_and(|o| o.is_lt());
                let mut unmet = Vec::new();
                if !below(*ke, *tolerance) {
                    unmet.push(format!(
                        "kinetic energy per sphere {ke:.3e} σ_n d̄³ ≥ tolerance {tolerance:e}"
                    ));
                }
                if !below(*wall_ke, *tolerance) {
                    unmet.push(format!(
                        "top-wall kinetic energy per sphere {wall_ke:.3e} σ_n d̄³ ≥ tolerance {tolerance:e}"
                    ));
                }
                if below(*force_tolerance, *force_error) || force_error.is_nan() {
                    unmet.push(format!(
                        "wall force off σ_n A by {force_error:.3e} > {force_tolerance:e}"
                    ));
                }
                if unmet.is_empty() {
                    unmet.push("every criterion met only at the last step".to_owned());
                }
                write!(
                    f,
                    "compression not settled after {steps} steps (step limit reached during the {phase}): {}",
                    unmet.join("; ")
                )
            }
        }
    }
}

impl std::error::Error for SimError {}

#[cfg(test)]
mod tests {
    use super::SimError;

    fn not_settled(ke: f64, wall_ke: f64, force_error: f64) -> String {
        SimError::PackingNotSettled {
            steps: 50_000,
            phase: "settling",
            kinetic_energy_per_sphere: ke,
            wall_kinetic_energy_per_sphere: wall_ke,
            tolerance: 1e-6,
            force_error,
            force_tolerance: 0.05,
        }
        .to_string()
    }

    /// Issue 14 item 8: the message names the criterion that failed, never a satisfied one as
    /// if it had failed ("1.62e-9 > tolerance 1e-6").
    #[test]
    fn not_settled_names_only_the_unmet_criteria() {
        let m = not_settled(1.62e-9, 1e-12, 0.2);
        assert!(m.contains("wall force off σ_n A by 2.000e-1 > 5e-2"), "{m}");
        assert!(!m.contains("kinetic energy per sphere"), "{m}");
        assert!(m.contains("during the settling"), "{m}");
        let m = not_settled(3e-5, 1e-12, 0.01);
        assert!(
            m.contains("kinetic energy per sphere 3.000e-5 σ_n d̄³ ≥ tolerance 1e-6"),
            "{m}"
        );
        assert!(!m.contains("wall force"), "{m}");
        let m = not_settled(f64::NAN, 1e-12, 0.01);
        assert!(m.contains("kinetic energy per sphere NaN"), "{m}");
    }
}
