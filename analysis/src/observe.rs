//! The observe stage's pure core: one case's records in, one [`ObservedCase`] row (plus the
//! force histograms and the mean velocity profile for figures) out.
//!
//! Order of work: wall stresses for every sample → steady-state onset from τ(t), σ_n(t), H(t)
//! (or the override) → block averages over the steady samples (wall observables) → per-snapshot
//! observables over the steady snapshots (those at or after the onset strain), each a short
//! time series block-averaged in turn → derived quantities (Θ, I from the bulk shear rate)
//! with errors combined in quadrature → regime. Only what [`Wanted`] asks for is computed;
//! snapshot-based estimates are NaN (mean, se and n_eff) when no steady snapshot carries what
//! they need, and a snapshot series shorter than `min_snapshot_blocks` gets its plain mean with
//! se NaN.
//!
//! A case is *trusted* when the onset is not at the detector's search limit, the blocked
//! standard errors of τ, σ_n and H reached their plateau, and none of their block means drift
//! beyond `drift_threshold` standard errors of the slope; every failed condition is listed in
//! [`CaseObservation::untrusted_reasons`].

use crate::blocks::{
    block_average, combine_independent, delta_method, mean, nan_estimate, ratio_of_means,
    BlockAverage,
};
use crate::case::{Estimate, ObservedCase};
use crate::contacts::network_stats;
use crate::error::{require_positive, AnalysisError};
use crate::histogram::{histogram, tail_rate, Binning, ForceHistogram, ForceQuantity, ForceUnit};
use crate::observables::{
    bulk_stress, frictional_number, sphere_mass_kg, wall_stresses, GRAVITY_M_S2,
};
use crate::profile::{
    bin_count, bulk_shear_rate, granular_temperature, mean_profile, velocity_profile,
    VelocityProfile,
};
use crate::records::{SnapshotFrame, WallSeries, KIND_MOBILE};
use crate::regime::{flow_regime, RegimeBoundaries};
use crate::slab::{column_grid, column_solid_fractions, solid_fraction, Slab};
use crate::steady::{steady_state, SteadyState};

/// What the case is, as far as the analysis needs to know.
#[derive(Clone, Debug, PartialEq)]
pub struct CaseMeta {
    /// Case identifier (stable, from the manifest).
    pub case_id: String,
    /// Inter-particle friction μ_p.
    pub mu_p: f64,
    /// Imposed normal stress σ_n, Pa.
    pub sigma_n_target_pa: f64,
    /// Relative wall speed U_w, m/s.
    pub wall_speed_m_s: f64,
    /// Particle density ρ, kg/m³.
    pub density_kg_m3: f64,
    /// Mean mobile diameter d̄, m.
    pub mean_diameter_m: f64,
    /// Periodic length in x, m.
    pub lx_m: f64,
    /// Periodic length in y, m.
    pub ly_m: f64,
}

/// Which snapshot-based observables to compute (the wall observables are always computed).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Wanted {
    /// φ_s in the bulk slab and the whole-gap φ (needs particles).
    pub solid_fraction: bool,
    /// Velocity profile, T_g, Θ and the bulk shear rate / I (needs particles).
    pub temperature: bool,
    /// Z_c, φ_NR and the rattler fraction (needs particles and contacts).
    pub contacts: bool,
    /// Bulk Love–Weber stress (from contacts, or from the series' bulk stress when recorded).
    pub bulk_stress: bool,
    /// Force histograms and the tail rate (needs contacts).
    pub histograms: bool,
}

impl Default for Wanted {
    fn default() -> Self {
        Wanted {
            solid_fraction: true,
            temperature: true,
            contacts: true,
            bulk_stress: true,
            histograms: true,
        }
    }
}

impl Wanted {
    /// Nothing from snapshots: the wall observables only.
    pub const WALLS_ONLY: Wanted = Wanted {
        solid_fraction: false,
        temperature: false,
        contacts: false,
        bulk_stress: false,
        histograms: false,
    };

    /// True when any observable needs snapshots with particles.
    pub fn needs_particles(&self) -> bool {
        self.solid_fraction
            || self.temperature
            || self.contacts
            || self.bulk_stress
            || self.histograms
    }

    /// True when any observable needs contact lists.
    pub fn needs_contacts(&self) -> bool {
        self.contacts || self.bulk_stress || self.histograms
    }
}

