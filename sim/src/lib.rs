//! granrheo-sim: a deterministic Hertz–Mindlin DEM engine for constant-pressure simple shear.
//!
//! The engine prints nothing and knows no files. Inputs are the validated specs in [`spec`];
//! outputs are the plain records in [`record`], handed to a [`record::Recorder`].
//!
//! Entry points:
//! - [`pack`]`(&PackSpec) -> Result<Packing, SimError>`: walls, insertion, compression at σ_n
//!   ([`pack_observed`] also reports [`PackProgress`]).
//! - [`shear`]`(&Packing, &ShearSpec, &mut dyn Recorder) -> Result<ShearSummary, SimError>`
//!   ([`shear_from`] from a chained start; [`resume_shear`] from a [`SystemCheckpoint`] the
//!   recorder was handed, to the same bytes as a run never stopped).
//! - [`validate_pack`], [`validate_shear`]: every check, before any work.
//!
//! Symbols (SI units throughout): δ overlap, n unit normal from j to i, R_eff, E_eff, G_eff,
//! m_eff effective radius, modulus, shear modulus, mass; k_n = (4/3)√R_eff E_eff,
//! k_t = 8√R_eff G_eff, η_n, η_t = α√(m_eff k_{n,t}); ξ tangential spring; μ_p friction.
//! The contact law is in [`contact`], the time step in [`system`].
//!
//! Determinism contract: the same specs give bitwise the same packing, samples and snapshots for
//! any `numerics.threads` and on every run. All randomness is ChaCha12 from the case seed; all
//! reductions run in a fixed order; non-integer powers in the contact law use square roots only.
#![warn(missing_docs)]

pub mod checkpoint;
pub mod collision;
pub mod contact;
pub mod error;
mod force_pass;
mod integrator;
pub mod lanes;
pub mod material;
pub mod neighbor;
pub mod pack;
pub mod parallel;
pub mod record;
pub mod relax;
pub mod rng;
pub mod shear;
pub mod spec;
pub mod stability;
pub mod system;
pub mod validate;
pub mod vec3;
pub mod wall;

pub use checkpoint::{PairOutput, PairRecord, SystemCheckpoint};
pub use collision::{
    binary_collision, hertz_contact_time_s, impact, measure_restitution, CollisionOutcome, Impact,
    ImpactOutcome, ImpactPartner,
};
pub use contact::{ContactLaw, PairForce, PairKinematics};
pub use error::SimError;
pub use material::{
    alpha_from_restitution, kappa_from_youngs, rayleigh_time_s, restitution_from_alpha,
    restitution_from_alpha_ode, shear_modulus_pa, youngs_from_kappa,
};
pub use pack::{pack, pack_observed, PackProgress};
pub use record::*;
pub use shear::{resume_shear, shear, shear_from, shear_system, shear_system_from};
pub use spec::*;
pub use system::{contact_mass_kg, System, SystemConfig};
pub use wall::TopWallMode;
/// Heap bytes a vector holds (its capacity, not its length).
pub(crate) fn capacity_bytes<T>(v: &Vec<T>) -> usize {
    v.capacity() * std::mem::size_of::<T>()
}

pub use validate::{
    max_stable_dt_fraction, max_stable_dt_fraction_friction, validate_pack, validate_shear,
    MAX_DT_FRACTION,
};
