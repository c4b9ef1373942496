//! The report stage: the fit entry, every observe entry, every shear entry and every packing
//! → figures 1–10 and the report (`crate::report::write_report`), written into the report's
//! cache entry. [`export`] then copies that entry to `results/<campaign>/report/` (plus the
//! campaign's `observed.parquet` and `fits.parquet` to `results/<campaign>/`).
//!
//! Choices: Fig. 1(a) is a side view of the last snapshot of the first case that has one
//! (spheres whose centre lies within d̄ of the cell's mid-plane in y); Fig. 1(b) is τ(t) of
//! the case whose nominal shear rate is closest (in log) to the paper's 0.56 s⁻¹. Force PDFs
//! use the logarithmic bins when the observe stage made them, else the linear ones. The
//! fidelity block's CPU time is the sum of the pack and shear CPU times in the entries'
//! `meta.toml` (wall time × engine threads): the one measured, not reproducible, number, so it goes into this entry's
//! `meta.toml` summary (`total_cpu_s`) and [`export`] writes it to `report/timings.toml`,
//! which the report names; every other exported file is the same bytes on every run.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use granrheo_analysis::case::ObservedCase;
use granrheo_analysis::histogram::{Binning, ForceHistogram, ForceQuantity, ForceUnit};
use granrheo_analysis::observables::wall_stresses;

use super::fit::{fits_from_table, FITS_FILE, OBSERVED_FILE};
use super::observe::{
    histograms_from_table, observed_from_table, profile_from_table, HISTOGRAMS_FILE, PROFILE_FILE,
};
use super::pack::{packing_from_table, PACKING_FILE};
use super::shear::{snapshot_frames, wall_series, FrameParts, TIMESERIES_FILE};
use crate::cache::exported::{self, ExportProblem};
use crate::cache::Entry;
use crate::dag::RunContext;
use crate::error::{BoxedSource, Error, Result};
use crate::figures::{
    CaseHistograms, CaseProfile, FigureInputs, Pdf, ShearStressSeries, SideView, SideViewSphere,
};
use crate::manifest::Campaign;
use crate::report::{write_report, Fidelity, ReportInputs, INDEX_FILE};

/// The paper's Fig. 1(b) shear rate, 1/s.
const FIG1B_SHEAR_RATE_PER_S: f64 = 0.56;

fn pdf(hists: &[ForceHistogram], quantity: ForceQuantity, unit: ForceUnit) -> Pdf {
    let pick = |binning: Binning| {
        hists
            .iter()
            .find(|h| h.quantity == quantity && h.unit == unit && h.binning == binning)
    };
    match pick(Binning::Logarithmic).or_else(|| pick(Binning::Linear)) {
        Some(h) => Pdf {
            centres: h.centres(),
            densities: h.density.clone(),
        },
        None => Pdf::default(),
    }
}

fn by_stage<'a>(upstream: &'a [Entry], stage: &str) -> Vec<&'a Entry> {
    upstream.iter().filter(|e| e.meta.stage == stage).collect()
}

fn side_view(
    campaign: &Campaign,
    rows: &[ObservedCase],
    shear: &[&Entry],
) -> Result<Option<SideView>> {
    for (row, entry) in rows.iter().zip(shear) {
        let frames = snapshot_frames(
            entry,
            FrameParts {
                spheres: true,
                contacts: false,
            },
        )?;
        let Some(frame) = frames.iter().rev().find(|f| !f.spheres.is_empty()) else {
            continue;
        };
        let d = row.mean_diameter_m;
        let mid = 0.5 * frame.ly_m;
        let s = &frame.spheres;
        let spheres = (0..s.len())
            .filter(|&i| (s.pos_m[i][1] - mid).abs() < d)
            .map(|i| SideViewSphere {
                x_m: s.pos_m[i][0],
                z_m: s.pos_m[i][2],
                radius_m: s.radius_m[i],
                velocity_x_m_s: s.vel_m_s[i][0],
                wall: s.kind[i] != granrheo_analysis::records::KIND_MOBILE,
            })
            .collect();
        let _ = campaign;
        return Ok(Some(SideView {
            case_id: row.case_id.clone(),
            mu_p: row.mu_p,
            wall_speed_m_s: row.wall_speed_m_s,
            lx_m: frame.lx_m,
            spheres,
        }));
    }
    Ok(None)
}

