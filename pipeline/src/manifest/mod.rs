//! Campaign manifests: TOML → validated, fully resolved cases.
//!
//! A manifest is read in three steps, each in its own module:
//! 1. [`raw`]: serde structs mirroring the TOML one to one (`deny_unknown_fields` everywhere);
//! 2. [`validate`]: every physical and numerical constraint, checked before any work starts;
//! 3. [`expand`]: the sweep (μ_p × target I, or μ_p × explicit (σ_n, U_w) pairs, × replicas)
//!    turned into [`Case`]s carrying the engine's own spec types.
//!
//! Errors ([`ManifestError`]) name the file, the line and column where the offending key sits,
//! the key's dotted path, the value, and the allowed range.
//!
//! Units: every dimensional key carries its SI unit in its name (`lx_m`, `sigma_n_pa`,
//! `youngs_modulus_pa`, `skin_m`, …); `*_d` keys are in units of the mean diameter d̄.
//! The manifest format is documented key by key in `manifests/README.md` and in [`raw`].

use std::fmt;
use std::path::{Path, PathBuf};

use granrheo_sim::record::{Packing, SphereKind};
use granrheo_sim::spec::{PackSpec, RecordRequest, ShearSpec};

pub mod expand;
pub mod raw;
pub mod span;
pub mod validate;

/// A validated campaign: every case resolved, settings of the downstream stages attached.
#[derive(Clone, Debug, PartialEq)]
pub struct Campaign {
    /// Campaign name (`[campaign] name`), used for `results/<name>/`.
    pub name: String,
    /// Optional free-text description (`[campaign] description`).
    pub description: Option<String>,
    /// The manifest file this campaign was read from (never part of any key).
    pub source: PathBuf,
    /// Cases in manifest order: μ_p outer, target (I or pair) next, replica innermost.
    pub cases: Vec<Case>,
    /// Settings of the observe stage.
    pub analysis: AnalysisSettings,
    /// Settings of the fit stage.
    pub fit: FitSettings,
    /// Engine worker threads requested by the manifest (`numerics.threads`); the command
    /// line's `--threads` may override it. Never part of any key.
    pub threads: usize,
}

impl Campaign {
    /// The case whose id is `id`.
    pub fn case(&self, id: &str) -> Option<&Case> {
        self.cases.iter().find(|c| c.id == id)
    }
}

/// How a case's wall speed is set.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ShearTarget {
    /// A target inertial number I: U_w = γ̇ H with γ̇ = I √(σ_n/ρ) / d̄ and H the packing's
    /// height (distance of the walls' reference planes), d̄ = (d_min + d_max)/2.
    InertialNumber(f64),
    /// An explicit relative wall speed U_w, m/s (from a `[[sweep.pairs]]` entry, which also
    /// sets the case's σ_n).
    WallSpeed {
        /// Relative wall speed U_w, m/s.
        wall_speed_m_s: f64,
    },
}

/// How often scalar samples are taken during shear.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SampleInterval {
    /// Every this much strain (converted to steps with the case's γ̇ and dt).
    Strain(f64),
    /// Every this many steps.
    Steps(u64),
}

/// The shear stage's protocol for one case (everything but the contact law and numerics).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ShearProtocol {
    /// Strain discarded as transient before sampling starts (the observe stage may detect a
    /// later onset; `analysis.steady_onset_strain` overrides both).
    pub strain_discard: f64,
    /// Strain sampled after the discarded part; the run's total strain is the sum.
    pub strain_sample: f64,
    /// Scalar sample interval.
    pub sample_every: SampleInterval,
    /// Number of full snapshots within the sampled strain (spacing strain_sample/snapshots;
    /// the engine records them from the start, so about `snapshots · strain_total /
    /// strain_sample` are taken in all).
    pub snapshots: u32,
    /// Snapshots carry contact lists (needed for Z_c, φ_NR and force histograms).
    pub record_contacts: bool,
    /// Samples carry the bulk Love–Weber stress.
    pub bulk_stress: bool,
    /// Adaptive sampling (None: every case runs its whole strain).
    pub adaptive: Option<AdaptiveStop>,
    /// Keep the final state (a chained case starts from it).
    pub final_state: bool,
    /// When a running case checkpoints (not part of any key: it changes no result).
    pub checkpoint: Checkpointing,
}

