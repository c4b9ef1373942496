//! Plain records the engine hands out: packings (for the cache), per-sample scalars,
//! snapshots. No I/O here; the pipeline decides what reaches disk.

/// Which body a sphere belongs to.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
#[repr(u8)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum SphereKind {
    /// Free sphere.
    Mobile = 0,
    /// Glued to the bottom wall (moves at −U_w/2 in x).
    BottomWall = 1,
    /// Glued to the top wall (moves at +U_w/2 in x and with the wall in z).
    TopWall = 2,
}

/// State of one sphere. Wall spheres store their position at the time of the record.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct SphereState {
    /// Stable identity; never changes, outputs are sorted by it.
    pub tag: u32,
    /// Body.
    pub kind: SphereKind,
    /// Radius, m.
    pub radius_m: f64,
    /// Position, m (x, y wrapped into [0, L)).
    pub pos_m: [f64; 3],
    /// Velocity, m/s.
    pub vel_m_s: [f64; 3],
    /// Angular velocity, rad/s.
    pub omega_rad_s: [f64; 3],
}

/// A compressed packing: the output of the pack stage and the input of the shear stage.
#[derive(Clone, Debug, PartialEq)]
pub struct Packing {
    /// Periodic length in x, m.
    pub lx_m: f64,
    /// Periodic length in y, m.
    pub ly_m: f64,
    /// Bottom wall's reference plane z (centre plane of its glued spheres), m.
    pub z_bottom_m: f64,
    /// Top wall's reference plane z, m.
    pub z_top_m: f64,
    /// Top wall's z velocity, m/s.
    pub top_wall_vz_m_s: f64,
    /// Every sphere, sorted by tag.
    pub spheres: Vec<SphereState>,
    /// Steps the compression took.
    pub steps: u64,
    /// Mobile kinetic energy at the end, J.
    pub final_kinetic_energy_j: f64,
}

/// Scalars sampled during a run.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Sample {
    /// Step index since the start of the stage.
    pub step: u64,
    /// Time, s.
    pub time_s: f64,
    /// Shear strain U_w t / H₀ (0 during packing).
    pub strain: f64,
    /// Gap H between the walls' reference planes, m.
    pub height_m: f64,
    /// Total contact force on the top wall's spheres from mobile spheres, N.
    pub top_force_n: [f64; 3],
    /// Total contact force on the bottom wall's spheres from mobile spheres, N.
    pub bottom_force_n: [f64; 3],
    /// Translational kinetic energy of mobile spheres, J.
    pub kinetic_translational_j: f64,
    /// Rotational kinetic energy of mobile spheres, J.
    pub kinetic_rotational_j: f64,
    /// Number of touching pairs (δ > 0), wall contacts included.
    pub contacts: u64,
    /// Largest overlap δ, m.
    pub max_overlap_m: f64,
    /// Bulk Cauchy stress of the mobile region (contact + kinetic), row-major, Pa; only when
    /// requested.
    pub bulk_stress_pa: Option<[f64; 9]>,
}

/// One touching pair at a snapshot. Forces act on `tag_i` (the opposite on `tag_j`).
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct ContactState {
    /// Smaller tag of the pair.
    pub tag_i: u32,
    /// Larger tag of the pair.
    pub tag_j: u32,
    /// Normal force magnitude (positive = repulsive), N.
    pub f_n_n: f64,
    /// Tangential force vector on i, N.
    pub f_t_n: [f64; 3],
    /// Overlap δ, m.
    pub delta_m: f64,
    /// Branch vector r_i − r_j (minimum image), m.
    pub branch_m: [f64; 3],
}

/// A full snapshot (only the parts asked for are filled).
#[derive(Clone, Debug, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Snapshot {
    /// Step index.
    pub step: u64,
    /// Time, s.
    pub time_s: f64,
    /// Strain.
    pub strain: f64,
    /// Bottom wall reference plane z, m.
    pub z_bottom_m: f64,
    /// Top wall reference plane z, m.
    pub z_top_m: f64,
    /// Spheres sorted by tag (empty unless particles were requested).
    pub spheres: Vec<SphereState>,
    /// Contacts sorted by (tag_i, tag_j) (empty unless contacts were requested).
    pub contacts: Vec<ContactState>,
}

