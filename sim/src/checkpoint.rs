//! The complete dynamic state of a [`crate::System`] between two steps: what a run needs to go
//! on exactly as if it had never stopped.
//!
//! A run stopped after step n and restored from its checkpoint takes step n + 1 from the same
//! bits as the uninterrupted run: positions, velocities and spins, the forces and torques of
//! the last evaluation (the next half kick uses them), the Verlet list with its image shifts
//! and the positions it was built at (the next rebuild happens at the same step), the
//! tangential springs, the per-pair outputs, and the top wall's z, ż and contact force. The
//! pair constants (k_n, η_n) and the thread domains are recomputed from these, by the same
//! functions, so they are not stored.

impl PairOutput {
    /// Whether the pair touched at its last evaluation.
    #[inline(always)]
    pub fn is_touching(&self) -> bool {
        self.touching != 0.0
    }
}

/// What the force pass leaves per pair: the force on i and the torque per radius of its last
/// evaluation (left from an earlier evaluation when not touching: read them only when
/// `touching`).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct PairOutput {
    /// Force on sphere i, N (the opposite acts on j).
    pub force_on_i_n: [f64; 3],
    /// Torque on each sphere per its radius, N (the same for i and j).
    pub torque_per_radius_n: [f64; 3],
    /// 1.0 when the pair touched at the evaluation, else 0.0 (a float, not a bool: the
    /// 56-byte all-f64 record keeps the force pass's copies plain vector moves; with a bool
    /// the pass ran 3.8 % more instructions, measured with callgrind).
    pub touching: f64,
}

/// One Verlet pair as stored: indices (tag order) and the periodic image shift.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct PairRecord {
    /// Lower index.
    pub i: u32,
    /// Higher index.
    pub j: u32,
    /// Shift added to r_i − r_j in x, m.
    pub shift_x_m: f64,
    /// Shift added to r_i − r_j in y, m.
    pub shift_y_m: f64,
}

/// A system's state between two steps ([`crate::System::checkpoint`],
/// [`crate::System::restore`]). Per-sphere vectors are in tag order.
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct SystemCheckpoint {
    /// Steps taken.
    pub step: u64,
    /// Verlet list rebuilds so far.
    pub rebuilds: u64,
    /// Largest squared displacement since the last rebuild, m².
    pub max_disp2_m2: f64,
    /// Top wall reference plane z, m.
    pub z_top_m: f64,
    /// Top wall velocity ż, m/s.
    pub vz_top_m_s: f64,
    /// z force on the top wall from the last evaluation, N.
    pub top_fz_n: f64,
    /// Sphere tags (checked against the system restored into).
    pub tags: Vec<u32>,
    /// Sphere radii, m (checked too: two packings of one size share their tags).
    pub radius_m: Vec<f64>,
    /// Positions, m.
    pub pos_m: Vec<[f64; 3]>,
    /// Velocities, m/s.
    pub vel_m_s: Vec<[f64; 3]>,
    /// Angular velocities, rad/s.
    pub omega_rad_s: Vec<[f64; 3]>,
    /// Force (0..3, N) and torque (3..6, N m) of the last evaluation.
    pub force_torque: Vec<[f64; 6]>,
    /// Positions at the last rebuild, m.
    pub pos_at_build_m: Vec<[f64; 3]>,
    /// The Verlet list, sorted by (i, j).
    pub pairs: Vec<PairRecord>,
    /// Tangential spring of each pair, m (empty without friction).
    pub xi_m: Vec<[f64; 3]>,
    /// Per-pair output of the last evaluation.
    pub pair_out: Vec<PairOutput>,
}
