//! granrheo-sim: a deterministic Hertz–Mindlin DEM engine for constant-pressure simple shear.
//!
//! The engine prints nothing and knows no files. Inputs are the validated specs in [`spec`];
//! outputs are the plain records in [`record`], handed to a [`record::Recorder`].
//!
//! Entry points (implemented in the engine modules):
//! - `pack(&PackSpec) -> Result<Packing, SimError>`: walls, insertion, compression at σ_n.
//! - `shear(&Packing, &ShearSpec, &mut dyn Recorder) -> Result<ShearSummary, SimError>`.
#![warn(missing_docs)]

pub mod record;
pub mod spec;
