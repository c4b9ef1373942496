//! Every constraint a manifest must meet, checked before any work starts.
//!
//! Each check names the key, the offending value and the allowed range. Non-finite floats
//! (TOML allows `nan` and `inf`) fail every range check. The first failing check is reported,
//! in the order of the manifest's sections.
//!
//! The engine's own bounds ([`granrheo_sim::validate_pack`], [`granrheo_sim::validate_shear`])
//! are repeated here with manifest key names, and the engine's validators run afterwards on
//! every expanded case as a backstop ([`super::parse_campaign`]). Bounds of the pipeline's own:
//! - [`KAPPA_RIGID`] and [`KAPPA_FLOOR`]: κ ≥ 1e4 (rigid limit) unless `numerics.allow_soft`,
//!   and never below 1e2 (overlaps of several per cent of d, beyond the contact law's range).
//! - a mobile layer at least [`MIN_LAYER_D`] d̄ deep, and a bulk slab left between the walls'
//!   bands.

use super::raw::{
    RawChainOrder, RawManifest, RawNormalFloor, RawProtocol, RawStart, RawStrainSample,
    RawWallLayer, RawWallLayerName, RawWallSizes,
};
use super::{
    AdaptiveStop, Checkpointing, SampleInterval, ShearTarget, DEFAULT_CHECKPOINT_EVERY_MINUTES,
};
use granrheo_sim::spec::WallLayer;

/// Smallest allowed `numerics.dt_fraction`: the convergence report (docs/convergence-report/)
/// finds 0.05 t_R converged, and below 1e-3 a case only multiplies its steps.
pub const MIN_DT_FRACTION: f64 = 1e-3;
/// Most shear steps one case may take (≈ 3 core-years for a 2 000-sphere cell at this
/// machine's speed): beyond, a target I, U_w, dt or strain is surely a slip.
pub const MAX_SHEAR_STEPS: f64 = 1e11;
/// Largest allowed `numerics.dt_fraction` (of the smallest sphere's Rayleigh time): the
/// engine's measured stability bound with its margin.
pub const MAX_DT_FRACTION: f64 = granrheo_sim::MAX_DT_FRACTION;
/// Largest Tsuji α the engine accepts (the engine's own bound).
pub const MAX_ALPHA: f64 = granrheo_sim::validate::MAX_ALPHA;
/// Largest d_max / d_min the engine accepts (the engine's own bound).
pub const MAX_SIZE_RATIO: f64 = granrheo_sim::validate::MAX_SIZE_RATIO;
/// κ at and above which a run counts as being in the rigid limit.
pub const KAPPA_RIGID: f64 = 1e4;
/// κ below which no run is allowed, even with `numerics.allow_soft`.
pub const KAPPA_FLOOR: f64 = 1e2;
/// Stiffest κ accepted: beyond it E, and the step count, leave any reasonable range (the paper's
/// spheres at σ_n = 1 mPa are κ ≈ 1e9).
pub const KAPPA_MAX: f64 = 1e10;
/// Random close packing fraction, used to bound the cell's height from below.
pub const PHI_RCP: f64 = 0.64;
/// Thinnest mobile layer (in d̄) that counts as a shear cell.
pub const MIN_LAYER_D: f64 = 2.0;

/// A failed check, before it is located in the file.
#[derive(Clone, Debug, PartialEq)]
pub struct ValidationError {
    /// Dotted key path.
    pub key: String,
    /// What is wrong, naming the value.
    pub message: String,
    /// Allowed range or set.
    pub allowed: Option<String>,
}

type Check<T = ()> = Result<T, ValidationError>;

fn fail<T>(
    key: impl Into<String>,
    message: impl Into<String>,
    allowed: impl Into<Option<String>>,
) -> Check<T> {
    Err(ValidationError {
        key: key.into(),
        message: message.into(),
        allowed: allowed.into(),
    })
}

/// A number as shown in messages: plain for 1e-3 ≤ |v| < 1e4, else scientific; shortest
/// round-trip digits either way; non-finite values spelled as TOML spells them.
pub fn fmt_num(v: f64) -> String {
    if v.is_nan() {
        "nan".to_owned()
    } else if v.is_infinite() {
        if v > 0.0 { "inf" } else { "-inf" }.to_owned()
    } else if v == 0.0 || (1e-3..1e4).contains(&v.abs()) {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}

/// A derived number as shown in messages: three significant digits.
pub fn fmt_approx(v: f64) -> String {
    if !v.is_finite() || v == 0.0 {
        return fmt_num(v);
    }
    let rounded: f64 = format!("{v:.2e}").parse().unwrap_or(v);
    fmt_num(rounded)
}

/// A derived upper bound as shown in messages: three significant digits, rounded down so
/// that the value shown is itself allowed.
pub fn fmt_approx_down(v: f64) -> String {
    if !v.is_finite() || v <= 0.0 {
        return fmt_num(v);
    }
    let scale = 10f64.powi(2 - v.log10().floor() as i32);
    fmt_num((v * scale).floor() / scale)
}

/// An interval of allowed values with open or closed ends (infinite ends are open).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Interval {
    lo: f64,
    lo_open: bool,
    hi: f64,
    hi_open: bool,
}

impl Interval {
    /// (lo, hi]
    pub const fn open_closed(lo: f64, hi: f64) -> Self {
        Self {
            lo,
            lo_open: true,
            hi,
            hi_open: false,
        }
    }
    /// [lo, hi]
    pub const fn closed(lo: f64, hi: f64) -> Self {
        Self {
            lo,
            lo_open: false,
            hi,
            hi_open: false,
        }
    }
    /// (lo, hi)
    pub const fn open(lo: f64, hi: f64) -> Self {
        Self {
            lo,
            lo_open: true,
            hi,
            hi_open: true,
        }
    }
    /// [lo, hi)
    pub const fn closed_open(lo: f64, hi: f64) -> Self {
        Self {
            lo,
            lo_open: false,
            hi,
            hi_open: true,
        }
    }
    /// (0, ∞)
    pub fn positive() -> Self {
        Self::open(0.0, f64::INFINITY)
    }
    /// [0, ∞)
    pub fn non_negative() -> Self {
        Self::closed_open(0.0, f64::INFINITY)
    }

    /// Whether `v` lies inside (NaN never does).
    pub fn contains(&self, v: f64) -> bool {
        let above = if self.lo_open {
            v > self.lo
        } else {
            v >= self.lo
        };
        let below = if self.hi_open {
            v < self.hi
        } else {
            v <= self.hi
        };
        above && below && v.is_finite()
    }
}

impl std::fmt::Display for Interval {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let lo = if self.lo == f64::NEG_INFINITY {
            "−∞".to_owned()
        } else {
            fmt_num(self.lo)
        };
        let hi = if self.hi == f64::INFINITY {
            "∞".to_owned()
        } else {
            fmt_num(self.hi)
        };
        let open = if self.lo_open { '(' } else { '[' };
        let close = if self.hi_open { ')' } else { ']' };
        write!(f, "{open}{lo}, {hi}{close}")
    }
}

fn check_range(key: &str, value: f64, allowed: Interval) -> Check {
    if allowed.contains(value) {
        return Ok(());
    }
    let what = if value.is_finite() {
        format!("value {} is out of range", fmt_num(value))
    } else {
        format!("value {} is not a finite number", fmt_num(value))
    };
    fail(key, what, Some(allowed.to_string()))
}

fn check_int(key: &str, value: u64, lo: u64, hi: u64) -> Check {
    if (lo..=hi).contains(&value) {
        Ok(())
    } else {
        fail(
            key,
            format!("value {value} is out of range"),
            Some(format!("[{lo}, {hi}]")),
        )
    }
}

