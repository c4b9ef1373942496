//! Validated-at-construction input types for the engine. The pipeline builds these from a
//! manifest; the engine never reads files. All quantities are SI.

/// Bulk elastic material of a sphere (mobile or glued).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Material {
    /// Young's modulus E, Pa.
    pub youngs_pa: f64,
    /// Poisson's ratio ν, dimensionless, in (−1, 0.5).
    pub poisson: f64,
    /// Density ρ, kg/m³.
    pub density_kg_m3: f64,
}

/// How the Tsuji damping coefficient α is given.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Dissipation {
    /// α itself (the paper: α = 0.9).
    Alpha(f64),
    /// A target coefficient of restitution e in (0, 1]; α is solved for (floor-dependent).
    Restitution(f64),
}

/// What happens to a normal force that turns attractive as a contact opens.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum NormalFloor {
    /// F_n as the paper writes it; may be slightly negative while the contact opens.
    Unclamped,
    /// F_n = max(0, …).
    ClampedAtZero,
}

/// Everything the contact law needs, shared by mobile–mobile and mobile–wall contacts.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactSpec {
    /// Material of every sphere (mobile and glued).
    pub material: Material,
    /// Tsuji damping, as α or as e.
    pub dissipation: Dissipation,
    /// Normal-force floor switch.
    pub normal_floor: NormalFloor,
    /// Inter-particle (and particle–wall-sphere) friction coefficient μ_p ≥ 0.
    pub mu_p: f64,
}

/// Uniform distribution of diameters in [d_min_m, d_max_m].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SizeDistribution {
    /// Smallest diameter, m.
    pub d_min_m: f64,
    /// Largest diameter, m.
    pub d_max_m: f64,
}

/// The periodic shear cell's footprint and population.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CellSpec {
    /// Periodic length in x (shear direction), m.
    pub lx_m: f64,
    /// Periodic length in y (vorticity direction), m.
    pub ly_m: f64,
    /// Number of mobile spheres.
    pub n_mobile: usize,
}

/// Time stepping, neighbour search and parallelism.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Numerics {
    /// Time step as a fraction of the Rayleigh time of the smallest sphere,
    /// t_R = π (d_min/2) √(ρ/G) / (0.1631 ν + 0.8766).
    pub dt_fraction: f64,
    /// Verlet skin, m.
    pub skin_m: f64,
    /// Worker threads (results never depend on it).
    pub threads: usize,
    /// Guard: stop when any overlap exceeds this fraction of the smaller diameter.
    pub max_overlap_fraction: f64,
}

/// Which mass a glued wall sphere brings to the reduced mass m_eff = (1/m_i + 1/m_w)⁻¹ of its
/// contact with a mobile sphere i, and so to the damping η_n = α√(m_eff k_n), η_t = α√(m_eff k_t).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum WallContactMass {
    /// The mass of the body the glued sphere moves with: a prescribed wall (the bottom one, or
    /// the top one while it is driven kinematically) is infinitely heavy, so m_eff = m_i; the
    /// pressure-controlled top wall is one body of mass M_w, so m_eff = m_i M_w/(m_i + M_w).
    /// This is the reduced mass of the two-body collision that actually happens, so a sphere
    /// hitting a wall sees the restitution of the contact law (0.251 at α = 0.9), as in the bulk
    /// and as LAMMPS does for `fix rigid` walls.
    #[default]
    Body,
    /// The glued sphere's own mass, as if it were free (DESIGN §3's "a wall sphere counts with
    /// its own mass"). m_eff ≈ m_i/2 under-damps wall contacts: e ≈ 0.39 instead of 0.25 at
    /// α = 0.9. Kept only to measure what that reading does to the results.
    GluedSphere,
}

/// Top-wall pressure control: M_w z̈ = F_z − σ_n L_x L_y − c_w ż.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WallControl {
    /// Wall mass as a multiple of the mass of one mean mobile sphere times the number of
    /// glued spheres in the wall (1.0: the wall weighs what its spheres weigh).
    pub mass_factor: f64,
    /// Wall damping as a fraction of critical damping of the wall against the packing's
    /// effective stiffness (0 = undamped).
    pub damping_ratio: f64,
    /// The wall sphere's share of a mobile–wall contact's reduced mass.
    pub contact_mass: WallContactMass,
    /// How each wall's layer of glued spheres is built.
    pub layer: WallLayer,
}