/// Analysis settings (part of the observe stage's key).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ObserveSettings {
    /// Strain at which the steady state starts; None: detect it.
    pub onset_strain_override: Option<f64>,
    /// Width of the band excluded at each wall from the bulk slab, in d̄.
    pub wall_band_diameters: f64,
    /// Velocity-profile bin width, in d̄.
    pub profile_bin_diameters: f64,
    /// Fewest blocks for the wall time series (and fewest steady samples).
    pub min_blocks: usize,
    /// Fewest blocks for the per-snapshot series.
    pub min_snapshot_blocks: usize,
    /// Linear bins of the force histograms.
    pub histogram_bins_linear: usize,
    /// Logarithmic bins of the force histograms.
    pub histogram_bins_log: usize,
    /// Start of the exponential tail fit, in units of ⟨f⟩.
    pub tail_from_mean: f64,
    /// μ_fl of the frictional number.
    pub mu_fl: f64,
    /// β of the frictional number.
    pub beta: f64,
    /// |t| of the block-mean slope above which a series counts as drifting.
    pub drift_threshold: f64,
    /// Contacts a sphere needs to count as a non-rattler.
    pub non_rattler_min_contacts: u32,
    /// DeGiuli regime boundaries.
    pub regime: RegimeBoundaries,
    /// Observables asked for.
    pub wanted: Wanted,
}

impl Default for ObserveSettings {
    fn default() -> Self {
        ObserveSettings {
            onset_strain_override: None,
            wall_band_diameters: 2.0,
            profile_bin_diameters: 1.0,
            min_blocks: 16,
            min_snapshot_blocks: 4,
            histogram_bins_linear: 50,
            histogram_bins_log: 40,
            tail_from_mean: 1.0,
            mu_fl: 0.1,
            beta: 3.5,
            drift_threshold: 3.0,
            non_rattler_min_contacts: 3,
            regime: RegimeBoundaries::default(),
            wanted: Wanted::default(),
        }
    }
}

impl ObserveSettings {
    /// Checks every setting's range (called by [`observe_case`]).
    pub fn validate(&self) -> Result<(), AnalysisError> {
        let invalid = |name: &'static str, value: String, allowed: &'static str| {
            Err(AnalysisError::InvalidInput {
                name,
                value,
                allowed,
            })
        };
        if let Some(s) = self.onset_strain_override {
            if !(s.is_finite() && s >= 0.0) {
                return invalid("onset_strain_override", format!("{s}"), "finite and ≥ 0");
            }
        }
        if !(self.wall_band_diameters.is_finite() && self.wall_band_diameters >= 0.0) {
            return invalid(
                "wall_band_diameters",
                format!("{}", self.wall_band_diameters),
                "finite and ≥ 0",
            );
        }
        require_positive("profile_bin_diameters", self.profile_bin_diameters)?;
        if self.min_blocks < 2 || self.min_snapshot_blocks < 2 {
            return invalid(
                "min_blocks / min_snapshot_blocks",
                format!("{} / {}", self.min_blocks, self.min_snapshot_blocks),
                "≥ 2",
            );
        }
        if self.histogram_bins_linear == 0 || self.histogram_bins_log == 0 {
            return invalid(
                "histogram_bins_linear / histogram_bins_log",
                format!(
                    "{} / {}",
                    self.histogram_bins_linear, self.histogram_bins_log
                ),
                "≥ 1",
            );
        }
        if !(self.tail_from_mean.is_finite() && self.tail_from_mean >= 0.0) {
            return invalid(
                "tail_from_mean",
                format!("{}", self.tail_from_mean),
                "finite and ≥ 0",
            );
        }
        if !(self.mu_fl.is_finite()
            && self.beta.is_finite()
            && self.mu_fl > 0.0
            && self.beta >= 0.0)
        {
            return invalid(
                "mu_fl / beta",
                format!("{} / {}", self.mu_fl, self.beta),
                "μ_fl > 0 and β ≥ 0",
            );
        }
        require_positive("drift_threshold", self.drift_threshold)?;
        let r = &self.regime;
        for (name, v) in [
            ("regime.frictionless_prefactor", r.frictionless_prefactor),
            ("regime.rolling_prefactor", r.rolling_prefactor),
        ] {
            require_positive(name, v)?;
        }
        if !(r.frictionless_exponent.is_finite() && r.rolling_exponent.is_finite()) {
            return invalid(
                "regime exponents",
                format!("{} / {}", r.frictionless_exponent, r.rolling_exponent),
                "finite",
            );
        }
        Ok(())
    }
}

/// Blocking diagnostics of one wall series.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SeriesDiagnostics {
    /// Which series (`tau`, `sigma_n`, `height`).
    pub name: &'static str,
    /// Its block average.
    pub blocks: BlockAverage,
}

/// Everything the observe stage derives for one case.
#[derive(Clone, Debug, PartialEq)]
pub struct CaseObservation {
    /// The Parquet row.
    pub row: ObservedCase,
    /// The steady state used.
    pub steady: SteadyState,
    /// Steady samples averaged.
    pub steady_samples: usize,
    /// Steady snapshots used (0 when none carried particles).
    pub steady_snapshots: usize,
    /// Blocking diagnostics of τ, σ_n and H.
    pub diagnostics: Vec<SeriesDiagnostics>,
    /// Why the case is not trusted (empty when trusted).
    pub untrusted_reasons: Vec<String>,
    /// Force histograms: for each of |f|, f_n, |f_t| (in that order), by ⟨f⟩ and by ⟨m_p⟩g,
    /// linear then logarithmic bins (empty unless asked for and contacts were recorded).
    pub histograms: Vec<ForceHistogram>,
    /// Mean velocity profile over the steady snapshots (None unless asked for and particles
    /// were recorded).
    pub profile: Option<VelocityProfile>,
}