fn check_list(key: &str, values: &[f64], allowed: Interval) -> Check {
    if values.is_empty() {
        return fail(
            key,
            "the list is empty",
            Some(format!("one or more values in {allowed}")),
        );
    }
    check_int(&format!("{key}.len"), values.len() as u64, 1, MAX_CASES)?;
    for (i, &v) in values.iter().enumerate() {
        check_range(&format!("{key}[{i}]"), v, allowed)?;
    }
    if let Some((i, j)) = first_repeat(values) {
        return fail(
            format!("{key}[{i}]"),
            format!("value {} repeats {key}[{j}]", fmt_num(values[i])),
            Some("distinct values".to_owned()),
        );
    }
    Ok(())
}

/// The first index `i` whose value equals an earlier one, with that earlier index `j`
/// (−0.0 equals 0.0). Sorting keeps a long list linear-logarithmic, not quadratic.
fn first_repeat(values: &[f64]) -> Option<(usize, usize)> {
    let mut order: Vec<usize> = (0..values.len()).collect();
    order.sort_by(|&a, &b| values[a].total_cmp(&values[b]).then(a.cmp(&b)));
    let canon = |v: f64| if v == 0.0 { 0.0 } else { v };
    let mut best: Option<(usize, usize)> = None;
    let mut k = 0;
    while k < order.len() {
        let mut end = k + 1;
        while end < order.len() && canon(values[order[end]]) == canon(values[order[k]]) {
            end += 1;
        }
        if end - k > 1 {
            let mut group = order[k..end].to_vec();
            group.sort_unstable();
            if best.is_none_or(|(i, _)| group[1] < i) {
                best = Some((group[1], group[0]));
            }
        }
        k = end;
    }
    best
}

/// Confining stresses the engine is run at, Pa: 1 mPa to 100 MPa. At a given κ the dynamics
/// are the same in units of d̄, σ_n and ρ (tested at both ends), so the range only keeps every
/// derived scale (E, forces, speeds, energies, time steps) tens of decades from f64 overflow
/// and underflow; 100 MPa is already above the crushing strength of most grains.
pub const SIGMA_N_RANGE_PA: Interval = Interval::closed(1e-3, 1e8);

/// Most cases a manifest may expand to (the paper's own sweep is 63; a 10⁴-case study plans in
/// well under a second). Larger sweeps are refused before they are expanded.
pub const MAX_CASES: u64 = 20_000;

/// Most total sheared strain (cases × (discard + sample)) a manifest may ask for: about 150 000
/// cases of a standard protocol, or years of CPU time at the cell sizes the paper uses.
pub const MAX_TOTAL_STRAIN: f64 = 1e6;

/// How the stiffness is given.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Stiffness {
    /// `material.youngs_modulus_pa`.
    Youngs(f64),
    /// `numerics.kappa` (E then follows per σ_n).
    Kappa(f64),
}

/// A manifest that passed every check, with its alternatives resolved.
#[derive(Clone, Debug)]
pub struct Checked {
    /// The manifest as written.
    pub raw: RawManifest,
    /// E or κ (several when `sweep.kappa` is given).
    pub stiffness: Vec<Stiffness>,
    /// Whether the stiffness is swept (case ids then carry κ).
    pub stiffness_swept: bool,
    /// dt fractions (several when `sweep.dt_fraction` is given).
    pub dt_fractions: Vec<f64>,
    /// Whether dt is swept (case ids then carry the dt fraction).
    pub dt_swept: bool,
    /// Tsuji α or restitution e, as given.
    pub dissipation: granrheo_sim::spec::Dissipation,
    /// α itself (solved for when e is given).
    pub resolved_alpha: f64,
    /// Normal-force floor.
    pub normal_floor: granrheo_sim::spec::NormalFloor,
    /// State points: (σ_n in Pa, target), in manifest order.
    pub targets: Vec<(f64, ShearTarget)>,
    /// Sampled strain of each state point (same order as `targets`).
    pub strain_samples: Vec<f64>,
    /// One seed per replica.
    pub seeds: Vec<u64>,
    /// Scalar sample interval.
    pub sample_every: SampleInterval,
    /// Chain order and the chained cases' discarded strain (None: every case from its packing).
    pub chain: Option<(RawChainOrder, f64)>,
    /// Adaptive sampling.
    pub adaptive: Option<AdaptiveStop>,
    /// When running cases checkpoint.
    pub checkpoint: Checkpointing,
    /// Construction of the wall layers.
    pub wall_layer: WallLayer,
}

/// `protocol.start`, `chain_order` and `chain_strain_discard`: the chain order and the strain
/// a chained case discards, or None when cases start from the packing.
fn check_chain(p: &RawProtocol) -> Check<Option<(RawChainOrder, f64)>> {
    let chained = p.start == Some(RawStart::Chain);
    if !chained {
        for (key, given) in [
            ("protocol.chain_order", p.chain_order.is_some()),
            (
                "protocol.chain_strain_discard",
                p.chain_strain_discard.is_some(),
            ),
        ] {
            if given {
                return fail(
                    key,
                    "is given but protocol.start is not \"chain\"",
                    Some("set protocol.start = \"chain\", or delete the key".to_owned()),
                );
            }
        }
        return Ok(None);
    }
    let discard = p.chain_strain_discard.unwrap_or(p.strain_discard);
    check_range(
        "protocol.chain_strain_discard",
        discard,
        Interval::closed(0.0, 1e4),
    )?;
    Ok(Some((
        p.chain_order.unwrap_or(RawChainOrder::HighToLow),
        discard,
    )))
}

/// Default strain between two checks of the adaptive stop.
pub const DEFAULT_CHECK_EVERY_STRAIN: f64 = 0.5;

/// `protocol.target_mu_rel_se` and `check_every_strain`.
fn check_adaptive(p: &RawProtocol, strain_sample_min: f64) -> Check<Option<AdaptiveStop>> {
    let Some(target) = p.target_mu_rel_se else {
        if p.check_every_strain.is_some() {
            return fail(
                "protocol.check_every_strain",
                "is given but protocol.target_mu_rel_se is not (there is nothing to check)",
                Some("set protocol.target_mu_rel_se, or delete the key".to_owned()),
            );
        }
        return Ok(None);
    };
    check_range(
        "protocol.target_mu_rel_se",
        target,
        Interval::open_closed(0.0, 0.5),
    )?;
    let every = p.check_every_strain.unwrap_or(DEFAULT_CHECK_EVERY_STRAIN);
    check_range(
        "protocol.check_every_strain",
        every,
        Interval::open_closed(0.0, strain_sample_min),
    )?;
    Ok(Some(AdaptiveStop {
        target_mu_rel_se: target,
        check_every_strain: every,
    }))
}

/// `protocol.checkpoint_every_strain` and `checkpoint_every_minutes` (0 minutes: off).
fn check_checkpointing(p: &RawProtocol) -> Check<Checkpointing> {
    if let Some(every) = p.checkpoint_every_strain {
        // A checkpoint writes the whole state: more often than every 1e-3 strain (or 6 s) it
        // would cost more than the run.
        check_range(
            "protocol.checkpoint_every_strain",
            every,
            Interval::closed(1e-3, 1e4),
        )?;
    }
    let minutes = p
        .checkpoint_every_minutes
        .unwrap_or(DEFAULT_CHECKPOINT_EVERY_MINUTES);
    if minutes != 0.0 {
        check_range(
            "protocol.checkpoint_every_minutes",
            minutes,
            Interval::closed(0.1, 1e6),
        )
        .map_err(|e| ValidationError {
            allowed: Some("0 (off) or [0.1, 1e6]".to_owned()),
            ..e
        })?;
    }
    Ok(Checkpointing {
        every_strain: p.checkpoint_every_strain,
        every_minutes: (minutes > 0.0).then_some(minutes),
    })
}