/// When a running shear case writes a checkpoint it can resume from after a kill
/// (`protocol.checkpoint_every_strain`, `protocol.checkpoint_every_minutes`). A resumed run
/// gives the same bytes as one never stopped, so none of this enters a key.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Checkpointing {
    /// Every this much strain (None: not by strain).
    pub every_strain: Option<f64>,
    /// Every this many wall-clock minutes (None: not by the clock).
    pub every_minutes: Option<f64>,
}

/// Wall-clock minutes between checkpoints when the manifest says nothing.
pub const DEFAULT_CHECKPOINT_EVERY_MINUTES: f64 = 10.0;

/// Adaptive sampling: `strain_sample` is a cap; the run ends at the first check (every
/// `check_every_strain` past the discarded strain) at which the wall series are stationary and
/// the relative se of μ_eff is at most `target_mu_rel_se` (see `analysis::stopping`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AdaptiveStop {
    /// Relative standard error of μ_eff that ends a run.
    pub target_mu_rel_se: f64,
    /// Strain between checks.
    pub check_every_strain: f64,
}

/// Where a case's shear run starts.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CaseStart {
    /// From the packing.
    Packing,
    /// From the final state of the case at this index (same μ_p and packing, the previous
    /// state point of the chain).
    Chain {
        /// Index of the upstream case in the campaign.
        upstream: usize,
    },
}

/// One fully resolved case of a campaign.
#[derive(Clone, Debug, PartialEq)]
pub struct Case {
    /// Stable human-readable id, unique in the campaign, e.g. `mu0.1_I0.01_r0` or
    /// `mu0.1_s100_U0.05_r0` for explicit pairs.
    pub id: String,
    /// Inter-particle friction of the shear stage.
    pub mu_p: f64,
    /// Target inertial number or explicit wall speed.
    pub target: ShearTarget,
    /// Replica index (0-based); the pack seed is derived from it.
    pub replica: u32,
    /// Stable human label of the packing this case shares with others (same σ_n, seed and,
    /// in convergence studies, κ and dt): `s<σ_n>_seed<seed>[_k<κ>][_dt<f>]`. Cases with equal
    /// labels have equal [`Case::pack`] (and so equal pack keys) within a campaign.
    pub pack_label: String,
    /// Stiffness number κ = (E/((1−ν²)σ_n))^(2/3) this case runs at.
    pub kappa: f64,
    /// Everything the pack stage reads. `pack.contact.mu_p` is the campaign's
    /// `protocol.pack_mu_p`, not this case's μ_p, so a μ_p sweep shares one packing.
    pub pack: PackSpec,
    /// Shear protocol.
    pub protocol: ShearProtocol,
    /// Where the shear run starts.
    pub start: CaseStart,
}

impl Case {
    /// Mean diameter d̄ of the size distribution, m (uniform in [d_min, d_max]).
    pub fn mean_diameter_m(&self) -> f64 {
        0.5 * (self.pack.sizes.d_min_m + self.pack.sizes.d_max_m)
    }

    /// Confining normal stress σ_n, Pa.
    pub fn sigma_n_pa(&self) -> f64 {
        self.pack.sigma_n_pa
    }

    /// Total shear strain the run covers (discarded + sampled).
    pub fn strain_total(&self) -> f64 {
        self.protocol.strain_discard + self.protocol.strain_sample
    }

    /// Shear modulus G = E / (2(1+ν)), Pa.
    pub fn shear_modulus_pa(&self) -> f64 {
        granrheo_sim::shear_modulus_pa(&self.pack.contact.material)
    }

    /// Rayleigh time of a d_min sphere, t_R = π (d_min/2) √(ρ/G) / (0.1631 ν + 0.8766), s.
    pub fn rayleigh_time_s(&self) -> f64 {
        granrheo_sim::rayleigh_time_s(&self.pack.contact.material, self.pack.sizes.d_min_m)
    }

    /// Time step dt = dt_fraction · t_R(d_min), s. The engine uses the smallest mobile sphere
    /// of the actual packing, at most a fraction of a per cent larger.
    pub fn time_step_s(&self) -> f64 {
        self.pack.numerics.dt_fraction * self.rayleigh_time_s()
    }

