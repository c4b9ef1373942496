//! granrheo-analysis: pure functions over simulation records — steady-state detection, block
//! averages, observables, histograms, nonlinear fitting (faer) and the paper's model equations.
#![warn(missing_docs)]

pub mod case;
pub mod fit;
pub mod fits;
pub mod models;
