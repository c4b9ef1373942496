//! granrheo-analysis: pure functions over simulation records — steady-state detection, block
//! averages, observables, histograms, nonlinear fitting (faer) and the paper's model equations.
#![warn(missing_docs)]

pub mod blocks;
pub mod campaign;
pub mod case;
pub mod contacts;
pub mod error;
pub mod fit;
pub mod fits;
pub mod histogram;
pub mod models;
pub mod observables;
pub mod observe;
pub mod paper;
pub mod profile;
pub mod records;
pub mod regime;
pub mod slab;
pub mod steady;
pub mod stopping;
#[cfg(test)]
pub(crate) mod testing;

pub use error::AnalysisError;
pub use observe::{observe_case, CaseMeta, CaseObservation, ObserveSettings, Wanted};
pub use records::{ContactColumns, SnapshotFrame, SphereColumns, WallSeries};