    fn shear_rate_with(&self, height_m: f64, mean_diameter_m: f64) -> f64 {
        match self.target {
            ShearTarget::InertialNumber(i) => {
                let rho = self.pack.contact.material.density_kg_m3;
                i * (self.pack.sigma_n_pa / rho).sqrt() / mean_diameter_m
            }
            ShearTarget::WallSpeed { wall_speed_m_s } => wall_speed_m_s / height_m,
        }
    }

    /// Nominal shear rate γ̇ = U_w / H for a gap of `height_m`, 1/s (with the distribution's
    /// d̄ for an inertial-number target).
    pub fn shear_rate_per_s(&self, height_m: f64) -> f64 {
        self.shear_rate_with(height_m, self.mean_diameter_m())
    }

    /// Relative wall speed U_w for a gap of `height_m`, m/s (distribution's d̄).
    pub fn wall_speed_m_s(&self, height_m: f64) -> f64 {
        self.shear_rate_per_s(height_m) * height_m
    }

    /// A rough gap H before packing: the mobile spheres at solid fraction 0.58 plus one d̄
    /// for the walls' centre planes, m. For plans and time estimates only.
    pub fn estimated_height_m(&self) -> f64 {
        let s = &self.pack.sizes;
        let c = &self.pack.cell;
        let volume = validate::mean_sphere_volume_m3(s.d_min_m, s.d_max_m);
        c.n_mobile as f64 * volume / (0.58 * c.lx_m * c.ly_m) + self.mean_diameter_m()
    }

    /// A rough number of shear steps, strain_total / (γ̇ dt), at the estimated height.
    pub fn estimated_shear_steps(&self) -> f64 {
        let h = self.estimated_height_m();
        self.strain_total() / (self.shear_rate_per_s(h) * self.time_step_s())
    }

    fn record_with(&self, shear_rate_per_s: f64, dt_s: f64) -> RecordRequest {
        let steps_per_strain = 1.0 / (shear_rate_per_s * dt_s);
        let steps_for = |strain: f64| -> u64 {
            let steps = (strain * steps_per_strain).floor();
            if steps.is_finite() && steps >= 1.0 {
                // Saturating float → int conversion is the intent for absurdly long intervals.
                steps as u64
            } else {
                1
            }
        };
        let sample_every_steps = match self.protocol.sample_every {
            SampleInterval::Strain(strain) => steps_for(strain),
            SampleInterval::Steps(steps) => steps,
        };
        let snapshot_every_steps = if self.protocol.snapshots == 0 {
            0
        } else {
            steps_for(self.protocol.strain_sample / f64::from(self.protocol.snapshots))
        };
        RecordRequest {
            sample_every_steps,
            bulk_stress: self.protocol.bulk_stress,
            snapshot_every_steps,
            snapshot_particles: self.protocol.snapshots > 0,
            snapshot_contacts: self.protocol.snapshots > 0 && self.protocol.record_contacts,
            final_state: self.protocol.final_state,
        }
    }

    /// What the shear run records for a gap of `height_m` (intervals in steps follow from
    /// γ̇ and dt of the size distribution; [`Case::shear_spec`] uses the packing's spheres).
    pub fn record_request(&self, height_m: f64) -> RecordRequest {
        self.record_with(self.shear_rate_per_s(height_m), self.time_step_s())
    }

    fn spec_with(&self, height_m: f64, mean_diameter_m: f64, dt_s: f64) -> ShearSpec {
        let mut contact = self.pack.contact;
        contact.mu_p = self.mu_p;
        let shear_rate = self.shear_rate_with(height_m, mean_diameter_m);
        ShearSpec {
            contact,
            sigma_n_pa: self.pack.sigma_n_pa,
            wall_speed_m_s: shear_rate * height_m,
            numerics: self.pack.numerics,
            wall: self.pack.wall,
            strain_total: self.strain_total(),
            record: self.record_with(shear_rate, dt_s),
        }
    }

    /// The shear spec for a gap of `height_m`, with the size distribution's d̄ and d_min
    /// (an estimate before the packing exists; the stage uses [`Case::shear_spec`]).
    pub fn shear_spec_for_height(&self, height_m: f64) -> ShearSpec {
        self.spec_with(height_m, self.mean_diameter_m(), self.time_step_s())
    }

