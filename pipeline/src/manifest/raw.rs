//! The manifest as written: serde structs mirroring the TOML, unknown keys refused.
//!
//! Nothing here is validated beyond TOML types; see [`super::validate`]. Optional keys carry
//! their default in the doc comment.

use serde::Deserialize;

/// The whole manifest.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawManifest {
    /// `[campaign]`.
    pub campaign: RawCampaign,
    /// `[material]`.
    pub material: RawMaterial,
    /// `[geometry]`.
    pub geometry: RawGeometry,
    /// `[sizes]`.
    pub sizes: RawSizes,
    /// `[numerics]`.
    pub numerics: RawNumerics,
    /// `[protocol]`.
    pub protocol: RawProtocol,
    /// `[sweep]`.
    pub sweep: RawSweep,
    /// `[analysis]` (optional; every key has a default).
    #[serde(default)]
    pub analysis: RawAnalysis,
    /// `[fit]` (optional; every key has a default).
    #[serde(default)]
    pub fit: RawFit,
    /// `[outputs]` (optional; every key has a default).
    #[serde(default)]
    pub outputs: RawOutputs,
}

/// `[campaign]`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawCampaign {
    /// Campaign name: letters, digits, `-`, `_`, `.`; names `results/<name>/`.
    pub name: String,
    /// Free text.
    #[serde(default)]
    pub description: Option<String>,
}

/// Normal-force floor as written in the manifest.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
pub enum RawNormalFloor {
    /// F_n as the paper writes it (may turn slightly attractive while a contact opens).
    Unclamped,
    /// F_n = max(0, …).
    Clamped,
}

/// `[material]`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawMaterial {
    /// ρ, kg/m³.
    pub density_kg_m3: f64,
    /// ν, in (−1, 0.5).
    pub poisson: f64,
    /// E, Pa. Exactly one of this and `numerics.kappa`.
    #[serde(default)]
    pub youngs_modulus_pa: Option<f64>,
    /// Tsuji α. At most one of `alpha` and `restitution`; default α = 0.9.
    #[serde(default)]
    pub alpha: Option<f64>,
    /// Target coefficient of restitution e in (0, 1] (α is solved for by the engine).
    #[serde(default)]
    pub restitution: Option<f64>,
    /// `"unclamped"` (default) or `"clamped"`.
    #[serde(default)]
    pub normal_floor: Option<RawNormalFloor>,
}

/// `[geometry]`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawGeometry {
    /// Periodic length in x (shear direction), m.
    pub lx_m: f64,
    /// Periodic length in y (vorticity direction), m.
    pub ly_m: f64,
    /// Number of mobile spheres; the cell's height emerges from it.
    pub n_mobile: u64,
    /// Top-wall mass factor (see `WallControl::mass_factor`).
    pub wall_mass_factor: f64,
    /// Top-wall damping as a fraction of critical.
    pub wall_damping_ratio: f64,
    /// Which mass a glued sphere brings to a mobile–wall contact's m_eff (default `"body"`).
    pub wall_contact_mass: Option<RawWallContactMass>,
    /// How the wall layers are built: a named layer or a table (default
    /// `"no_passable_holes"`).
    #[serde(default)]
    pub wall_layer: Option<RawWallLayer>,
}

/// `geometry.wall_layer`: a named layer, or its three choices.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(untagged)]
pub enum RawWallLayer {
    /// A named layer.
    Named(RawWallLayerName),
    /// The choices one by one (each defaults to the `no_passable_holes` value).
    Custom(RawWallLayerTable),
}

/// The named wall layers.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum RawWallLayerName {
    /// Random sequential adsorption (40 attempts per disk), then every hole a d_min sphere
    /// could pass filled, sizes from the distribution: the layer of every earlier campaign.
    NoPassableHoles,
    /// As `no_passable_holes`, but holes filled down to 0.85 d_min: 640 spheres for both walls
    /// of the paper's box (seed 1) against 544, the count (636) of the random layer with holes
    /// filled that a LAMMPS user built there (issue 10).
    Dense,
}

/// `geometry.wall_layer` as a table.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct RawWallLayerTable {
    /// Adsorption attempts per disk that would fit by area, (0, 1000].
    pub rsa_attempts_per_disk: Option<f64>,
    /// Fill holes while a sphere of this fraction of d_min fits, [0.1, 1].
    pub hole_fill_fraction: Option<f64>,
    /// `"distribution"` (default) or `"mean"` (every glued sphere of diameter d̄).
    pub sizes: Option<RawWallSizes>,
}

/// `geometry.wall_layer.sizes`.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum RawWallSizes {
    /// Drawn from the mobile size distribution.
    Distribution,
    /// All of the mean diameter.
    Mean,
}

/// `geometry.wall_contact_mass` as written in the manifest.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum RawWallContactMass {
    /// The wall body's mass (∞ for a prescribed wall, M_w for the pressure-controlled one).
    Body,
    /// The glued sphere's own mass (under-damps wall contacts; for measuring that bias).
    GluedSphere,
}