/// κ = (E/((1−ν²)σ_n))^(2/3) (the engine's definition).
pub fn kappa_from_youngs(youngs_pa: f64, poisson: f64, sigma_n_pa: f64) -> f64 {
    let material = granrheo_sim::spec::Material {
        youngs_pa,
        poisson,
        density_kg_m3: 1.0,
    };
    granrheo_sim::kappa_from_youngs(&material, sigma_n_pa)
}

/// E = (1−ν²) σ_n κ^(3/2) (the engine's definition).
pub fn youngs_from_kappa(kappa: f64, poisson: f64, sigma_n_pa: f64) -> f64 {
    granrheo_sim::youngs_from_kappa(kappa, poisson, sigma_n_pa)
}

/// Mean sphere volume of diameters uniform in [d_min, d_max], m³ (π/6 ⟨d³⟩): the engine's.
pub fn mean_sphere_volume_m3(d_min: f64, d_max: f64) -> f64 {
    granrheo_sim::pack::mean_sphere_volume_m3(&granrheo_sim::SizeDistribution {
        d_min_m: d_min,
        d_max_m: d_max,
    })
}

/// Where the values that the engine checks came from in the manifest.
#[derive(Clone, Copy, Debug)]
pub struct KeyOrigins {
    /// The key that set the stiffness: `material.youngs_modulus_pa`, `numerics.kappa` or
    /// `sweep.kappa` (E is derived from κ at each σ_n).
    pub stiffness: &'static str,
}

/// The manifest key an engine parameter comes from, for the stage (`shear`) and state point
/// (`from_inertial`: U_w derived from a target I) it was checked for.
fn manifest_key(
    parameter: &str,
    shear: bool,
    from_inertial: bool,
    origins: &KeyOrigins,
) -> &'static str {
    match parameter {
        "contact.material.youngs_pa" => origins.stiffness,
        "contact.material.poisson" => "material.poisson",
        "contact.material.density_kg_m3" => "material.density_kg_m3",
        "contact.mu_p" if shear => "sweep.mu_p",
        "contact.mu_p" => "protocol.pack_mu_p",
        "contact.dissipation.alpha" => "material.alpha",
        "contact.dissipation.restitution" | "contact.dissipation" => "material.restitution",
        "numerics.dt_fraction" => "numerics.dt_fraction",
        "numerics.skin_m" => "numerics.skin_m",
        "numerics.threads" => "numerics.threads",
        "numerics.max_overlap_fraction" => "numerics.max_overlap_fraction",
        "wall.mass_factor" => "geometry.wall_mass_factor",
        "wall.damping_ratio" => "geometry.wall_damping_ratio",
        "sizes.d_min_m" => "sizes.d_min_m",
        "sizes.d_max_m" => "sizes.d_max_m",
        "cell.lx_m" => "geometry.lx_m",
        "cell.ly_m" => "geometry.ly_m",
        "cell.n_mobile" => "geometry.n_mobile",
        "sigma_n_pa" => "sweep.sigma_n_pa",
        "ke_per_sphere_tolerance" => "protocol.pack_ke_tolerance",
        "approach_overlap_fraction" => "protocol.pack_approach_overlap",
        "max_steps" => "protocol.pack_max_steps",
        "wall_speed_m_s" if from_inertial => "sweep.inertial_number",
        "wall_speed_m_s" => "sweep.pairs",
        "strain_total" => "protocol.strain_sample",
        "record.bulk_stress" => "protocol.bulk_stress",
        "record.snapshot_every_steps" => "protocol.snapshots",
        _ => "",
    }
}

fn from_engine(
    e: granrheo_sim::SimError,
    shear: bool,
    from_inertial: bool,
    origins: &KeyOrigins,
) -> ValidationError {
    match e {
        granrheo_sim::SimError::InvalidParameter {
            parameter,
            value,
            allowed,
        } => {
            let key = manifest_key(parameter, shear, from_inertial, origins);
            // Say so when the engine's value is derived, not the one the user wrote.
            let written = key
                .rsplit('.')
                .next()
                .is_some_and(|k| parameter.ends_with(k));
            let derived = if written || key.is_empty() {
                String::new()
            } else {
                format!(" (derived from {key})")
            };
            ValidationError {
                key: key.to_owned(),
                message: format!(
                    "the engine refuses {parameter} = {}{derived} for this case",
                    fmt_num(value)
                ),
                allowed: Some(allowed),
            }
        }
        other => ValidationError {
            key: String::new(),
            message: format!("the engine refuses this case: {other}"),
            allowed: None,
        },
    }
}

/// Runs the engine's own validators on every expanded case (a backstop: the checks above
/// should already have refused anything the engine would). The shear spec is checked at the
/// estimated gap, as the real one only exists after packing.
///
/// The engine validators solve for α again when e is given; they are handed the already
/// resolved α instead (`resolved_alpha`), so that a restitution manifest costs one solve.
pub fn engine_backstop(
    campaign: &super::Campaign,
    resolved_alpha: f64,
    origins: &KeyOrigins,
) -> Check {
    let alpha = granrheo_sim::spec::Dissipation::Alpha(resolved_alpha);
    let mut checked_packs: Vec<&granrheo_sim::spec::PackSpec> = Vec::new();
    for case in &campaign.cases {
        if !checked_packs.contains(&&case.pack) {
            let mut pack = case.pack;
            pack.contact.dissipation = alpha;
            granrheo_sim::validate_pack(&pack)
                .map_err(|e| from_engine(e, false, false, origins))?;
            checked_packs.push(&case.pack);
        }
        let mut spec = case.shear_spec_for_height(case.estimated_height_m());
        spec.contact.dissipation = alpha;
        let from_inertial = matches!(case.target, ShearTarget::InertialNumber(_));
        granrheo_sim::validate_shear(&spec)
            .map_err(|e| from_engine(e, true, from_inertial, origins))?;
        let steps = case.estimated_shear_steps();
        if steps.is_nan() || steps > MAX_SHEAR_STEPS {
            return fail(
                if from_inertial {
                    "sweep.inertial_number"
                } else {
                    "sweep.pairs"
                },
                format!(
                    "case {} would take ≈ {} shear steps (strain {} at γ̇ dt = {}): raise its I or U_w or numerics.dt_fraction, or lower protocol.strain_sample",
                    case.id,
                    fmt_approx(steps),
                    fmt_num(case.strain_total()),
                    fmt_approx(1.0 / (steps / case.strain_total()))
                ),
                Some(format!("at most {} steps per case", fmt_approx(MAX_SHEAR_STEPS))),
            );
        }
    }
    Ok(())
}

/// κ ≥ 1e4, or ≥ 1e2 with `allow_soft`, at σ_n.
fn check_kappa(
    stiffness: Stiffness,
    key: &str,
    poisson: f64,
    sigma_n: f64,
    allow_soft: bool,
) -> Check {
    let kappa = match stiffness {
        Stiffness::Youngs(e) => kappa_from_youngs(e, poisson, sigma_n),
        Stiffness::Kappa(k) => k,
    };
    let lowest = if allow_soft { KAPPA_FLOOR } else { KAPPA_RIGID };
    if kappa >= lowest && kappa <= KAPPA_MAX {
        return Ok(());
    }
    let given = match stiffness {
        Stiffness::Youngs(e) => format!(
            "value {} gives κ = {} at σ_n = {} Pa, which is",
            fmt_num(e),
            fmt_approx(kappa),
            fmt_num(sigma_n)
        ),
        Stiffness::Kappa(k) => format!("value {} is", fmt_num(k)),
    };
    let message = if kappa > KAPPA_MAX || !kappa.is_finite() {
        format!(
            "{given} above κ = {} (the engine's steps per strain grow as κ^(3/4); real glass at 1 mPa is κ ≈ 1e9)",
            fmt_num(KAPPA_MAX)
        )
    } else if allow_soft {
        format!(
            "{given} below the floor κ = {} (even with numerics.allow_soft)",
            fmt_num(KAPPA_FLOOR)
        )
    } else {
        format!(
            "{given} below the rigid-limit threshold κ = {} (numerics.allow_soft = true allows down to {})",
            fmt_num(KAPPA_RIGID),
            fmt_num(KAPPA_FLOOR)
        )
    };
    fail(
        key,
        message,
        Some(format!("{} ≤ κ ≤ {}", fmt_num(lowest), fmt_num(KAPPA_MAX))),
    )
}