fn tau_series(rows: &[ObservedCase], shear: &[&Entry]) -> Result<Option<ShearStressSeries>> {
    let target = FIG1B_SHEAR_RATE_PER_S.ln();
    let best = rows
        .iter()
        .enumerate()
        .filter(|(_, r)| r.shear_rate_per_s.mean > 0.0)
        .min_by(|(_, a), (_, b)| {
            let da = (a.shear_rate_per_s.mean.ln() - target).abs();
            let db = (b.shear_rate_per_s.mean.ln() - target).abs();
            da.total_cmp(&db)
        });
    let Some((i, row)) = best else {
        return Ok(None);
    };
    let t = shear[i].read_table(TIMESERIES_FILE)?;
    let series = wall_series(&t)?;
    let walls = wall_stresses(&series, t.meta_f64("lx_m")?, t.meta_f64("ly_m")?).map_err(|e| {
        Error::Stage {
            stage: "report".into(),
            label: row.case_id.clone(),
            key: String::new(),
            source: Box::new(e),
        }
    })?;
    let onset_time_s = series
        .strain
        .iter()
        .position(|&s| s >= row.onset_strain)
        .map(|k| series.time_s[k]);
    Ok(Some(ShearStressSeries {
        case_id: row.case_id.clone(),
        mu_p: row.mu_p,
        shear_rate_per_s: row.shear_rate_per_s.mean,
        time_s: series.time_s,
        tau_pa: walls.tau_pa,
        onset_time_s,
    }))
}

/// The fidelity note naming the wall layer and its measured systematic.
fn wall_layer_note(layer: &granrheo_sim::spec::WallLayer) -> String {
    let what = if *layer == granrheo_sim::spec::WallLayer::NO_PASSABLE_HOLES {
        "no_passable_holes (random sequential adsorption, then every hole a d_min sphere could pass filled; sizes from the distribution)".to_string()
    } else {
        format!(
            "{} adsorption attempts per disk, holes filled down to {} d_min, sizes {}",
            layer.rsa_attempts_per_disk,
            layer.hole_fill_fraction,
            if layer.monodisperse {
                "all d̄"
            } else {
                "from the distribution"
            }
        )
    };
    format!("wall layer: {what}. {WALL_LAYER_SYSTEMATIC}")
}

/// What the wall layer is worth, measured (docs/measurements.md §17): a systematic of every
/// number the report gives.
pub const WALL_LAYER_SYSTEMATIC: &str = "Systematic, measured (docs/measurements.md §17; μ_p = 1e-3 and 0.4, I = 0.03 and 0.3): the denser, smoother `dense` layer (1.17× the glued spheres, holes filled down to 0.85 d_min), in the standard 21 d̄ cell (κ = 1e4, one packing), lowers μ_eff at a given nominal I by 2.0–2.8 % (2.9–4.3 σ); the bulk shears 2–17 % slower (slip at the wall) and its own stress ratio drops too. It raises φ_s by ≤ 0.4 % and Z_c by 0.5–2.6 %, and lowers Θ by 5–15 %. In a ≈ 7 d̄ cell (κ = 2e3, two packings): μ_eff −2–5 %, φ_s +0.2–1.6 %, Z_c up to +3 %, Θ −2–12 %.";