fn check_meta(meta: &CaseMeta) -> Result<(), AnalysisError> {
    require_positive("density_kg_m3", meta.density_kg_m3)?;
    require_positive("mean_diameter_m", meta.mean_diameter_m)?;
    require_positive("lx_m", meta.lx_m)?;
    require_positive("ly_m", meta.ly_m)?;
    if !(meta.wall_speed_m_s.is_finite() && meta.wall_speed_m_s != 0.0) {
        return Err(AnalysisError::InvalidInput {
            name: "wall_speed_m_s",
            value: format!("{}", meta.wall_speed_m_s),
            allowed: "finite and non-zero",
        });
    }
    if !(meta.mu_p.is_finite() && meta.mu_p >= 0.0) {
        return Err(AnalysisError::InvalidInput {
            name: "mu_p",
            value: format!("{}", meta.mu_p),
            allowed: "finite and ≥ 0",
        });
    }
    Ok(())
}

/// Block average of a per-snapshot series: blocked when long enough, else the plain mean with
/// se NaN; NaN when empty.
fn snapshot_estimate(values: &[f64], min_blocks: usize) -> Estimate {
    let finite: Vec<f64> = values.iter().copied().filter(|v| v.is_finite()).collect();
    if finite.is_empty() {
        return nan_estimate();
    }
    match block_average(&finite, min_blocks) {
        Ok(avg) => avg.estimate(),
        Err(_) => Estimate {
            mean: mean(&finite),
            se: f64::NAN,
            n_eff: finite.len() as f64,
        },
    }
}

/// Fewest footprint columns for the spatial standard error of φ.
const MIN_COLUMNS: usize = 4;

/// A solid fraction's estimate with its standard error the larger of the time-blocked one and
/// the spatial one: the scatter of the columns' time means over √(columns). The time series of
/// one run cannot see the structure the run keeps for longer than it lasts (its packing, its
/// wall layer): replica pairs of `error_calibration` differ by 3.4 time-blocked se (rms over
/// 10 pairs, docs/measurements.md §15) and by 1.3 of these. n_eff is scaled with the se.
fn solid_fraction_estimate(values: &[f64], columns: &[Vec<f64>], min_blocks: usize) -> Estimate {
    let time = snapshot_estimate(values, min_blocks);
    let k = columns.first().map_or(0, Vec::len);
    // One snapshot: no error bar of either kind.
    if k < MIN_COLUMNS || columns.len() < 2 || columns.iter().any(|c| c.len() != k) {
        return time;
    }
    let means: Vec<f64> = (0..k)
        .map(|j| mean(&columns.iter().map(|c| c[j]).collect::<Vec<f64>>()))
        .collect();
    let spatial = (crate::blocks::sample_variance(&means) / k as f64).sqrt();
    if !spatial.is_finite() || spatial <= time.se {
        return time;
    }
    // Too few snapshots for a blocked se (an adaptive run that stopped early): the spatial one
    // alone, with one effective sample per snapshot.
    let n_eff = if time.se.is_finite() {
        time.n_eff * (time.se / spatial).powi(2)
    } else {
        time.n_eff
    };
    Estimate {
        mean: time.mean,
        se: spatial,
        n_eff,
    }
}

/// Scales an estimate by a constant factor.
fn scaled(e: Estimate, factor: f64) -> Estimate {
    Estimate {
        mean: e.mean * factor,
        se: e.se * factor.abs(),
        n_eff: e.n_eff,
    }
}

/// Per-snapshot series collected over the steady snapshots.
#[derive(Default)]
struct SnapshotSeries {
    phi_s: Vec<f64>,
    phi_gap: Vec<f64>,
    /// Per steady snapshot, φ_s and φ_gap of each footprint column (`slab::column_grid`).
    phi_s_columns: Vec<Vec<f64>>,
    phi_gap_columns: Vec<Vec<f64>>,
    t_g: Vec<f64>,
    gamma_bulk: Vec<f64>,
    z_c: Vec<f64>,
    phi_nr: Vec<f64>,
    rattlers: Vec<f64>,
    bulk_tau: Vec<f64>,
    bulk_sigma: Vec<f64>,
    forces: [Vec<f64>; 3],
    mobile_mass_sum: f64,
    mobile_count: usize,
    profiles: Vec<VelocityProfile>,
    used: usize,
}