    /// The engine's shear spec for this case from its packing: H = z_top − z_bottom, and for
    /// an inertial-number target γ̇ = I √(σ_n/ρ) / d̄ with d̄ the packing's mean mobile
    /// diameter (the d̄ the observe stage measures I with), U_w = γ̇ H. Sample and snapshot
    /// intervals in steps use the engine's dt (Rayleigh time of the smallest mobile sphere).
    pub fn shear_spec(&self, packing: &Packing) -> ShearSpec {
        let (mut d_sum, mut d_min, mut n) = (0.0, f64::INFINITY, 0usize);
        for s in packing
            .spheres
            .iter()
            .filter(|s| s.kind == SphereKind::Mobile)
        {
            d_sum += 2.0 * s.radius_m;
            d_min = d_min.min(2.0 * s.radius_m);
            n += 1;
        }
        let (d_mean, d_min) = if n > 0 && d_min.is_finite() {
            (d_sum / n as f64, d_min)
        } else {
            (self.mean_diameter_m(), self.pack.sizes.d_min_m)
        };
        let dt = self.pack.numerics.dt_fraction
            * granrheo_sim::rayleigh_time_s(&self.pack.contact.material, d_min);
        self.spec_with(packing.z_top_m - packing.z_bottom_m, d_mean, dt)
    }
}

/// Settings of the observe stage (the only inputs of its key besides the shear artifact).
#[derive(Clone, Debug, PartialEq)]
pub struct AnalysisSettings {
    /// Override of the automatic steady-state onset, as a strain.
    pub steady_onset_strain: Option<f64>,
    /// Width of each wall's band excluded from the bulk slab, in mean diameters d̄.
    pub wall_band_d: f64,
    /// Bin width of the mean velocity profile ū(z), in d̄.
    pub profile_bin_d: f64,
    /// Fewest blocks the block-averaging error estimate may use.
    pub min_blocks: u32,
    /// Number of linear bins of the force histograms.
    pub histogram_bins_linear: u32,
    /// Number of logarithmic bins of the force histograms.
    pub histogram_bins_log: u32,
    /// Compute force histograms (needs `protocol.record_contacts`).
    pub force_histograms: bool,
    /// Compute granular temperature T_g and Θ.
    pub temperature: bool,
    /// Compute Z_c, φ_NR and the rattler fraction (needs `protocol.record_contacts`).
    pub coordination: bool,
    /// Compute the bulk Love–Weber stress cross-check (needs `protocol.bulk_stress`).
    pub bulk_stress: bool,
    /// μ_fl of the frictional number M = I/√(μ_fl + β μ_p).
    pub mu_fl: f64,
    /// β of the frictional number.
    pub beta: f64,
}

impl Default for AnalysisSettings {
    fn default() -> Self {
        Self {
            steady_onset_strain: None,
            wall_band_d: 2.0,
            profile_bin_d: 0.5,
            min_blocks: 8,
            histogram_bins_linear: 40,
            histogram_bins_log: 30,
            force_histograms: true,
            temperature: true,
            coordination: true,
            bulk_stress: true,
            mu_fl: 0.1,
            beta: 3.5,
        }
    }
}

/// Settings of the fit stage.
#[derive(Clone, Debug, PartialEq)]
pub struct FitSettings {
    /// A fitted parameter agrees with the paper when |ours − paper| ≤ this many standard errors.
    pub verdict_tolerance_sigma: f64,
    /// Levenberg–Marquardt iteration limit.
    pub max_iterations: u32,
    /// Relative tolerance on the parameter step and on the cost decrease.
    pub relative_tolerance: f64,
}

impl Default for FitSettings {
    fn default() -> Self {
        Self {
            verdict_tolerance_sigma: 2.0,
            max_iterations: 200,
            relative_tolerance: 1e-10,
        }
    }
}