fn fidelity(campaign: &Campaign, packs: &[&Entry]) -> Result<Fidelity> {
    let first = &campaign.cases[0];
    let kappa = campaign
        .cases
        .iter()
        .map(|c| c.kappa)
        .fold(f64::INFINITY, f64::min);
    let mut n_wall = 0;
    let mut heights = Vec::new();
    for p in packs {
        let packing = packing_from_table(&p.read_table(PACKING_FILE)?)?;
        n_wall = packing
            .spheres
            .iter()
            .filter(|s| s.kind != granrheo_sim::record::SphereKind::Mobile)
            .count();
        heights.push(packing.z_top_m - packing.z_bottom_m);
    }
    let contact = first.pack.contact;
    let restitution = granrheo_sim::measure_restitution(
        &contact,
        first.mean_diameter_m(),
        first.pack.numerics.dt_fraction,
    );
    let mut targets: Vec<f64> = campaign
        .cases
        .iter()
        .filter_map(|c| match c.target {
            crate::manifest::ShearTarget::InertialNumber(i) => Some(i),
            crate::manifest::ShearTarget::WallSpeed { .. } => None,
        })
        .collect();
    targets.sort_by(f64::total_cmp);
    targets.dedup();
    let inertial_numbers = match (targets.first(), targets.last()) {
        (Some(&lo), Some(&hi)) => Some((lo, hi, targets.len())),
        _ => None,
    };
    let mut notes = vec![format!("normal force floor: {:?}", contact.normal_floor)];
    notes.push(format!("dissipation: {:?}", contact.dissipation));
    notes.push(wall_layer_note(&first.pack.wall.layer));
    if let Some(head) = campaign
        .cases
        .iter()
        .find(|c| c.start == crate::manifest::CaseStart::Packing && c.protocol.final_state)
    {
        let chained = campaign
            .cases
            .iter()
            .find(|c| c.start != crate::manifest::CaseStart::Packing);
        notes.push(format!(
            "chained: the state points of each μ_p on each packing run as one chain, each case from the previous one's final state; a chain's first case discards {} strain, the others {} (observed.parquet: start_from)",
            head.protocol.strain_discard,
            chained.map_or(head.protocol.strain_discard, |c| c.protocol.strain_discard)
        ));
    }
    if let Some(a) = first.protocol.adaptive {
        notes.push(format!(
            "adaptive sampling: a case stops at the first check (every {} strain) where its wall series are stationary and se(μ_eff)/μ_eff ≤ {}; the sampled strain above is the cap (observed.parquet: strain_sampled, stop_reason)",
            a.check_every_strain, a.target_mu_rel_se
        ));
    }
    Ok(Fidelity {
        manifest: campaign.name.clone(),
        kappa,
        n_mobile: first.pack.cell.n_mobile,
        n_wall,
        box_x_m: first.pack.cell.lx_m,
        box_y_m: first.pack.cell.ly_m,
        cell_height_m: if heights.is_empty() {
            None
        } else {
            Some(heights.iter().sum::<f64>() / heights.len() as f64)
        },
        mean_diameter_m: first.mean_diameter_m(),
        dt_fraction: first.pack.numerics.dt_fraction,
        dt_reference: "Rayleigh time of a d_min sphere".into(),
        inertial_numbers,
        strain_discarded: first.protocol.strain_discard,
        strain_sampled: campaign.cases.iter().fold(
            (f64::INFINITY, f64::NEG_INFINITY),
            |(lo, hi), c| {
                (
                    lo.min(c.protocol.strain_sample),
                    hi.max(c.protocol.strain_sample),
                )
            },
        ),
        restitution_measured: if restitution.is_finite() {
            Some(restitution)
        } else {
            None
        },
        n_cases: campaign.cases.len(),
        total_cpu_s: None,
        notes,
    })
}