/// Receiver of what the run loop records (the pipeline implements it).
pub trait Recorder {
    /// A scalar sample.
    fn on_sample(&mut self, sample: &Sample);
    /// A snapshot.
    fn on_snapshot(&mut self, snapshot: &Snapshot);
    /// Progress: strain (or, while packing, a 0..1 fraction) reached. Default: ignore.
    fn on_progress(&mut self, _fraction_done: f64) {}
    /// Asked after every scalar sample but the run's last: true ends the run there (adaptive
    /// sampling). The
    /// answer must depend only on what was recorded, so that a run stops at the same step
    /// every time. Default: never.
    fn should_stop(&mut self) -> bool {
        false
    }
    /// The state at the end of the run, when the spec asked for it
    /// ([`crate::spec::RecordRequest::final_state`]). Default: ignore.
    fn on_final_state(&mut self, _state: &ShearStart) {}
    /// Asked after every scalar sample at which the run goes on (after
    /// [`Recorder::should_stop`]), with the strain reached: true hands the recorder the
    /// system's state there ([`Recorder::on_checkpoint`]). When to checkpoint changes no
    /// result, so the answer may depend on anything (a wall clock too). Default: never.
    fn checkpoint_due(&mut self, _strain: f64) -> bool {
        false
    }
    /// The state after the sample just recorded: [`crate::resume_shear`] from it, with a
    /// recorder holding everything recorded up to here, continues the run bit for bit.
    fn on_checkpoint(&mut self, _checkpoint: &crate::checkpoint::SystemCheckpoint) {}
}

/// A tangential spring ξ of a touching pair, carried from one run into the next.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Spring {
    /// Smaller tag of the pair.
    pub tag_i: u32,
    /// Larger tag of the pair.
    pub tag_j: u32,
    /// ξ, m.
    pub xi_m: [f64; 3],
}

/// Where a shear run starts: a packing (springs empty, no velocity profile) or the final
/// state of an earlier shear run (its springs, and the velocities carrying that run's linear
/// profile at `wall_speed_m_s`). The new run replaces the old profile by its own: every
/// mobile sphere's u_x changes by (U_new − U_old)(z − z_mid)/H, the fluctuations are kept.
#[derive(Clone, Debug, PartialEq)]
pub struct ShearStart {
    /// Box, walls and spheres (the packing, or the earlier run's last state).
    pub packing: Packing,
    /// Tangential springs of the touching pairs, sorted by (tag_i, tag_j).
    pub springs: Vec<Spring>,
    /// Relative wall speed U_w the velocities were sheared at, m/s (0 for a packing).
    pub wall_speed_m_s: f64,
}

impl ShearStart {
    /// A start from a packing: no springs, no profile.
    pub fn from_packing(packing: Packing) -> Self {
        ShearStart {
            packing,
            springs: Vec::new(),
            wall_speed_m_s: 0.0,
        }
    }
}

/// A recorder that keeps nothing.
#[derive(Debug, Default)]
pub struct NullRecorder;

impl Recorder for NullRecorder {
    fn on_sample(&mut self, _sample: &Sample) {}
    fn on_snapshot(&mut self, _snapshot: &Snapshot) {}
}

/// What a finished shear run reports.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ShearSummary {
    /// Steps taken.
    pub steps: u64,
    /// Time step used, s.
    pub dt_s: f64,
    /// Initial gap H₀, m.
    pub initial_height_m: f64,
    /// Neighbour-list rebuilds.
    pub neighbour_rebuilds: u64,
    /// True when the recorder ended the run before `strain_total` ([`Recorder::should_stop`]).
    pub stopped_early: bool,
}