/// What a campaign name would collide with in the results directory, if anything. The results
/// root holds the campaigns' export folders beside what the tool itself keeps there: the cache
/// (`cache-v1`; `gc` removes every other `cache-v*` as an old layout) and the tracked
/// `README.md`. Compared without case, for case-insensitive file systems.
pub fn reserved_results_name(name: &str) -> Option<&'static str> {
    let lower = name.to_ascii_lowercase();
    if lower.starts_with("cache-v") {
        return Some("a cache directory (`gc` removes every `cache-v*` but the current one)");
    }
    (lower == "readme.md").then_some("the results directory's README")
}

/// Checks everything; returns the resolved manifest or the first failure.
pub fn validate(raw: &RawManifest) -> Check<Checked> {
    check_campaign(raw)?;
    let m = &raw.material;
    let (normal_floor, dissipation, resolved_alpha) = check_material(m)?;
    let s = &raw.sizes;
    let d_mean = check_sizes(s)?;

    // [numerics] (κ itself is checked per σ_n below)
    let n = &raw.numerics;
    let w = &raw.sweep;
    let stiffness = check_stiffness(m, n, w)?;
    let dt_fractions = check_dt_fractions(n, w)?;
    check_numerics(n, s)?;
    check_dt_bound(n, w, &dt_fractions, resolved_alpha)?;

    let g = &raw.geometry;
    let layer_d = check_geometry(g, s, n.skin_m, d_mean)?;

    // [protocol]
    let p = &raw.protocol;
    check_pack_protocol(p, n.max_overlap_fraction)?;
    let strain_sample_min = check_strain_sample(p)?;
    let sample_every = check_sample_every(p, strain_sample_min)?;
    check_int("protocol.snapshots", u64::from(p.snapshots), 1, 1_000_000)?;
    let chain = check_chain(p)?;
    let adaptive = check_adaptive(p, strain_sample_min)?;
    let checkpoint = check_checkpointing(p)?;

    // [sweep]
    check_list("sweep.mu_p", &w.mu_p, Interval::closed(0.0, 10.0))?;
    let targets: Vec<(f64, ShearTarget)> = match (&w.inertial_number, &w.pairs) {
        (Some(_), Some(_)) => {
            return fail(
                "sweep.pairs",
                "both sweep.inertial_number and sweep.pairs are given",
                Some("one of them: inertial_number (with sigma_n_pa) or pairs".to_owned()),
            )
        }
        (None, None) => {
            return fail(
                "sweep.inertial_number",
                "no state points given",
                Some("sweep.inertial_number (with sweep.sigma_n_pa) or sweep.pairs".to_owned()),
            )
        }
        (Some(list), None) => {
            check_list(
                "sweep.inertial_number",
                list,
                Interval::open_closed(0.0, 10.0),
            )?;
            let Some(sigma_n) = w.sigma_n_pa else {
                return fail(
                    "sweep.sigma_n_pa",
                    "required with sweep.inertial_number but missing",
                    Some(Interval::positive().to_string()),
                );
            };
            check_range("sweep.sigma_n_pa", sigma_n, SIGMA_N_RANGE_PA)?;
            list.iter()
                .map(|&i| (sigma_n, ShearTarget::InertialNumber(i)))
                .collect()
        }
        (None, Some(pairs)) => {
            if let Some(sigma_n) = w.sigma_n_pa {
                return fail(
                    "sweep.sigma_n_pa",
                    format!(
                        "value {} is not used with sweep.pairs (each pair sets its σ_n)",
                        fmt_num(sigma_n)
                    ),
                    Some("absent when sweep.pairs is given".to_owned()),
                );
            }
            if pairs.is_empty() {
                return fail(
                    "sweep.pairs",
                    "the list is empty",
                    Some("one or more {sigma_n_pa, wall_speed_m_s} pairs".to_owned()),
                );
            }
            check_int("sweep.pairs.len", pairs.len() as u64, 1, MAX_CASES)?;
            let mut out = Vec::with_capacity(pairs.len());
            for (i, pair) in pairs.iter().enumerate() {
                check_range(
                    &format!("sweep.pairs[{i}].sigma_n_pa"),
                    pair.sigma_n_pa,
                    SIGMA_N_RANGE_PA,
                )?;
                check_range(
                    &format!("sweep.pairs[{i}].wall_speed_m_s"),
                    pair.wall_speed_m_s,
                    Interval::open_closed(0.0, 1e3),
                )?;
                if let Some(j) = pairs[..i].iter().position(|q| {
                    q.sigma_n_pa == pair.sigma_n_pa && q.wall_speed_m_s == pair.wall_speed_m_s
                }) {
                    return fail(
                        format!("sweep.pairs[{i}]"),
                        format!("repeats sweep.pairs[{j}]"),
                        Some("distinct pairs".to_owned()),
                    );
                }
                out.push((
                    pair.sigma_n_pa,
                    ShearTarget::WallSpeed {
                        wall_speed_m_s: pair.wall_speed_m_s,
                    },
                ));
            }
            out
        }
    };
    let strain_samples: Vec<f64> = match &p.strain_sample {
        RawStrainSample::One(s) => vec![*s; targets.len()],
        RawStrainSample::PerStatePoint(list) => {
            if list.len() != targets.len() {
                return fail(
                    "protocol.strain_sample",
                    format!("{} values for {} state points", list.len(), targets.len()),
                    Some(format!(
                        "one value, or exactly {} (one per entry of {}, in order)",
                        targets.len(),
                        if w.pairs.is_some() {
                            "sweep.pairs"
                        } else {
                            "sweep.inertial_number"
                        }
                    )),
                );
            }
            list.clone()
        }
    };
    let seeds: Vec<u64> = match (&w.seeds, w.replicas) {
        (Some(_), Some(_)) => {
            return fail(
                "sweep.seeds",
                "both sweep.seeds and sweep.replicas are given",
                Some("one of them".to_owned()),
            )
        }
        (Some(seeds), None) => {
            if w.base_seed.is_some() {
                return fail(
                    "sweep.base_seed",
                    "not used with sweep.seeds",
                    Some("absent when sweep.seeds is given".to_owned()),
                );
            }
            if seeds.is_empty() {
                return fail(
                    "sweep.seeds",
                    "the list is empty",
                    Some("one or more distinct seeds".to_owned()),
                );
            }
            check_int("sweep.seeds.len", seeds.len() as u64, 1, 10_000).map_err(|e| {
                ValidationError {
                    key: "sweep.seeds".to_owned(),
                    ..e
                }
            })?;
            for (i, s) in seeds.iter().enumerate() {
                if let Some(j) = seeds[..i].iter().position(|t| t == s) {
                    return fail(
                        format!("sweep.seeds[{i}]"),
                        format!("value {s} repeats sweep.seeds[{j}]"),
                        Some("distinct seeds".to_owned()),
                    );
                }
            }
            seeds.clone()
        }
        (None, replicas) => {
            let replicas = replicas.unwrap_or(1);
            check_int("sweep.replicas", u64::from(replicas), 1, 10_000)?;
            let base = w.base_seed.unwrap_or(1);
            if base.checked_add(u64::from(replicas) - 1).is_none() {
                return fail(
                    "sweep.base_seed",
                    format!("value {base} overflows with {replicas} replicas"),
                    Some(format!("[0, {}]", u64::MAX - (u64::from(replicas) - 1))),
                );
            }
            (0..u64::from(replicas)).map(|r| base + r).collect()
        }
    };

    // The sweep's size, before anything is expanded.
    let cases = [
        w.mu_p.len() as u64,
        targets.len() as u64,
        stiffness.len() as u64,
        dt_fractions.len() as u64,
        seeds.len() as u64,
    ]
    .iter()
    .try_fold(1u64, |acc, &n| acc.checked_mul(n))
    .unwrap_or(u64::MAX);
    if cases > MAX_CASES {
        return fail(
            "sweep",
            format!(
                "{} μ_p × {} state points × {} κ × {} dt × {} seeds = {cases} cases, more than {MAX_CASES}",
                w.mu_p.len(),
                targets.len(),
                stiffness.len(),
                dt_fractions.len(),
                seeds.len()
            ),
            Some(format!("at most {MAX_CASES} cases; split the study into several manifests")),
        );
    }
    // A chained case may discard more than a chain's first (chain_strain_discard has its own
    // range): the budget takes the larger of the two for every case.
    let discard = chain.map_or(p.strain_discard, |(_, d)| d.max(p.strain_discard));
    let per_state_point: f64 = strain_samples.iter().map(|s| discard + s).sum();
    let total_strain = (cases / targets.len().max(1) as u64) as f64 * per_state_point;
    if total_strain > MAX_TOTAL_STRAIN {
        return fail(
            "sweep",
            format!(
                "{cases} cases × {} strain each on average = {} units of strain, more than {}",
                fmt_approx(total_strain / cases.max(1) as f64),
                fmt_approx(total_strain),
                fmt_num(MAX_TOTAL_STRAIN)
            ),
            Some(format!(
                "at most {} units of strain in all",
                fmt_num(MAX_TOTAL_STRAIN)
            )),
        );
    }

    // κ at every σ_n of the sweep, then the dt bound of a sheared cell at high μ_p, which
    // depends on μ_p and κ (sim::validate::FRICTION_STABILITY_TABLE).
    for &(sigma_n, _) in &targets {
        for (stiff, key) in &stiffness {
            check_kappa(*stiff, key, m.poisson, sigma_n, n.allow_soft)?;
        }
    }
    let mu_max = w.mu_p.iter().copied().fold(0.0f64, f64::max);
    for &(sigma_n, _) in &targets {
        for (stiff, _) in &stiffness {
            let kappa = match *stiff {
                Stiffness::Youngs(e) => kappa_from_youngs(e, m.poisson, sigma_n),
                Stiffness::Kappa(k) => k,
            };
            let bound = granrheo_sim::max_stable_dt_fraction_friction(mu_max, kappa);
            for (i, &dt) in dt_fractions.iter().enumerate() {
                if dt > bound {
                    return fail(
                        dt_key(w, i),
                        format!(
                            "value {} is above the measured stability bound {} of a sheared cell at sweep.mu_p = {} and κ = {} (sticking contacts at μ_p > 1 couple the spheres' rotations)",
                            fmt_num(dt),
                            fmt_approx(bound),
                            fmt_num(mu_max),
                            fmt_approx(kappa)
                        ),
                        Some(format!("(0, {}]", fmt_approx_down(bound))),
                    );
                }
            }
        }
    }

    // The shortest run: a chained case discards chain_strain_discard.
    let shortest_discard = chain.map_or(p.strain_discard, |(_, d)| d.min(p.strain_discard));
    check_analysis(
        &raw.analysis,
        p,
        shortest_discard + strain_sample_min,
        adaptive.is_some(),
        layer_d,
    )?;
    check_fit(&raw.fit)?;
    check_removed_outputs(raw)?;

    Ok(Checked {
        raw: raw.clone(),
        stiffness: stiffness.into_iter().map(|(s, _)| s).collect(),
        stiffness_swept: w.kappa.is_some(),
        dt_fractions,
        dt_swept: w.dt_fraction.is_some(),
        resolved_alpha,
        dissipation,
        normal_floor,
        targets,
        strain_samples,
        seeds,
        sample_every,
        chain,
        adaptive,
        checkpoint,
        wall_layer: check_wall_layer(raw.geometry.wall_layer.as_ref())?,
    })
}