/// A manifest refused: where, which key, what is wrong, what would be allowed.
#[derive(Clone, Debug, PartialEq)]
pub struct ManifestError {
    /// The manifest file.
    pub file: PathBuf,
    /// Dotted key path (`numerics.dt_fraction`, `sweep.mu_p[2]`); empty for errors of the
    /// file as a whole (unreadable, malformed TOML).
    pub key: String,
    /// What is wrong, naming the offending value.
    pub message: String,
    /// The allowed range or set, when there is one.
    pub allowed: Option<String>,
    /// 1-based line and column (in characters) of the offending key, when known.
    pub line_col: Option<(usize, usize)>,
}

impl fmt::Display for ManifestError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.file.display())?;
        if let Some((line, col)) = self.line_col {
            write!(f, ":{line}:{col}")?;
        }
        write!(f, ": ")?;
        if !self.key.is_empty() {
            write!(f, "key `{}`: ", self.key)?;
        }
        write!(f, "{}", self.message)?;
        if let Some(allowed) = &self.allowed {
            write!(f, "; allowed: {allowed}")?;
        }
        Ok(())
    }
}

impl std::error::Error for ManifestError {}

/// Reads, validates and expands the manifest at `path`.
pub fn load_campaign(path: &Path) -> Result<Campaign, ManifestError> {
    let text = std::fs::read_to_string(path).map_err(|e| ManifestError {
        file: path.to_path_buf(),
        key: String::new(),
        message: format!("cannot read the manifest: {e}"),
        allowed: None,
        line_col: None,
    })?;
    parse_campaign(&text, path)
}

/// Validates and expands manifest `text`; `source` is only used in error messages and kept
/// in [`Campaign::source`].
pub fn parse_campaign(text: &str, source: &Path) -> Result<Campaign, ManifestError> {
    let index = span::SpanIndex::parse(text, source)?;
    let raw: raw::RawManifest = toml::from_str(text).map_err(|e| index.serde_error(&e))?;
    let checked = validate::validate(&raw).map_err(|e| index.locate(e))?;
    let resolved_alpha = checked.resolved_alpha;
    let origins = validate::KeyOrigins {
        stiffness: match (raw.material.youngs_modulus_pa, raw.sweep.kappa.is_some()) {
            (Some(_), _) => "material.youngs_modulus_pa",
            (None, true) => "sweep.kappa",
            (None, false) => "numerics.kappa",
        },
    };
    let campaign = expand::expand(checked, source);
    validate::engine_backstop(&campaign, resolved_alpha, &origins).map_err(|e| index.locate(e))?;
    Ok(campaign)
}

#[cfg(test)]
mod tests {
    use super::*;

    const SMOKE: &str = include_str!("../../../manifests/smoke.toml");

    fn smoke() -> Campaign {
        match parse_campaign(SMOKE, Path::new("manifests/smoke.toml")) {
            Ok(c) => c,
            Err(e) => panic!("{e}"),
        }
    }

    #[test]
    fn smoke_expands_to_the_full_product() {
        let c = smoke();
        assert_eq!(c.name, "smoke");
        assert_eq!(c.cases.len(), 20);
        assert_eq!(c.cases[0].id, "mu0.001_I0.03_r0");
        assert_eq!(c.cases[1].id, "mu0.001_I0.05_r0");
        assert_eq!(c.cases[19].id, "mu0.4_I0.3_r0");
        // κ given: E = (1 − ν²) σ_n κ^{3/2} = 0.96 · 100 · 1e3 · √1e3 Pa.
        let e = c.cases[0].pack.contact.material.youngs_pa;
        assert!(
            (e - 0.96 * 100.0 * 1e3 * 1e3_f64.sqrt()).abs() < 1e-6 * e,
            "E = {e}"
        );
        assert_eq!(c.cases[0].kappa, 1e3);
        // The pack stage uses the campaign's pack μ_p, the shear stage the case's μ_p.
        assert!(c.cases.iter().all(|k| k.pack == c.cases[0].pack));
        assert_eq!(c.cases[0].pack.contact.mu_p, 0.0);
        assert_eq!(c.cases[5].mu_p, 0.03);
        assert!(c.cases.iter().all(|k| k.pack_label == "s100_seed1"));
    }