/// `protocol.strain_sample`: one strain, or one per state point.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(untagged)]
pub enum RawStrainSample {
    /// The same sampled strain at every state point.
    One(f64),
    /// One sampled strain per state point, in sweep order.
    PerStatePoint(Vec<f64>),
}

/// `[sizes]`: diameters uniform in [d_min_m, d_max_m].
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawSizes {
    /// Smallest diameter, m.
    pub d_min_m: f64,
    /// Largest diameter, m.
    pub d_max_m: f64,
}

/// `[numerics]`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawNumerics {
    /// Stiffness number κ = (E/((1−ν²)σ_n))^(2/3); exactly one of this and
    /// `material.youngs_modulus_pa`.
    #[serde(default)]
    pub kappa: Option<f64>,
    /// Permit κ below the rigid-limit threshold 1e4 (never below 1e2). Default false.
    #[serde(default)]
    pub allow_soft: bool,
    /// dt as a fraction of the smallest sphere's Rayleigh time; exactly one of this and
    /// `sweep.dt_fraction`.
    #[serde(default)]
    pub dt_fraction: Option<f64>,
    /// Verlet skin, m.
    pub skin_m: f64,
    /// Engine worker threads (never changes a result; never in a key). Default 1.
    #[serde(default = "default_threads")]
    pub threads: u64,
    /// Stop when an overlap exceeds this fraction of the smaller diameter. Default 0.05.
    #[serde(default = "default_max_overlap_fraction")]
    pub max_overlap_fraction: f64,
}

fn default_threads() -> u64 {
    1
}

fn default_max_overlap_fraction() -> f64 {
    0.05
}

/// `[protocol]`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawProtocol {
    /// μ_p used while compressing (one packing serves the whole μ_p sweep).
    pub pack_mu_p: f64,
    /// Compression ends when the mobile kinetic energy per sphere is below this fraction of
    /// σ_n d̄³.
    pub pack_ke_tolerance: f64,
    /// Hard limit on compression steps.
    pub pack_max_steps: u64,
    /// Dynamics of the settling under pressure control: `"inertial"` (default: plain velocity
    /// Verlet) or `"fire"` (FIRE's steering and halts, `granrheo_sim::relax`).
    #[serde(default)]
    pub pack_settle: Option<RawSettle>,
    /// The top wall's approach speed, as the Hertz impact overlap of two mean spheres in
    /// fractions of d̄ (default 0.005).
    #[serde(default)]
    pub pack_approach_overlap: Option<f64>,
    /// Strain discarded as transient.
    pub strain_discard: f64,
    /// Strain sampled after the discarded part: one value for every state point, or one per
    /// state point (`sweep.inertial_number` or `sweep.pairs`, in order), so that each I gets
    /// the strain it needs (low I costs ∝ 1/I per unit strain and settles sooner).
    pub strain_sample: RawStrainSample,
    /// Scalar sample interval in strain; exactly one of this and `sample_every_steps`.
    #[serde(default)]
    pub sample_every_strain: Option<f64>,
    /// Scalar sample interval in steps.
    #[serde(default)]
    pub sample_every_steps: Option<u64>,
    /// Snapshots within the sampled strain (≥ 1: φ_s, T_g and the profile need them).
    pub snapshots: u32,
    /// Snapshots carry contact lists. Default true.
    #[serde(default = "default_true")]
    pub record_contacts: bool,
    /// Samples carry the bulk Love–Weber stress. Default true.
    #[serde(default = "default_true")]
    pub bulk_stress: bool,
    /// Where each case starts: `"packing"` (default) or `"chain"` (each μ_p's state points
    /// in a chain, each case from the previous case's final state).
    #[serde(default)]
    pub start: Option<RawStart>,
    /// Order of a chain: `"high_to_low"` (default: from the highest I or U_w down) or
    /// `"low_to_high"`. Only with `start = "chain"`.
    #[serde(default)]
    pub chain_order: Option<RawChainOrder>,
    /// Strain discarded by a chained case (the first of a chain discards `strain_discard`).
    /// Only with `start = "chain"`; default `strain_discard`.
    #[serde(default)]
    pub chain_strain_discard: Option<f64>,
    /// Adaptive sampling: a case ends as soon as the relative standard error of μ_eff is at
    /// or below this and the series are stationary; `strain_sample` is then a cap.
    #[serde(default)]
    pub target_mu_rel_se: Option<f64>,
    /// Strain between two checks of the adaptive stop (default 0.5). Only with
    /// `target_mu_rel_se`.
    #[serde(default)]
    pub check_every_strain: Option<f64>,
    /// A running shear case checkpoints every this much strain (default: never by strain).
    /// Not part of any key.
    #[serde(default)]
    pub checkpoint_every_strain: Option<f64>,
    /// A running shear case checkpoints every this many wall-clock minutes (default 10; 0
    /// turns the wall-clock checkpoints off). Not part of any key.
    #[serde(default)]
    pub checkpoint_every_minutes: Option<f64>,
}