/// `[campaign]`: the name must be a usable, unreserved directory name.
fn check_campaign(raw: &RawManifest) -> Check<()> {
    let name = &raw.campaign.name;
    let name_ok = !name.is_empty()
        && name.len() <= 64
        && !name.starts_with('.')
        && name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || matches!(c, '-' | '_' | '.'));
    if !name_ok {
        return fail(
            "campaign.name",
            format!("value {name:?} is not a usable directory name"),
            Some(
                "1 to 64 characters of A–Z, a–z, 0–9, `-`, `_`, `.`, not starting with `.`"
                    .to_owned(),
            ),
        );
    }
    if let Some(reserved) = reserved_results_name(name) {
        return fail(
            "campaign.name",
            format!(
                "value {name:?} is reserved: `<results>/{name}/` would be {reserved}, which the campaign's export would overwrite"
            ),
            Some("any name not starting with `cache-v` (any case) and not `README.md`".to_owned()),
        );
    }
    Ok(())
}

/// `[material]`: (normal floor, dissipation as given, α resolved).
fn check_material(
    m: &super::raw::RawMaterial,
) -> Check<(
    granrheo_sim::spec::NormalFloor,
    granrheo_sim::spec::Dissipation,
    f64,
)> {
    // Every solid from aerogel to osmium, with room on both sides.
    check_range(
        "material.density_kg_m3",
        m.density_kg_m3,
        Interval::closed(1.0, 1e5),
    )?;
    check_range("material.poisson", m.poisson, Interval::open(-1.0, 0.5))?;
    if let Some(e) = m.youngs_modulus_pa {
        check_range("material.youngs_modulus_pa", e, Interval::positive())?;
    }
    let normal_floor = match m.normal_floor.unwrap_or(RawNormalFloor::Unclamped) {
        RawNormalFloor::Unclamped => granrheo_sim::spec::NormalFloor::Unclamped,
        RawNormalFloor::Clamped => granrheo_sim::spec::NormalFloor::ClampedAtZero,
    };
    let mut resolved_alpha = 0.9;
    let dissipation = match (m.alpha, m.restitution) {
        (Some(_), Some(_)) => {
            return fail(
                "material.restitution",
                "both material.alpha and material.restitution are given",
                Some("at most one of them (default: alpha = 0.9)".to_owned()),
            )
        }
        (Some(alpha), None) => {
            check_range(
                "material.alpha",
                alpha,
                Interval::closed_open(0.0, MAX_ALPHA),
            )?;
            resolved_alpha = alpha;
            granrheo_sim::spec::Dissipation::Alpha(alpha)
        }
        (None, Some(e)) => {
            check_range("material.restitution", e, Interval::open_closed(0.0, 1.0))?;
            // Solving for α with the clamped floor integrates the collision ~40 times
            // (about 0.5 s); it is done once here and reused by the engine backstop.
            let Some(alpha) = granrheo_sim::material::alpha_from_restitution(e, normal_floor)
            else {
                let lowest = granrheo_sim::restitution_from_alpha_ode(MAX_ALPHA, normal_floor);
                return fail(
                    "material.restitution",
                    format!(
                        "value {} cannot be reached with normal_floor = \"clamped\" (the lowest reachable, at α = {}, is {})",
                        fmt_num(e),
                        fmt_num(MAX_ALPHA),
                        fmt_approx(lowest)
                    ),
                    Some(format!("(0, 1] unclamped; [{}, 1] clamped", fmt_approx(lowest))),
                );
            };
            resolved_alpha = alpha;
            granrheo_sim::spec::Dissipation::Restitution(e)
        }
        (None, None) => granrheo_sim::spec::Dissipation::Alpha(0.9),
    };
    Ok((normal_floor, dissipation, resolved_alpha))
}

