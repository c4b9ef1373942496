//! physics integration tests (one binary; modules added per concern).

mod contact_law;
mod contact_time;
mod coulomb;
mod drift;
mod energy;
mod guard;
mod momentum;
mod neighbor_lists;
mod packing;
mod periodic;
mod restitution;
mod shear_cell;
mod stability;
mod validation;
mod wall_restitution;
mod walls;
