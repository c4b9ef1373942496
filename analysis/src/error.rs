//! Typed errors of the analysis functions (no panics on user input).

use std::fmt;

/// Why an analysis could not produce a result.
#[derive(Clone, Debug, PartialEq)]
pub enum AnalysisError {
    /// A series is too short for the requested statistic.
    TooFewSamples {
        /// Samples available.
        have: usize,
        /// Samples needed.
        need: usize,
    },
    /// No steady state could be identified (or the override lies beyond the data).
    NoSteadyState {
        /// What went wrong, in words.
        reason: String,
    },
    /// Two columns that must have the same length do not.
    ColumnLength {
        /// Name of the offending column.
        column: &'static str,
        /// Its length.
        have: usize,
        /// The length of the reference column.
        need: usize,
    },
    /// A parameter or input value is outside its allowed range.
    InvalidInput {
        /// Name of the parameter or column.
        name: &'static str,
        /// The value (as text, so that any type fits).
        value: String,
        /// What is allowed.
        allowed: &'static str,
    },
    /// A contact refers to a sphere tag that the snapshot does not contain.
    UnknownTag {
        /// The missing tag.
        tag: u32,
    },
}

impl fmt::Display for AnalysisError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            AnalysisError::TooFewSamples { have, need } => {
                write!(f, "too few samples: have {have}, need at least {need}")
            }
            AnalysisError::NoSteadyState { reason } => write!(f, "no steady state: {reason}"),
            AnalysisError::ColumnLength { column, have, need } => write!(
                f,
                "column `{column}` has {have} rows, expected {need} (same as the time column)"
            ),
            AnalysisError::InvalidInput {
                name,
                value,
                allowed,
            } => write!(f, "invalid `{name}` = {value}: allowed {allowed}"),
            AnalysisError::UnknownTag { tag } => {
                write!(
                    f,
                    "contact refers to sphere tag {tag}, absent from the snapshot"
                )
            }
        }
    }
}

impl std::error::Error for AnalysisError {}

/// Checks that `value` is finite and strictly positive.
pub(crate) fn require_positive(name: &'static str, value: f64) -> Result<f64, AnalysisError> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(AnalysisError::InvalidInput {
            name,
            value: format!("{value}"),
            allowed: "finite and > 0",
        })
    }
}