/// `[sizes]`: the mean diameter d̄ = (d_min + d_max)/2, m.
fn check_sizes(s: &super::raw::RawSizes) -> Check<f64> {
    check_range("sizes.d_max_m", s.d_max_m, Interval::open_closed(0.0, 1.0))?;
    if s.d_min_m.is_finite() && s.d_min_m > s.d_max_m {
        return fail(
            "sizes.d_min_m",
            format!(
                "value {} is larger than sizes.d_max_m = {}",
                fmt_num(s.d_min_m),
                fmt_num(s.d_max_m)
            ),
            Some(format!(
                "(0, {}] (at most sizes.d_max_m)",
                fmt_num(s.d_max_m)
            )),
        );
    }
    check_range(
        "sizes.d_min_m",
        s.d_min_m,
        Interval::open_closed(0.0, s.d_max_m),
    )?;
    if s.d_max_m > MAX_SIZE_RATIO * s.d_min_m {
        return fail(
            "sizes.d_max_m",
            format!(
                "value {} is more than {} · sizes.d_min_m",
                fmt_num(s.d_max_m),
                fmt_num(MAX_SIZE_RATIO)
            ),
            Some(format!(
                "[{}, {}] (d_min to {} d_min)",
                fmt_num(s.d_min_m),
                fmt_num(MAX_SIZE_RATIO * s.d_min_m),
                fmt_num(MAX_SIZE_RATIO)
            )),
        );
    }
    Ok(0.5 * (s.d_min_m + s.d_max_m))
}

/// `[geometry]`: the thinnest possible mobile layer (at random close packing), in d̄.
fn check_geometry(
    g: &super::raw::RawGeometry,
    s: &super::raw::RawSizes,
    skin_m: f64,
    d_mean: f64,
) -> Check<f64> {
    let min_length = 2.0 * (s.d_max_m + skin_m);
    // 10⁴ of the largest spheres across: 10⁸ spheres a layer, far past any n_mobile allowed.
    let max_length = 1e4 * s.d_max_m;
    for (key, value) in [("geometry.lx_m", g.lx_m), ("geometry.ly_m", g.ly_m)] {
        if value.is_finite() && value > max_length {
            return fail(
                key,
                format!(
                    "value {} is more than 10⁴ d_max = {} across",
                    fmt_num(value),
                    fmt_num(max_length)
                ),
                Some(format!(
                    "({}, {}]",
                    fmt_num(min_length),
                    fmt_num(max_length)
                )),
            );
        }
        if !(value.is_finite() && value > min_length) {
            return fail(
                key,
                format!(
                    "value {} is not above 2·(d_max + skin) = {} (a sphere would meet its own periodic image)",
                    fmt_num(value),
                    fmt_num(min_length)
                ),
                Some(format!("({}, ∞)", fmt_num(min_length))),
            );
        }
    }
    check_int("geometry.n_mobile", g.n_mobile, 1, 10_000_000)?;
    check_range(
        "geometry.wall_mass_factor",
        g.wall_mass_factor,
        Interval::open_closed(0.0, 1e6),
    )?;
    check_range(
        "geometry.wall_damping_ratio",
        g.wall_damping_ratio,
        Interval::closed(0.0, 10.0),
    )?;
    // Thinnest possible mobile layer: everything at random close packing.
    let volume = mean_sphere_volume_m3(s.d_min_m, s.d_max_m);
    let layer_d = g.n_mobile as f64 * volume / (PHI_RCP * g.lx_m * g.ly_m) / d_mean;
    if layer_d < MIN_LAYER_D {
        let needed = (MIN_LAYER_D * d_mean * PHI_RCP * g.lx_m * g.ly_m / volume).ceil();
        return fail(
            "geometry.n_mobile",
            format!(
                "value {} fills this box only {:.2} d̄ deep at random close packing; a shear cell needs at least {} d̄",
                g.n_mobile,
                layer_d,
                fmt_num(MIN_LAYER_D)
            ),
            Some(format!("[{}, 10000000] for this box", fmt_num(needed))),
        );
    }
    Ok(layer_d)
}

/// `[analysis]`, against the protocol it reads (contacts, bulk stress, the shortest run) and
/// the layer depth `layer_d` (d̄).
fn check_analysis(
    a: &super::raw::RawAnalysis,
    p: &RawProtocol,
    strain_total: f64,
    adaptive: bool,
    layer_d: f64,
) -> Check<()> {
    if let Some(onset) = a.steady_onset_strain {
        if adaptive {
            return fail(
                "analysis.steady_onset_strain",
                "is given with adaptive sampling (protocol.target_mu_rel_se): an adaptive run may stop before any fixed onset, and its stopping test detects the onset itself",
                Some("delete one of them".to_owned()),
            );
        }
        check_range(
            "analysis.steady_onset_strain",
            onset,
            Interval::closed_open(0.0, strain_total),
        )?;
    }
    check_range(
        "analysis.wall_band_d",
        a.wall_band_d,
        Interval::closed(0.0, 1e3),
    )?;
    // The gap between wall centre planes is at least the layer plus about one d̄.
    let gap_d = layer_d + 1.0;
    if 2.0 * a.wall_band_d >= gap_d {
        return fail(
            "analysis.wall_band_d",
            format!(
                "value {} leaves no bulk slab in a gap of about {:.2} d̄ (geometry.n_mobile at random close packing)",
                fmt_num(a.wall_band_d),
                gap_d
            ),
            Some(format!("[0, {:.2}) for this cell", 0.5 * gap_d)),
        );
    }
    check_range(
        "analysis.profile_bin_d",
        a.profile_bin_d,
        Interval::open_closed(0.0, 10.0),
    )?;
    check_int("analysis.min_blocks", u64::from(a.min_blocks), 2, 1000)?;
    check_int(
        "analysis.histogram_bins_linear",
        u64::from(a.histogram_bins_linear),
        2,
        10_000,
    )?;
    check_int(
        "analysis.histogram_bins_log",
        u64::from(a.histogram_bins_log),
        2,
        10_000,
    )?;
    check_range("analysis.mu_fl", a.mu_fl, Interval::closed(0.0, 10.0))?;
    check_range("analysis.beta", a.beta, Interval::closed(0.0, 100.0))?;
    for (key, wanted) in [
        ("analysis.coordination", a.coordination),
        ("analysis.force_histograms", a.force_histograms),
    ] {
        if wanted && !p.record_contacts {
            return fail(
                key,
                "value true needs contact lists, but protocol.record_contacts = false",
                Some("false, or set protocol.record_contacts = true".to_owned()),
            );
        }
    }
    if a.bulk_stress && !p.bulk_stress {
        return fail(
            "analysis.bulk_stress",
            "value true needs the bulk stress samples, but protocol.bulk_stress = false",
            Some("false, or set protocol.bulk_stress = true".to_owned()),
        );
    }
    Ok(())
}

/// `[fit]`.
fn check_fit(f: &super::raw::RawFit) -> Check<()> {
    check_range(
        "fit.verdict_tolerance_sigma",
        f.verdict_tolerance_sigma,
        Interval::open_closed(0.0, 100.0),
    )?;
    check_int(
        "fit.max_iterations",
        u64::from(f.max_iterations),
        1,
        1_000_000,
    )?;
    check_range(
        "fit.relative_tolerance",
        f.relative_tolerance,
        Interval::open_closed(0.0, 0.1),
    )?;
    Ok(())
}