    #[test]
    fn shear_spec_sets_wall_speed_from_target_inertial_number() {
        let c = smoke();
        let case = &c.cases[0]; // μ_p = 0.001, I = 0.03
        let height = 0.011;
        let spec = case.shear_spec_for_height(height);
        // γ̇ = I √(σ_n/ρ) / d̄, U_w = γ̇ H.
        let gamma_dot = 0.03 * (100.0_f64 / 2650.0).sqrt() / 2.25e-3;
        assert!((spec.wall_speed_m_s - gamma_dot * height).abs() < 1e-12);
        assert_eq!(spec.contact.mu_p, 0.001);
        // A chained case (smoke chains from I = 0.3 down): 0.5 discarded + 6 sampled.
        assert_eq!(spec.strain_total, 6.5);
        // Samples every 0.01 strain: steps = ⌊0.01 / (γ̇ dt)⌋.
        let dt = case.time_step_s();
        let expected = (0.01 / (gamma_dot * dt)).floor() as u64;
        assert_eq!(spec.record.sample_every_steps, expected);
        assert!(expected > 10, "{expected}");
        // 20 snapshots over 6 strain of sampling.
        assert_eq!(
            spec.record.snapshot_every_steps,
            (0.3 / (gamma_dot * dt)).floor() as u64
        );
        assert!(spec.record.snapshot_particles && spec.record.snapshot_contacts);
        assert!(spec.record.bulk_stress);
    }

    #[test]
    fn shear_spec_from_a_packing_uses_its_gap_and_mobile_spheres() {
        use granrheo_sim::record::SphereState;
        let c = smoke();
        let case = &c.cases[0]; // I = 0.03
        let sphere = |tag, kind, radius_m| SphereState {
            tag,
            kind,
            radius_m,
            pos_m: [0.0; 3],
            vel_m_s: [0.0; 3],
            omega_rad_s: [0.0; 3],
        };
        let packing = Packing {
            lx_m: 0.01575,
            ly_m: 0.01575,
            z_bottom_m: 0.001,
            z_top_m: 0.011,
            top_wall_vz_m_s: 0.0,
            spheres: vec![
                sphere(0, SphereKind::BottomWall, 0.5e-3), // glued filler: ignored for d̄, d_min
                sphere(1, SphereKind::Mobile, 1.0e-3),
                sphere(2, SphereKind::Mobile, 1.2e-3),
                sphere(3, SphereKind::TopWall, 1.1e-3),
            ],
            steps: 0,
            final_kinetic_energy_j: 0.0,
        };
        let spec = case.shear_spec(&packing);
        // d̄ = 2.2 mm from the two mobile spheres, H = 10 mm.
        let gamma_dot = 0.03 * (100.0_f64 / 2650.0).sqrt() / 2.2e-3;
        assert!((spec.wall_speed_m_s / (gamma_dot * 0.010) - 1.0).abs() < 1e-12);
        // dt from the smallest mobile sphere (2.0 mm), as the engine computes it.
        let dt = 0.2 * granrheo_sim::rayleigh_time_s(&case.pack.contact.material, 2.0e-3);
        assert_eq!(
            spec.record.sample_every_steps,
            (0.01 / (gamma_dot * dt)).floor() as u64
        );
    }

    #[test]
    fn rayleigh_time_matches_the_formula() {
        let c = smoke();
        let case = &c.cases[0];
        let e = case.pack.contact.material.youngs_pa;
        let g = e / 2.4;
        let t_r = std::f64::consts::PI * 1e-3 * (2650.0 / g).sqrt() / (0.1631 * 0.2 + 0.8766);
        assert!((case.rayleigh_time_s() / t_r - 1.0).abs() < 1e-14);
        assert!((case.time_step_s() / (0.2 * t_r) - 1.0).abs() < 1e-14);
    }

    #[test]
    fn display_names_file_position_key_and_range() {
        let text = SMOKE.replace("dt_fraction = 0.2 ", "dt_fraction = 0.9 ");
        let err = parse_campaign(&text, Path::new("m.toml")).unwrap_err();
        let line = text
            .lines()
            .position(|l| l.starts_with("dt_fraction"))
            .unwrap()
            + 1;
        assert_eq!(
            err.to_string(),
            format!("m.toml:{line}:1: key `numerics.dt_fraction`: value 0.9 is out of range; allowed: [0.001, 0.5]")
        );
    }
}
