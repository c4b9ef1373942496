//! The walls, in one place: the rough layer of glued spheres each wall is built from
//! ([`layer`]), and the top wall's drive — fixed or pressure-controlled, its mass and damping,
//! its equation of motion and the mass its spheres bring to a contact ([`drive`]). The system
//! steps the wall through [`TopWallMode::half_kick`], once per half step.

pub mod drive;
pub mod layer;
pub(crate) mod step;

pub use drive::{contact_mass_kg, TopWallMode};
pub use layer::*;