/// `[outputs]`: its keys were removed; giving one is an error that says why.
fn check_removed_outputs(raw: &RawManifest) -> Check<()> {
    for (key, given) in [
        ("outputs.keep_snapshots", raw.outputs.keep_snapshots),
        ("outputs.keep_contacts", raw.outputs.keep_contacts),
    ] {
        if given.is_some() {
            return fail(
                key,
                "was removed: the shear entry always keeps its contact lists and snapshots, because the observe stage reads them (an analysis edit reruns no simulation); what the engine records is set by protocol.record_contacts and protocol.snapshots",
                Some("delete the key (and the [outputs] table)".to_owned()),
            );
        }
    }
    Ok(())
}

/// The dense named layer's hole-fill fraction.
pub const DENSE_HOLE_FILL_FRACTION: f64 = 0.85;

/// `geometry.wall_layer`.
fn check_wall_layer(raw: Option<&RawWallLayer>) -> Check<WallLayer> {
    let base = WallLayer::NO_PASSABLE_HOLES;
    let t = match raw {
        None | Some(RawWallLayer::Named(RawWallLayerName::NoPassableHoles)) => return Ok(base),
        Some(RawWallLayer::Named(RawWallLayerName::Dense)) => {
            return Ok(WallLayer {
                hole_fill_fraction: DENSE_HOLE_FILL_FRACTION,
                ..base
            })
        }
        Some(RawWallLayer::Custom(t)) => t,
    };
    let layer = WallLayer {
        rsa_attempts_per_disk: t
            .rsa_attempts_per_disk
            .unwrap_or(base.rsa_attempts_per_disk),
        hole_fill_fraction: t.hole_fill_fraction.unwrap_or(base.hole_fill_fraction),
        monodisperse: t.sizes == Some(RawWallSizes::Mean),
    };
    check_range(
        "geometry.wall_layer.rsa_attempts_per_disk",
        layer.rsa_attempts_per_disk,
        Interval::open_closed(0.0, 1000.0),
    )?;
    check_range(
        "geometry.wall_layer.hole_fill_fraction",
        layer.hole_fill_fraction,
        Interval::closed(0.1, 1.0),
    )?;
    Ok(layer)
}

/// `numerics.kappa`, `material.youngs_modulus_pa` or `sweep.kappa`: the stiffnesses with the
/// key each came from.
fn check_stiffness(
    m: &super::raw::RawMaterial,
    n: &super::raw::RawNumerics,
    w: &super::raw::RawSweep,
) -> Check<Vec<(Stiffness, String)>> {
    Ok(match (m.youngs_modulus_pa, n.kappa, &w.kappa) {
        (Some(_), Some(_), _) => {
            return fail(
                "numerics.kappa",
                "both material.youngs_modulus_pa and numerics.kappa are given",
                Some("exactly one of them".to_owned()),
            )
        }
        (Some(_), None, Some(_)) | (None, Some(_), Some(_)) => return fail(
            "sweep.kappa",
            "a κ sweep replaces material.youngs_modulus_pa and numerics.kappa, but one is given",
            Some("sweep.kappa alone, or one of the other two".to_owned()),
        ),
        (None, None, None) => {
            return fail(
                "numerics.kappa",
                "no stiffness given",
                Some("exactly one of material.youngs_modulus_pa and numerics.kappa".to_owned()),
            )
        }
        (Some(e), None, None) => vec![(
            Stiffness::Youngs(e),
            "material.youngs_modulus_pa".to_owned(),
        )],
        (None, Some(k), None) => {
            check_range("numerics.kappa", k, Interval::positive())?;
            vec![(Stiffness::Kappa(k), "numerics.kappa".to_owned())]
        }
        (None, None, Some(list)) => {
            check_list("sweep.kappa", list, Interval::positive())?;
            list.iter()
                .enumerate()
                .map(|(i, &k)| (Stiffness::Kappa(k), format!("sweep.kappa[{i}]")))
                .collect()
        }
    })
}

/// `numerics.dt_fraction` or `sweep.dt_fraction`: the dt fractions, each in range.
fn check_dt_fractions(n: &super::raw::RawNumerics, w: &super::raw::RawSweep) -> Check<Vec<f64>> {
    Ok(match (n.dt_fraction, &w.dt_fraction) {
        (Some(_), Some(_)) => {
            return fail(
                "sweep.dt_fraction",
                "a dt sweep replaces numerics.dt_fraction, but that is given too",
                Some("one of them".to_owned()),
            )
        }
        (None, None) => {
            return fail(
                "numerics.dt_fraction",
                "required key is missing",
                Some(Interval::closed(MIN_DT_FRACTION, MAX_DT_FRACTION).to_string()),
            )
        }
        (Some(dt), None) => {
            check_range(
                "numerics.dt_fraction",
                dt,
                Interval::closed(MIN_DT_FRACTION, MAX_DT_FRACTION),
            )?;
            vec![dt]
        }
        (None, Some(list)) => {
            check_list(
                "sweep.dt_fraction",
                list,
                Interval::closed(MIN_DT_FRACTION, MAX_DT_FRACTION),
            )?;
            list.clone()
        }
    })
}

/// The rest of `[numerics]`: skin (at most d_min), threads, overlap guard.
fn check_numerics(n: &super::raw::RawNumerics, s: &super::raw::RawSizes) -> Check<()> {
    if !Interval::open_closed(0.0, s.d_min_m).contains(n.skin_m) {
        return fail(
            "numerics.skin_m",
            format!("value {} is out of range", fmt_num(n.skin_m)),
            Some(format!(
                "(0, {}] (at most sizes.d_min_m)",
                fmt_num(s.d_min_m)
            )),
        );
    }
    check_int("numerics.threads", n.threads, 1, 256)?;
    check_range(
        "numerics.max_overlap_fraction",
        n.max_overlap_fraction,
        Interval::open_closed(0.0, 0.5),
    )?;
    Ok(())
}

/// Every dt fraction below the engine's measured stability bound for α and the overlap guard.
fn check_dt_bound(
    n: &super::raw::RawNumerics,
    w: &super::raw::RawSweep,
    dt_fractions: &[f64],
    resolved_alpha: f64,
) -> Check<()> {
    // The engine's measured stability bound of the stuck tangential mode depends on α and on
    // the overlap guard (at α = 0.9: ≈ 0.336 for 0.1, ≈ 0.40 for 0.05).
    let dt_bound =
        granrheo_sim::validate::max_stable_dt_fraction(resolved_alpha, n.max_overlap_fraction);
    for (i, &dt) in dt_fractions.iter().enumerate() {
        if dt > dt_bound {
            return fail(
                dt_key(w, i),
                format!(
                    "value {} is above the engine's measured stability bound {} for α = {} and numerics.max_overlap_fraction = {}",
                    fmt_num(dt),
                    fmt_approx(dt_bound),
                    fmt_approx(resolved_alpha),
                    fmt_num(n.max_overlap_fraction)
                ),
                Some(format!("(0, {}]", fmt_approx_down(dt_bound))),
            );
        }
    }
    Ok(())
}

/// The key dt fraction `i` came from: the sweep's list entry or the single value.
fn dt_key(w: &super::raw::RawSweep, i: usize) -> String {
    if w.dt_fraction.is_some() {
        format!("sweep.dt_fraction[{i}]")
    } else {
        "numerics.dt_fraction".to_owned()
    }
}