/// `protocol.start`.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum RawStart {
    /// Every case from the packing.
    Packing,
    /// Each μ_p's state points as a chain.
    Chain,
}

/// `protocol.pack_settle`.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum RawSettle {
    /// Plain velocity Verlet.
    Inertial,
    /// FIRE.
    Fire,
}

/// `protocol.chain_order`.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum RawChainOrder {
    /// From the highest I (or U_w) down.
    HighToLow,
    /// From the lowest up.
    LowToHigh,
}

fn default_true() -> bool {
    true
}

/// One explicit (σ_n, U_w) state point.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawPair {
    /// Confining normal stress, Pa.
    pub sigma_n_pa: f64,
    /// Relative wall speed, m/s.
    pub wall_speed_m_s: f64,
}

/// `[sweep]`: `mu_p` × (`inertial_number` at `sigma_n_pa`, or `pairs`) × replicas.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawSweep {
    /// Inter-particle friction coefficients of the shear stage.
    pub mu_p: Vec<f64>,
    /// Target inertial numbers (with `sigma_n_pa`).
    #[serde(default)]
    pub inertial_number: Option<Vec<f64>>,
    /// Confining normal stress for the `inertial_number` sweep, Pa.
    #[serde(default)]
    pub sigma_n_pa: Option<f64>,
    /// Explicit state points instead of `inertial_number`.
    #[serde(default)]
    pub pairs: Option<Vec<RawPair>>,
    /// Number of replicas (seeds `base_seed + r`). Default 1. Not with `seeds`.
    #[serde(default)]
    pub replicas: Option<u32>,
    /// Seed of replica 0 when `replicas` is used. Default 1.
    #[serde(default)]
    pub base_seed: Option<u64>,
    /// Explicit seeds, one replica each.
    #[serde(default)]
    pub seeds: Option<Vec<u64>>,
    /// Stiffness numbers to sweep (convergence studies); replaces `numerics.kappa` and
    /// `material.youngs_modulus_pa`.
    #[serde(default)]
    pub kappa: Option<Vec<f64>>,
    /// Time-step fractions to sweep (convergence studies); replaces `numerics.dt_fraction`.
    #[serde(default)]
    pub dt_fraction: Option<Vec<f64>>,
}

/// `[analysis]`; defaults as in [`super::AnalysisSettings::default`].
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RawAnalysis {
    /// Steady-state onset override, strain.
    pub steady_onset_strain: Option<f64>,
    /// Wall band excluded from the bulk slab, in d̄.
    pub wall_band_d: f64,
    /// Velocity-profile bin width, in d̄.
    pub profile_bin_d: f64,
    /// Fewest blocks for block averaging.
    pub min_blocks: u32,
    /// Linear bins of force histograms.
    pub histogram_bins_linear: u32,
    /// Logarithmic bins of force histograms.
    pub histogram_bins_log: u32,
    /// Force histograms wanted.
    pub force_histograms: bool,
    /// Granular temperature wanted.
    pub temperature: bool,
    /// Coordination (Z_c, φ_NR) wanted.
    pub coordination: bool,
    /// Bulk stress cross-check wanted.
    pub bulk_stress: bool,
    /// μ_fl of M.
    pub mu_fl: f64,
    /// β of M.
    pub beta: f64,
}

impl Default for RawAnalysis {
    fn default() -> Self {
        let d = super::AnalysisSettings::default();
        Self {
            steady_onset_strain: d.steady_onset_strain,
            wall_band_d: d.wall_band_d,
            profile_bin_d: d.profile_bin_d,
            min_blocks: d.min_blocks,
            histogram_bins_linear: d.histogram_bins_linear,
            histogram_bins_log: d.histogram_bins_log,
            force_histograms: d.force_histograms,
            temperature: d.temperature,
            coordination: d.coordination,
            bulk_stress: d.bulk_stress,
            mu_fl: d.mu_fl,
            beta: d.beta,
        }
    }
}

/// `[fit]`; defaults as in [`super::FitSettings::default`].
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RawFit {
    /// Verdict tolerance, in standard errors.
    pub verdict_tolerance_sigma: f64,
    /// Iteration limit.
    pub max_iterations: u32,
    /// Relative convergence tolerance.
    pub relative_tolerance: f64,
}

impl Default for RawFit {
    fn default() -> Self {
        let d = super::FitSettings::default();
        Self {
            verdict_tolerance_sigma: d.verdict_tolerance_sigma,
            max_iterations: d.max_iterations,
            relative_tolerance: d.relative_tolerance,
        }
    }
}

/// `[outputs]`: its two keys were removed (they never worked: the shear entry must hold the
/// contact lists and snapshots, which the observe stage reads). Parsed only to refuse them
/// with that explanation.
#[derive(Clone, Debug, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct RawOutputs {
    /// Removed key.
    pub keep_snapshots: Option<bool>,
    /// Removed key.
    pub keep_contacts: Option<bool>,
}