/// Construction of a rough wall layer (see `wall::rough_monolayer`): random sequential
/// adsorption, then hole filling. The paper says only "one layer of particles glued on the
/// boundary walls"; how dense and how smooth it is, is a systematic of every number.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WallLayer {
    /// Adsorption attempts per disk of mean size that would fit by area (coverage).
    pub rsa_attempts_per_disk: f64,
    /// Holes are filled while a sphere of this fraction of d_min could sit in them, centred
    /// in the wall's plane: 1 fills exactly the holes a d_min sphere could pass; smaller
    /// values fill ever smaller holes (a denser, smoother layer, as LAMMPS users build it).
    pub hole_fill_fraction: f64,
    /// Glued spheres all of the mean diameter d̄ (true), or drawn from the mobile
    /// distribution (false).
    pub monodisperse: bool,
}

impl WallLayer {
    /// The layer every campaign used before the choice existed: 40 attempts, holes filled
    /// that a d_min sphere could pass, sizes from the distribution (544 spheres per wall in
    /// the paper's box, seed 1).
    pub const NO_PASSABLE_HOLES: WallLayer = WallLayer {
        rsa_attempts_per_disk: 40.0,
        hole_fill_fraction: 1.0,
        monodisperse: false,
    };
}

impl Default for WallLayer {
    fn default() -> Self {
        WallLayer::NO_PASSABLE_HOLES
    }
}

/// The pack stage: insertion and compression at σ_n. Independent of μ_p by design, so that a
/// μ_p sweep shares one packing.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PackSpec {
    /// Contact law used while compressing (the pack stage uses μ_p from here).
    pub contact: ContactSpec,
    /// Diameters of mobile and glued spheres.
    pub sizes: SizeDistribution,
    /// Box and population.
    pub cell: CellSpec,
    /// Confining normal stress σ_n, Pa.
    pub sigma_n_pa: f64,
    /// Case seed of the ChaCha stream used for the walls and the insertion.
    pub seed: u64,
    /// Numerics.
    pub numerics: Numerics,
    /// Top-wall control.
    pub wall: WallControl,
    /// Compression ends when the mobile kinetic energy per sphere falls below this fraction
    /// of σ_n d̄³ (dimensionless).
    pub ke_per_sphere_tolerance: f64,
    /// Hard limit on compression steps (a typed error when reached).
    pub max_steps: u64,
    /// The dynamics of the pressure-controlled settling.
    pub settle: SettleDynamics,
    /// The approach speed of the top wall, as the Hertz impact overlap it gives two mean spheres
    /// in fractions of d̄ (`pack::APPROACH_OVERLAP_FRACTION`, 0.005, in every packing before
    /// 18 Dec 2026).
    pub approach_overlap_fraction: f64,
}

/// How the pack stage settles under pressure control (after the approach).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum SettleDynamics {
    /// Plain velocity Verlet with the contacts' and the wall's damping (every packing before
    /// FIRE was settled this way).
    #[default]
    Inertial,
    /// Velocity Verlet with FIRE's steering and halts ([`crate::relax`]); settled only when the
    /// kinetic-energy test also holds a full check interval after the last halt.
    Fire,
}

/// What the run loop records; nothing else is computed.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct RecordRequest {
    /// Steps between scalar samples (0: none).
    pub sample_every_steps: u64,
    /// Evaluate the bulk Love–Weber stress tensor at every sample.
    pub bulk_stress: bool,
    /// Steps between full snapshots (0: none).
    pub snapshot_every_steps: u64,
    /// Snapshots carry particle states.
    pub snapshot_particles: bool,
    /// Snapshots carry contact lists.
    pub snapshot_contacts: bool,
    /// Hand the final state (spheres, springs, walls) to the recorder, for a chained run.
    pub final_state: bool,
}

/// The shear stage, from a packing or a chained start (`shear::shear_from`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ShearSpec {
    /// Contact law (with this case's μ_p).
    pub contact: ContactSpec,
    /// Confining normal stress σ_n, Pa.
    pub sigma_n_pa: f64,
    /// Relative wall speed U_w, m/s (bottom at −U_w/2, top at +U_w/2).
    pub wall_speed_m_s: f64,
    /// Numerics.
    pub numerics: Numerics,
    /// Top-wall control.
    pub wall: WallControl,
    /// Total strain to run, U_w t / H₀.
    pub strain_total: f64,
    /// What to record.
    pub record: RecordRequest,
}
