//! Nonlinear least-squares fitting: a weighted, box-bounded Levenberg–Marquardt solver.
pub mod lm;

pub use lm::{
    levenberg_marquardt, GradientFn, JacobianMethod, LeastSquares, LmFit, LmOptions, LmOutcome,
    ModelFn, Parameter, Termination,
};