fn collect_snapshots(
    frames: &[&SnapshotFrame],
    meta: &CaseMeta,
    settings: &ObserveSettings,
) -> Result<SnapshotSeries, AnalysisError> {
    let wanted = settings.wanted;
    let d = meta.mean_diameter_m;
    let mut out = SnapshotSeries::default();
    if frames.is_empty() {
        return Ok(out);
    }
    let mean_height = frames.iter().map(|f| f.height_m()).sum::<f64>() / frames.len() as f64;
    let n_bins = bin_count(mean_height, settings.profile_bin_diameters * d);
    let band = settings.wall_band_diameters * d;
    for frame in frames {
        frame.validate()?;
        let slab = Slab::bulk(frame, band);
        if slab.thickness_m() <= 0.0 {
            return Err(AnalysisError::InvalidInput {
                name: "wall_band_diameters",
                value: format!("{}", settings.wall_band_diameters),
                allowed: "less than half the gap in d̄ (the bulk slab would be empty)",
            });
        }
        out.used += 1;
        if wanted.solid_fraction {
            out.phi_s.push(solid_fraction(frame, slab));
            out.phi_gap.push(solid_fraction(frame, Slab::gap(frame)));
            let grid = column_grid(frame.lx_m, frame.ly_m, d);
            out.phi_s_columns
                .push(column_solid_fractions(frame, slab, grid));
            out.phi_gap_columns
                .push(column_solid_fractions(frame, Slab::gap(frame), grid));
        }
        let need_profile = wanted.temperature || wanted.bulk_stress;
        let profile = need_profile.then(|| velocity_profile(frame, n_bins));
        if let (true, Some(p)) = (wanted.temperature, &profile) {
            out.t_g.push(granular_temperature(frame, p, slab));
            out.gamma_bulk.push(bulk_shear_rate(frame, p, slab));
        }
        let s = &frame.spheres;
        for i in (0..s.len()).filter(|&i| s.kind[i] == KIND_MOBILE) {
            out.mobile_mass_sum += sphere_mass_kg(s.radius_m[i], meta.density_kg_m3);
            out.mobile_count += 1;
        }
        if frame.has_contacts() {
            if wanted.contacts {
                let st = network_stats(frame, slab, settings.non_rattler_min_contacts)?;
                out.z_c.push(st.z_c);
                out.phi_nr.push(st.phi_nr);
                out.rattlers.push(st.rattler_fraction);
            }
            if wanted.bulk_stress {
                let st = bulk_stress(frame, slab, profile.as_ref(), meta.density_kg_m3)?;
                out.bulk_tau.push(st.shear_stress_pa());
                out.bulk_sigma.push(st.normal_stress_pa());
            }
            if wanted.histograms {
                let index = s.tag_index();
                let c = &frame.contacts;
                for k in 0..c.len() {
                    let (ri, rj) = (index.row(c.tag_i[k])?, index.row(c.tag_j[k])?);
                    let (a_i, a_j) = (s.radius_m[ri], s.radius_m[rj]);
                    // Contact point on the branch vector, split by the radii.
                    let z_contact = s.pos_m[ri][2] - c.branch_m[k][2] * a_i / (a_i + a_j);
                    if !slab.contains(z_contact) {
                        continue;
                    }
                    let ft = c.f_t_n[k];
                    let ft_mag = (ft[0] * ft[0] + ft[1] * ft[1] + ft[2] * ft[2]).sqrt();
                    let fnn = c.f_n_n[k];
                    out.forces[0].push((fnn * fnn + ft_mag * ft_mag).sqrt());
                    out.forces[1].push(fnn);
                    out.forces[2].push(ft_mag);
                }
            }
        }
        if let (true, Some(p)) = (wanted.temperature, profile) {
            out.profiles.push(p);
        }
    }
    Ok(out)
}

fn force_histograms(
    forces: &[Vec<f64>; 3],
    mean_weight_n: f64,
    settings: &ObserveSettings,
) -> Result<(Vec<ForceHistogram>, f64), AnalysisError> {
    let mut out = Vec::new();
    let mut tail = f64::NAN;
    let quantities = [
        ForceQuantity::Total,
        ForceQuantity::Normal,
        ForceQuantity::Tangential,
    ];
    for (values, quantity) in forces.iter().zip(quantities) {
        let m = mean(values);
        for (unit, unit_n) in [(ForceUnit::Mean, m), (ForceUnit::MeanWeight, mean_weight_n)] {
            if !(unit_n.is_finite() && unit_n > 0.0) {
                continue; // e.g. all tangential forces zero at μ_p = 0
            }
            let x: Vec<f64> = values.iter().map(|v| v / unit_n).collect();
            let lin = histogram(
                &x,
                settings.histogram_bins_linear,
                Binning::Linear,
                quantity,
                unit,
                unit_n,
            )?;
            if quantity == ForceQuantity::Total && unit == ForceUnit::Mean {
                tail = tail_rate(&lin, settings.tail_from_mean);
            }
            out.push(lin);
            match histogram(
                &x,
                settings.histogram_bins_log,
                Binning::Logarithmic,
                quantity,
                unit,
                unit_n,
            ) {
                Ok(h) => out.push(h),
                Err(AnalysisError::TooFewSamples { .. }) => {}
                Err(e) => return Err(e),
            }
        }
    }
    Ok((out, tail))
}