/// Computes the report node.
pub fn run(
    campaign: &Campaign,
    ctx: &RunContext<'_>,
) -> Result<BTreeMap<String, String>, BoxedSource> {
    let fit = by_stage(ctx.upstream, "fit");
    let fit = fit.first().ok_or("report: no fit entry upstream")?;
    let observe = by_stage(ctx.upstream, "observe");
    let shear = by_stage(ctx.upstream, "shear");
    let packs = by_stage(ctx.upstream, "pack");
    let fits = fits_from_table(&fit.read_table(FITS_FILE)?)?;
    let rows = observed_from_table(&fit.read_table(OBSERVED_FILE)?)?;
    let mut histograms = Vec::new();
    let mut profiles = Vec::new();
    for (row, e) in rows.iter().zip(&observe) {
        if e.has(HISTOGRAMS_FILE) {
            let h = histograms_from_table(&e.read_table(HISTOGRAMS_FILE)?)?;
            histograms.push(CaseHistograms {
                case_id: row.case_id.clone(),
                mu_p: row.mu_p,
                sigma_n_pa: row.sigma_n_target_pa,
                shear_rate_per_s: row.shear_rate_per_s.mean,
                total_by_mean: pdf(&h, ForceQuantity::Total, ForceUnit::Mean),
                normal_by_mean: pdf(&h, ForceQuantity::Normal, ForceUnit::Mean),
                tangential_by_mean: pdf(&h, ForceQuantity::Tangential, ForceUnit::Mean),
                total_by_weight: pdf(&h, ForceQuantity::Total, ForceUnit::MeanWeight),
                normal_by_weight: pdf(&h, ForceQuantity::Normal, ForceUnit::MeanWeight),
                tangential_by_weight: pdf(&h, ForceQuantity::Tangential, ForceUnit::MeanWeight),
            });
        }
        if e.has(PROFILE_FILE) {
            let p = profile_from_table(&e.read_table(PROFILE_FILE)?)?;
            profiles.push(CaseProfile {
                case_id: row.case_id.clone(),
                mu_p: row.mu_p,
                wall_speed_m_s: row.wall_speed_m_s,
                z_m: p.height_m,
                u_x_m_s: p.velocity_m_s.iter().map(|v| v[0]).collect(),
            });
        }
    }
    let side = side_view(campaign, &rows, &shear)?;
    let tau = tau_series(&rows, &shear)?;
    let fid = fidelity(campaign, &packs)?;
    let inputs = ReportInputs {
        campaign: &campaign.name,
        figures: FigureInputs {
            rows: &rows,
            fits: &fits,
            histograms: &histograms,
            profiles: &profiles,
            side_view: side.as_ref(),
            tau_series: tau.as_ref(),
        },
        fidelity: &fid,
    };
    let summary = write_report(ctx.out.dir(), &inputs)
        .map_err(|e| Error::io(ctx.out.dir(), "write report", e))?;
    let cpu_s: f64 = packs.iter().chain(&shear).map(|e| e.meta.cpu_s()).sum();
    let mut s = BTreeMap::new();
    s.insert("figures".into(), summary.figures.len().to_string());
    s.insert(CPU_SUMMARY_KEY.into(), format!("{cpu_s:.3}"));
    Ok(s)
}

/// The report entry's `meta.toml` summary key holding the measured CPU time, s.
const CPU_SUMMARY_KEY: &str = "total_cpu_s";

fn copy_dir_files(from: &Path, to: &Path) -> Result<()> {
    std::fs::create_dir_all(to).map_err(|e| Error::io(to, "create directory", e))?;
    for name in crate::cache::store::sorted_dir_names(from)? {
        if name == crate::cache::meta::META_FILE {
            continue;
        }
        let (src, dst) = (from.join(&name), to.join(&name));
        std::fs::copy(&src, &dst).map_err(|e| Error::io(&dst, "copy", e))?;
    }
    Ok(())
}

/// What [`export`] did.
#[derive(Debug)]
pub struct Exported {
    /// Path of the exported `index.html`.
    pub index_html: PathBuf,
    /// Exported files that no longer matched their recorded checksum (or were missing) and
    /// were rewritten from the cache.
    pub restored: Vec<ExportProblem>,
}

/// The measured times beside the exported report (`report/timings.toml`).
pub const TIMINGS_FILE: &str = "timings.toml";

/// Name of the artifact index written beside the report.
pub const ARTIFACT_INDEX_FILE: &str = "artifacts.toml";