/// `[protocol]`'s pack keys and the discarded strain; `max_overlap_fraction`
/// (`numerics.max_overlap_fraction`) bounds the approach overlap
/// (`granrheo_sim::validate::max_approach_overlap_fraction` gives the reason).
fn check_pack_protocol(p: &RawProtocol, max_overlap_fraction: f64) -> Check<()> {
    check_range(
        "protocol.pack_mu_p",
        p.pack_mu_p,
        Interval::closed(0.0, 10.0),
    )?;
    check_range(
        "protocol.pack_ke_tolerance",
        p.pack_ke_tolerance,
        Interval::open_closed(0.0, 1.0),
    )?;
    if let Some(overlap) = p.pack_approach_overlap {
        check_range(
            "protocol.pack_approach_overlap",
            overlap,
            Interval::open_closed(
                0.0,
                granrheo_sim::validate::max_approach_overlap_fraction(max_overlap_fraction),
            ),
        )?;
    }
    check_int(
        "protocol.pack_max_steps",
        p.pack_max_steps,
        1,
        1_000_000_000_000,
    )?;
    check_range(
        "protocol.strain_discard",
        p.strain_discard,
        Interval::closed(0.0, 1e4),
    )?;
    Ok(())
}

/// `protocol.strain_sample` (one value or one per state point): the smallest, which bounds
/// the sample and check intervals.
fn check_strain_sample(p: &RawProtocol) -> Check<f64> {
    let strain_allowed = Interval::open_closed(0.0, 1e4);
    Ok(match &p.strain_sample {
        RawStrainSample::One(s) => {
            check_range("protocol.strain_sample", *s, strain_allowed)?;
            *s
        }
        RawStrainSample::PerStatePoint(list) => {
            if list.is_empty() {
                return fail(
                    "protocol.strain_sample",
                    "the list is empty",
                    Some(format!(
                        "one value in {strain_allowed}, or one per state point"
                    )),
                );
            }
            for (i, &s) in list.iter().enumerate() {
                check_range(&format!("protocol.strain_sample[{i}]"), s, strain_allowed)?;
            }
            list.iter().copied().fold(f64::INFINITY, f64::min)
        }
    })
}

/// `protocol.sample_every_strain` or `sample_every_steps` (exactly one).
fn check_sample_every(p: &RawProtocol, strain_sample_min: f64) -> Check<SampleInterval> {
    Ok(match (p.sample_every_strain, p.sample_every_steps) {
        (Some(_), Some(_)) => {
            return fail(
                "protocol.sample_every_steps",
                "both protocol.sample_every_strain and protocol.sample_every_steps are given",
                Some("exactly one of them".to_owned()),
            )
        }
        (None, None) => {
            return fail(
                "protocol.sample_every_strain",
                "no sample interval given",
                Some(
                    "exactly one of protocol.sample_every_strain and protocol.sample_every_steps"
                        .to_owned(),
                ),
            )
        }
        (Some(strain), None) => {
            check_range(
                "protocol.sample_every_strain",
                strain,
                Interval::open_closed(0.0, strain_sample_min),
            )?;
            SampleInterval::Strain(strain)
        }
        (None, Some(steps)) => {
            check_int("protocol.sample_every_steps", steps, 1, u64::MAX)?;
            SampleInterval::Steps(steps)
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn engine_errors_map_to_manifest_keys() {
        let kappa = KeyOrigins {
            stiffness: "numerics.kappa",
        };
        let e = granrheo_sim::SimError::InvalidParameter {
            parameter: "numerics.dt_fraction",
            value: 0.7,
            allowed: "in (0, 0.5]".into(),
        };
        let v = from_engine(e, true, true, &kappa);
        assert_eq!(v.key, "numerics.dt_fraction");
        assert_eq!(
            v.message,
            "the engine refuses numerics.dt_fraction = 0.7 for this case"
        );
        assert_eq!(
            manifest_key("contact.mu_p", true, true, &kappa),
            "sweep.mu_p"
        );
        assert_eq!(
            manifest_key("contact.mu_p", false, false, &kappa),
            "protocol.pack_mu_p"
        );
        assert_eq!(
            manifest_key("cell.lx_m", false, false, &kappa),
            "geometry.lx_m"
        );
        // A derived value names the key the user wrote, and says it is derived.
        let e = granrheo_sim::SimError::InvalidParameter {
            parameter: "contact.material.youngs_pa",
            value: f64::INFINITY,
            allowed: "> 0".into(),
        };
        let v = from_engine(e, true, true, &kappa);
        assert_eq!(v.key, "numerics.kappa");
        assert!(
            v.message.contains("(derived from numerics.kappa)"),
            "{}",
            v.message
        );
        let e = granrheo_sim::SimError::InvalidParameter {
            parameter: "wall_speed_m_s",
            value: 0.0,
            allowed: "> 0".into(),
        };
        assert_eq!(
            from_engine(e.clone(), true, true, &kappa).key,
            "sweep.inertial_number"
        );
        assert_eq!(from_engine(e, true, false, &kappa).key, "sweep.pairs");
    }

    #[test]
    fn intervals_print_and_contain() {
        let i = Interval::open_closed(0.0, 0.35);
        assert_eq!(i.to_string(), "(0, 0.35]");
        assert!(i.contains(0.35) && !i.contains(0.0) && !i.contains(f64::NAN));
        assert_eq!(Interval::open(-1.0, 0.5).to_string(), "(-1, 0.5)");
        assert_eq!(Interval::positive().to_string(), "(0, ∞)");
        assert!(!Interval::positive().contains(f64::INFINITY));
    }

    #[test]
    fn numbers_print_short() {
        assert_eq!(fmt_num(0.1), "0.1");
        assert_eq!(fmt_num(2650.0), "2650");
        assert_eq!(fmt_num(1e4), "1e4");
        assert_eq!(fmt_num(f64::NAN), "nan");
        assert_eq!(fmt_num(f64::NEG_INFINITY), "-inf");
        assert_eq!(fmt_approx(476.9642677305549), "477");
        assert_eq!(fmt_approx(45123.9), "4.51e4");
        assert_eq!(fmt_approx_down(0.40279), "0.402");
        assert_eq!(fmt_approx_down(0.5), "0.5");
        assert_eq!(fmt_num(29e9), "2.9e10");
        assert_eq!(fmt_num(1e-5), "1e-5");
        assert_eq!(fmt_num(0.0), "0");
    }

    #[test]
    fn kappa_and_youngs_are_inverse() {
        // The paper: E = 29 GPa, ν = 0.2, σ_n = 100 Pa → κ ≈ 4.5e5 (DESIGN §3).
        let kappa = kappa_from_youngs(29e9, 0.2, 100.0);
        assert!((kappa / 4.5e5 - 1.0).abs() < 0.02, "κ = {kappa}");
        let e = youngs_from_kappa(kappa, 0.2, 100.0);
        assert!((e / 29e9 - 1.0).abs() < 1e-12, "E = {e}");
        // κ = 1e4 at σ_n = 100 Pa, ν = 0.2 → E = 0.96 · 100 Pa · 1e6 = 9.6e7 Pa.
        let e = youngs_from_kappa(1e4, 0.2, 100.0);
        assert!((e - 0.96 * 100.0 * 1e6).abs() < 1e-3, "E = {e}");
    }

    #[test]
    fn mean_volume_of_uniform_diameters() {
        let d = 2e-3;
        let v = mean_sphere_volume_m3(d, d);
        assert!((v - std::f64::consts::PI / 6.0 * d * d * d).abs() < 1e-20);
        // ⟨d³⟩ for U[2, 2.5] mm: (2.5⁴ − 2⁴)/(4·0.5) mm³ = 11.53125 mm³.
        let v = mean_sphere_volume_m3(2e-3, 2.5e-3);
        assert!((v / (std::f64::consts::PI / 6.0 * 11.53125e-9) - 1.0).abs() < 1e-12);
    }
}