/// Derives one case's steady-state observables (module docs).
pub fn observe_case(
    series: &WallSeries,
    frames: &[SnapshotFrame],
    meta: &CaseMeta,
    settings: &ObserveSettings,
) -> Result<CaseObservation, AnalysisError> {
    check_meta(meta)?;
    settings.validate()?;
    series.validate()?;
    let min_blocks = settings.min_blocks;
    let walls = wall_stresses(series, meta.lx_m, meta.ly_m)?;
    let steady = steady_state(
        &[&walls.tau_pa, &walls.sigma_n_pa, &series.height_m],
        &series.strain,
        settings.onset_strain_override,
    )?;
    let from = steady.onset_index;
    let n_steady = series.len() - from;
    if n_steady < min_blocks {
        return Err(AnalysisError::TooFewSamples {
            have: n_steady,
            need: min_blocks,
        });
    }
    let tau = &walls.tau_pa[from..];
    let sigma = &walls.sigma_n_pa[from..];
    let height = &series.height_m[from..];
    let gamma: Vec<f64> = height.iter().map(|h| meta.wall_speed_m_s / h).collect();

    let tau_b = block_average(tau, min_blocks)?;
    let sigma_b = block_average(sigma, min_blocks)?;
    let height_b = block_average(height, min_blocks)?;
    let mut untrusted_reasons = Vec::new();
    if steady.at_search_limit {
        untrusted_reasons
            .push("steady-state onset at the detector's search limit (half the run)".to_string());
    }
    let diagnostics = vec![
        SeriesDiagnostics {
            name: "tau",
            blocks: tau_b,
        },
        SeriesDiagnostics {
            name: "sigma_n",
            blocks: sigma_b,
        },
        SeriesDiagnostics {
            name: "height",
            blocks: height_b,
        },
    ];
    for d in &diagnostics {
        if !d.blocks.plateau_found {
            untrusted_reasons.push(format!(
                "{}: blocked standard error reached no plateau",
                d.name
            ));
        }
        if d.blocks.drifting(settings.drift_threshold) {
            untrusted_reasons.push(format!(
                "{}: block means drift (t = {:.2}, threshold {})",
                d.name, d.blocks.drift_t, settings.drift_threshold
            ));
        }
    }

    let gamma_b = block_average(&gamma, min_blocks)?;
    let mu_b = ratio_of_means(tau, sigma, min_blocks)?;
    let eta_b = ratio_of_means(tau, &gamma, min_blocks)?;
    // I = γ̄ d̄ √(ρ/σ̄): δI/I = δγ/γ̄ − δσ/(2σ̄).
    let rho = meta.density_kg_m3;
    let d = meta.mean_diameter_m;
    let (g_mean, s_mean) = (gamma_b.mean, sigma_b.mean);
    let i_value = g_mean * d * (rho / s_mean).sqrt();
    let i_residual: Vec<f64> = gamma
        .iter()
        .zip(sigma)
        .map(|(g, s)| i_value * ((g - g_mean) / g_mean - 0.5 * (s - s_mean) / s_mean))
        .collect();
    let i_b = delta_method(i_value, &i_residual, min_blocks)?;
    let i_est = i_b.estimate();
    let m_factor = frictional_number(1.0, settings.mu_fl, settings.beta, meta.mu_p);

    // Snapshot observables over the steady snapshots.
    let wanted = settings.wanted;
    let steady_frames: Vec<&SnapshotFrame> = if wanted.needs_particles() {
        frames
            .iter()
            .filter(|f| f.strain >= steady.onset_strain && f.has_spheres())
            .collect()
    } else {
        Vec::new()
    };
    let snaps = collect_snapshots(&steady_frames, meta, settings)?;
    let sb = settings.min_snapshot_blocks;
    let t_g = snapshot_estimate(&snaps.t_g, sb);
    let sigma_est = sigma_b.estimate();
    let theta = if t_g.mean.is_finite() {
        combine_independent(rho * t_g.mean / s_mean, &[t_g, sigma_est])
    } else {
        nan_estimate()
    };
    let gamma_bulk = snapshot_estimate(&snaps.gamma_bulk, sb);
    let i_bulk = if gamma_bulk.mean.is_finite() {
        let value = gamma_bulk.mean * d * (rho / s_mean).sqrt();
        let rel_g = gamma_bulk.se / gamma_bulk.mean;
        let rel_s = 0.5 * sigma_est.se / s_mean;
        Estimate {
            mean: value,
            se: value.abs() * (rel_g * rel_g + rel_s * rel_s).sqrt(),
            n_eff: gamma_bulk.n_eff,
        }
    } else {
        nan_estimate()
    };
    let (bulk_tau, bulk_sigma) = if !snaps.bulk_tau.is_empty() {
        (
            snapshot_estimate(&snaps.bulk_tau, sb),
            snapshot_estimate(&snaps.bulk_sigma, sb),
        )
    } else if let (true, Some(bulk)) = (wanted.bulk_stress, &series.bulk_stress_pa) {
        let b = &bulk[from..];
        let t: Vec<f64> = b.iter().map(|s| -0.5 * (s[2] + s[6])).collect();
        let z: Vec<f64> = b.iter().map(|s| s[8]).collect();
        (
            block_average(&t, min_blocks)?.estimate(),
            block_average(&z, min_blocks)?.estimate(),
        )
    } else {
        (nan_estimate(), nan_estimate())
    };
    let (histograms, force_tail_rate) = if wanted.histograms && !snaps.forces[0].is_empty() {
        let mean_mass = snaps.mobile_mass_sum / snaps.mobile_count.max(1) as f64;
        force_histograms(&snaps.forces, mean_mass * GRAVITY_M_S2, settings)?
    } else {
        (Vec::new(), f64::NAN)
    };
    let profile = (!snaps.profiles.is_empty()).then(|| mean_profile(&snaps.profiles));

    let row = ObservedCase {
        case_id: meta.case_id.clone(),
        mu_p: meta.mu_p,
        sigma_n_target_pa: meta.sigma_n_target_pa,
        wall_speed_m_s: meta.wall_speed_m_s,
        mean_diameter_m: d,
        onset_strain: steady.onset_strain,
        trusted: untrusted_reasons.is_empty(),
        // What the run's protocol says (start, discarded strain, stop) is the caller's to
        // fill in; these are the values of a fixed-strain run from a packing.
        start_from: "packing".into(),
        strain_sampled: f64::NAN,
        stop_reason: crate::stopping::StopReason::FixedStrain.name().into(),
        sigma_n_pa: sigma_est,
        sigma_n_top_pa: block_average(&walls.sigma_n_top_pa[from..], min_blocks)?.estimate(),
        sigma_n_bottom_pa: block_average(&walls.sigma_n_bottom_pa[from..], min_blocks)?.estimate(),
        tau_pa: tau_b.estimate(),
        tau_top_pa: block_average(&walls.tau_top_pa[from..], min_blocks)?.estimate(),
        tau_bottom_pa: block_average(&walls.tau_bottom_pa[from..], min_blocks)?.estimate(),
        mu_eff: mu_b.estimate(),
        shear_rate_per_s: gamma_b.estimate(),
        inertial_number: i_est,
        inertial_number_bulk: i_bulk,
        bulk_shear_rate_per_s: gamma_bulk,
        frictional_number: scaled(i_est, m_factor),
        phi_s: solid_fraction_estimate(&snaps.phi_s, &snaps.phi_s_columns, sb),
        phi_gap: solid_fraction_estimate(&snaps.phi_gap, &snaps.phi_gap_columns, sb),
        eta_eff_pa_s: eta_b.estimate(),
        granular_temperature_m2_s2: t_g,
        theta,
        z_c: snapshot_estimate(&snaps.z_c, sb),
        phi_nr: snapshot_estimate(&snaps.phi_nr, sb),
        rattler_fraction: snapshot_estimate(&snaps.rattlers, sb),
        bulk_tau_pa: bulk_tau,
        bulk_sigma_n_pa: bulk_sigma,
        force_tail_rate,
        regime: flow_regime(i_est.mean, meta.mu_p, &settings.regime),
    };
    Ok(CaseObservation {
        row,
        steady,
        steady_samples: n_steady,
        steady_snapshots: snaps.used,
        diagnostics,
        untrusted_reasons,
        histograms,
        profile,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::records::{ContactColumns, SphereColumns};

    use crate::testing::{case_meta as meta, synthetic_walls};

    /// σ_n = 100 Pa and τ = 40 Pa (μ_eff = 0.4) after a transient over strain [0, 1] in which
    /// τ overshoots; H = 20 mm; white noise of 5 % on the forces.
    fn series(n: usize, seed: u64) -> WallSeries {
        synthetic_walls(n, 6.0, |e| 1.0 + 2.0 * (1.0 - e).max(0.0), |_| 1.0, seed)
    }

    #[test]
    fn wall_observables_of_a_synthetic_run() {
        let s = series(6000, 1);
        let obs = observe_case(&s, &[], &meta(), &ObserveSettings::default()).unwrap();
        let row = &obs.row;
        assert!(
            obs.untrusted_reasons.is_empty(),
            "{:?}",
            obs.untrusted_reasons
        );
        assert!(row.trusted);
        assert!(
            (0.75..=1.3).contains(&row.onset_strain),
            "onset {}",
            row.onset_strain
        );
        // 5000 samples of 5 % noise: se(σ_n) ≈ 100·0.05/√2/√5000 ≈ 0.05 Pa.
        assert!((row.sigma_n_pa.mean - 100.0).abs() < 4.0 * row.sigma_n_pa.se);
        assert!(
            row.sigma_n_pa.se > 0.02 && row.sigma_n_pa.se < 0.1,
            "se {}",
            row.sigma_n_pa.se
        );
        assert!(
            (row.mu_eff.mean - 0.4).abs() < 0.005,
            "mu_eff {}",
            row.mu_eff.mean
        );
        assert!((row.shear_rate_per_s.mean - 2.0).abs() < 1e-3);
        let i_expected = 2.0 * 2e-3 / (100.0f64 / 2650.0).sqrt();
        assert!((row.inertial_number.mean / i_expected - 1.0).abs() < 0.01);
        assert!((row.eta_eff_pa_s.mean - 20.0).abs() < 0.3);
        assert!(
            (row.frictional_number.mean - row.inertial_number.mean / 1.5f64.sqrt()).abs() < 1e-12
        );
        // No snapshots: snapshot estimates are NaN, not an error.
        assert!(row.phi_s.mean.is_nan() && row.phi_s.se.is_nan());
        assert!(row.theta.mean.is_nan() && row.z_c.mean.is_nan());
        assert!(obs.histograms.is_empty() && obs.profile.is_none());
        // I ≈ 0.021, μ_p = 0.4: between the boundaries (0.14 and 1.4).
        assert_eq!(row.regime, Some(crate::case::FlowRegime::FrictionalSliding));
    }

    #[test]
    fn reported_errors_match_the_scatter_over_replicas() {
        // 40 replicas of the same synthetic run: the spread of the means must agree with the
        // reported standard errors (the sd of a 40-sample sd is ≈ 11 %, bounds are ±2.5σ).
        let settings = ObserveSettings::default();
        let (mut mu, mut mu_se, mut i, mut i_se) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        for seed in 0..40 {
            let obs = observe_case(&series(4000, 100 + seed), &[], &meta(), &settings).unwrap();
            mu.push(obs.row.mu_eff.mean);
            mu_se.push(obs.row.mu_eff.se);
            i.push(obs.row.inertial_number.mean);
            i_se.push(obs.row.inertial_number.se);
        }
        for (name, m, se) in [("mu_eff", &mu, &mu_se), ("I", &i, &i_se)] {
            let ratio = crate::blocks::sample_variance(m).sqrt() / mean(se);
            assert!(
                (0.72..=1.28).contains(&ratio),
                "{name}: scatter/se = {ratio}"
            );
        }
    }

    #[test]
    fn transient_only_run_is_not_trusted() {
        // The ramp never ends: onset at the search limit and/or drifting block means.
        let mut s = series(3000, 2);
        for k in 0..s.len() {
            let f = 1.0 + 3.0 * k as f64 / s.len() as f64;
            s.top_force_x_n[k] *= f;
            s.bottom_force_x_n[k] *= f;
        }
        let obs = observe_case(&s, &[], &meta(), &ObserveSettings::default()).unwrap();
        assert!(!obs.row.trusted);
        assert!(!obs.untrusted_reasons.is_empty());
    }

    #[test]
    fn bad_settings_are_typed_errors() {
        let s = series(600, 6);
        let settings = ObserveSettings {
            profile_bin_diameters: 0.0,
            ..ObserveSettings::default()
        };
        assert!(matches!(
            observe_case(&s, &[], &meta(), &settings),
            Err(AnalysisError::InvalidInput {
                name: "profile_bin_diameters",
                ..
            })
        ));
        // A wall band wider than half the gap leaves no bulk slab.
        let settings = ObserveSettings {
            wall_band_diameters: 6.0,
            ..ObserveSettings::default()
        };
        let frames = vec![lattice_frame(3.0)];
        let err = observe_case(&s, &frames, &meta(), &settings).unwrap_err();
        assert!(err.to_string().contains("wall_band_diameters"), "{err}");
    }

    #[test]
    fn too_short_run_is_a_typed_error() {
        let s = series(10, 3);
        assert!(matches!(
            observe_case(&s, &[], &meta(), &ObserveSettings::default()),
            Err(AnalysisError::TooFewSamples { .. })
        ));
    }

    /// A simple-cubic packing of touching spheres (radius 1 mm, spacing 2 mm) filling the gap,
    /// every neighbour pair in contact with f_n = 1 N, moving with a linear profile.
    fn lattice_frame(strain: f64) -> SnapshotFrame {
        let (nx, ny, nz) = (25usize, 10usize, 10usize);
        let r = 1e-3;
        let a = 2.0 * r;
        let mut s = SphereColumns::default();
        let tag = |i: usize, j: usize, k: usize| (k * ny * nx + j * nx + i) as u32;
        for k in 0..nz {
            for j in 0..ny {
                for i in 0..nx {
                    s.tag.push(tag(i, j, k));
                    s.kind.push(KIND_MOBILE);
                    s.radius_m.push(r);
                    let z = (k as f64 + 0.5) * a;
                    s.pos_m
                        .push([(i as f64 + 0.5) * a, (j as f64 + 0.5) * a, z]);
                    s.vel_m_s.push([2.0 * (z - 0.01), 0.0, 0.0]);
                    s.omega_rad_s.push([0.0; 3]);
                }
            }
        }
        let mut c = ContactColumns::default();
        for k in 0..nz {
            for j in 0..ny {
                for i in 0..nx {
                    let mut push = |other: u32, l: [f64; 3]| {
                        c.tag_i.push(tag(i, j, k));
                        c.tag_j.push(other);
                        c.f_n_n.push(1.0);
                        c.f_t_n.push([0.0; 3]);
                        c.delta_m.push(0.0);
                        c.branch_m.push(l);
                    };
                    push(tag((i + 1) % nx, j, k), [-a, 0.0, 0.0]);
                    push(tag(i, (j + 1) % ny, k), [0.0, -a, 0.0]);
                    if k + 1 < nz {
                        push(tag(i, j, k + 1), [0.0, 0.0, -a]);
                    }
                }
            }
        }
        SnapshotFrame {
            time_s: strain * 0.5,
            strain,
            lx_m: nx as f64 * a,
            ly_m: ny as f64 * a,
            z_bottom_m: 0.0,
            z_top_m: nz as f64 * a,
            wall_speed_m_s: 0.04,
            spheres: s,
            contacts: c,
        }
    }

    #[test]
    fn snapshot_observables_of_a_lattice() {
        let s = series(6000, 4);
        let frames: Vec<SnapshotFrame> = (0..8)
            .map(|k| lattice_frame(2.0 + 0.5 * k as f64))
            .collect();
        let obs = observe_case(&s, &frames, &meta(), &ObserveSettings::default()).unwrap();
        let row = &obs.row;
        assert_eq!(obs.steady_snapshots, 8);
        // Bulk slab 4..16 mm cuts whole periods of the lattice: φ_s = π/6 exactly.
        assert!((row.phi_s.mean - std::f64::consts::PI / 6.0).abs() < 1e-12);
        assert!((row.phi_gap.mean - std::f64::consts::PI / 6.0).abs() < 1e-12);
        // Every sphere in the bulk has 6 contacts, so no rattlers and φ_NR = φ_s.
        assert!((row.z_c.mean - 6.0).abs() < 1e-12);
        assert!(row.rattler_fraction.mean.abs() < 1e-15);
        assert!((row.phi_nr.mean - row.phi_s.mean).abs() < 1e-12);
        // Linear profile without noise: T_g = 0, bulk shear rate 2 /s.
        assert!(row.granular_temperature_m2_s2.mean.abs() < 1e-20);
        assert!((row.bulk_shear_rate_per_s.mean - 2.0).abs() < 1e-9);
        // Contact stress: σ_zz = N_z-bonds-in-slab · 1 N · 2 mm / V; each column has one
        // z-bond per 2 mm of height, so σ_zz = 1 N / (2 mm)² = 2.5e5 Pa.
        assert!(
            (row.bulk_sigma_n_pa.mean / 2.5e5 - 1.0).abs() < 1e-12,
            "{}",
            row.bulk_sigma_n_pa.mean
        );
        assert!(row.bulk_tau_pa.mean.abs() < 1e-6);
        // Histograms: 3 quantities × 2 units × 2 binnings, except |f_t| (all zero: no mean
        // unit, no positive value for log bins; only its linear histogram by ⟨m_p⟩g): 9.
        assert_eq!(obs.histograms.len(), 9);
        for h in &obs.histograms {
            assert!((h.integral() - 1.0).abs() < 1e-12);
        }
        let profile = obs.profile.as_ref().unwrap();
        assert_eq!(profile.len(), 10);
    }

    #[test]
    fn unwanted_observables_are_not_computed() {
        let s = series(6000, 5);
        let frames = vec![lattice_frame(3.0)];
        let settings = ObserveSettings {
            wanted: Wanted {
                solid_fraction: true,
                temperature: false,
                contacts: false,
                bulk_stress: false,
                histograms: false,
            },
            ..ObserveSettings::default()
        };
        let obs = observe_case(&s, &frames, &meta(), &settings).unwrap();
        assert!((obs.row.phi_s.mean - std::f64::consts::PI / 6.0).abs() < 1e-12);
        assert!(obs.row.phi_s.se.is_nan()); // one snapshot: no error bar
        assert!(obs.row.z_c.mean.is_nan() && obs.row.theta.mean.is_nan());
        assert!(obs.histograms.is_empty() && obs.profile.is_none());
    }
}