/// Copies the report entry to `<results>/<campaign>/report/` (replacing an older report as a
/// whole: written beside it, then renamed), the campaign tables and `artifact_index` beside it,
/// then the checksum record of all of them ([`crate::cache::exported`]). Files of an earlier
/// export that had been altered are reported in [`Exported::restored`].
pub fn export(
    results: &Path,
    campaign: &str,
    report: &Entry,
    fit: &Entry,
    artifact_index: &str,
) -> Result<Exported> {
    let base = results.join(campaign);
    std::fs::create_dir_all(&base).map_err(|e| Error::io(&base, "create directory", e))?;
    let restored = exported::check(&base)?.unwrap_or_default();
    remove_dead_staging(&base);
    let staging = base.join(format!("{STAGING_PREFIX}{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&staging);
    copy_dir_files(&report.dir, &staging)?;
    let cpu_s = report
        .meta
        .summary
        .get(CPU_SUMMARY_KEY)
        .and_then(|v| v.parse::<f64>().ok());
    // The one measured number lives beside the report, so that every other exported file is
    // the same bytes on every run and at every thread count.
    let timings = format!(
        "# Measured times of this campaign's computation (they differ between runs and machines;\n\
         # nothing else in the export does). Not part of export.toml.\n\
         campaign = {campaign:?}\n\
         total_cpu_s = {}\n\
         total_cpu = {:?}\n",
        cpu_s.map_or("nan".into(), |s| format!("{s:.3}")),
        crate::report::format_cpu_time(cpu_s)
    );
    crate::cache::store::write_atomic(&staging.join(TIMINGS_FILE), timings.as_bytes())?;
    let dest = base.join("report");
    let old = base.join(format!("{OLD_PREFIX}{}", std::process::id()));
    // Another process exporting at the same moment may win any of these renames; it exports
    // the same entry, so a lost race is retried a few times and then accepted.
    let mut placed = false;
    for _ in 0..5 {
        if dest.exists() {
            match std::fs::rename(&dest, &old) {
                Ok(()) => {}
                Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
                Err(e) => return Err(Error::io(&dest, "move aside", e)),
            }
        }
        if std::fs::rename(&staging, &dest).is_ok() {
            placed = true;
            break;
        }
        let _ = std::fs::remove_dir_all(&old);
    }
    let _ = std::fs::remove_dir_all(&old);
    if !placed {
        if !dest.join(INDEX_FILE).is_file() {
            return Err(Error::io(
                &dest,
                "rename into place",
                std::io::Error::other("lost every retry"),
            ));
        }
        let _ = std::fs::remove_dir_all(&staging);
    }
    for name in [FITS_FILE, OBSERVED_FILE] {
        let src = fit.file(name);
        let bytes = std::fs::read(&src).map_err(|e| Error::io(&src, "read", e))?;
        crate::cache::store::write_atomic(&base.join(name), &bytes)?;
    }
    crate::cache::store::write_atomic(&base.join(ARTIFACT_INDEX_FILE), artifact_index.as_bytes())?;
    // The files this export placed (listed from the entry, not from `dest`, which another
    // process's export may be replacing at this moment).
    let mut files: Vec<String> = crate::cache::store::sorted_dir_names(&report.dir)?
        .into_iter()
        .filter(|n| n != crate::cache::meta::META_FILE)
        .map(|n| format!("report/{n}"))
        .collect();
    files.extend([FITS_FILE, OBSERVED_FILE, ARTIFACT_INDEX_FILE].map(String::from));
    exported::write_record(&base, campaign, &report.meta.key, &fit.meta.key, &files)?;
    Ok(Exported {
        index_html: dest.join(INDEX_FILE),
        restored,
    })
}

/// Prefix of an export's staging folder (`<prefix><pid>`).
pub const STAGING_PREFIX: &str = ".report-tmp-";
/// Prefix of the folder an export moves the previous report to (`<prefix><pid>`).
pub const OLD_PREFIX: &str = ".report-old-";

/// Leftover staging and old-report folders in a campaign folder whose process is gone (a
/// killed export, or one that ran out of disk).
pub fn dead_staging(base: &Path) -> Vec<PathBuf> {
    let names = crate::cache::store::sorted_dir_names(base).unwrap_or_default();
    names
        .into_iter()
        .filter(|name| {
            [STAGING_PREFIX, OLD_PREFIX].iter().any(|prefix| {
                name.strip_prefix(prefix)
                    .and_then(|pid| pid.parse::<u32>().ok())
                    .is_some_and(|pid| !crate::cache::lock::process_alive(pid))
            })
        })
        .map(|name| base.join(name))
        .collect()
}

fn remove_dead_staging(base: &Path) {
    for dir in dead_staging(base) {
        let _ = std::fs::remove_dir_all(dir);
    }
}

/// Files of the run-time-against-error comparison, written beside the exported report when
/// the campaign sweeps numerics (`crate::cost`; measured times, so not in export.toml).
pub const COST_FILES: [&str; 3] = ["cost_vs_error.md", "cost_vs_error.csv", "cost_vs_error.svg"];

/// Writes [`COST_FILES`] into `report_dir` when the campaign's cases come in more than one
/// numerics setting (κ, dt fraction) at the same state points; returns the Markdown's path.
/// `entries` are the DAG's entries in node order (every case's pack and shear computed).
pub fn export_cost_vs_error(
    campaign: &Campaign,
    dag: &crate::dag::Dag<super::Job>,
    entries: &[Option<Entry>],
    fit: &Entry,
    report_dir: &Path,
) -> Result<Option<PathBuf>> {
    use crate::cost::{cost_vs_error, csv, figure, markdown, CaseCost};
    use granrheo_analysis::fits::mu_p_label;
    let setting_of = |c: &crate::manifest::Case| (c.kappa, c.pack.numerics.dt_fraction);
    let mut settings: Vec<(f64, f64)> = campaign.cases.iter().map(setting_of).collect();
    settings.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
    settings.dedup();
    if settings.len() < 2 {
        return Ok(None);
    }
    let rows = observed_from_table(&fit.read_table(OBSERVED_FILE)?)?;
    let row_of: BTreeMap<&str, &ObservedCase> =
        rows.iter().map(|r| (r.case_id.as_str(), r)).collect();
    // A packing shared by several cases is charged to them in equal parts.
    let mut pack_users: BTreeMap<usize, usize> = BTreeMap::new();
    let shear_of = |c: usize| {
        dag.nodes
            .iter()
            .position(|n| n.job == super::Job::Shear { case: c })
    };
    for c in 0..campaign.cases.len() {
        if let Some(s) = shear_of(c) {
            *pack_users.entry(dag.nodes[s].deps[0]).or_default() += 1;
        }
    }
    let cpu = |i: usize| entries[i].as_ref().map_or(f64::NAN, |e| e.meta.cpu_s());
    let mut cases = Vec::new();
    for (c, case) in campaign.cases.iter().enumerate() {
        let (Some(s), Some(row)) = (shear_of(c), row_of.get(case.id.as_str())) else {
            continue;
        };
        let pack = dag.nodes[s].deps[0];
        let (kappa, dt) = setting_of(case);
        let e = |x: &granrheo_analysis::case::Estimate| (x.mean, x.se);
        cases.push(CaseCost {
            setting: format!("κ = {kappa:.0e}, dt = {dt} t_R"),
            point: format!(
                "{}_{:?}_s{}_r{}",
                mu_p_label(case.mu_p),
                case.target,
                case.pack.sigma_n_pa,
                case.replica
            ),
            cpu_s: cpu(s) + cpu(pack) / pack_users[&pack] as f64,
            values: [e(&row.mu_eff), e(&row.phi_s), e(&row.z_c), e(&row.theta)],
        });
    }
    let table = cost_vs_error(&cases);
    let md = report_dir.join(COST_FILES[0]);
    crate::cache::store::write_atomic(&md, markdown(&campaign.name, &table).as_bytes())?;
    crate::cache::store::write_atomic(&report_dir.join(COST_FILES[1]), csv(&table).as_bytes())?;
    let svg = crate::figures::svg::render(&figure(&campaign.name, &table));
    crate::cache::store::write_atomic(&report_dir.join(COST_FILES[2]), svg.as_bytes())?;
    Ok(Some(md))
}
