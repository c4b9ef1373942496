//! The observe stage: a cached shear run → one row of steady-state observables
//! (`observe.parquet`), plus the force histograms and the mean velocity profile for the
//! figures. The pure work is `granrheo_analysis::observe::observe_case`; this module maps the
//! cached Parquet columns into its inputs and its outputs into Parquet.
//!
//! `observe.parquet` columns: `case_id`, `mu_p`, `sigma_n_target_pa`, `wall_speed_m_s`,
//! `mean_diameter_m`, `onset_strain`, `trusted`, `start_from` (`packing` or the upstream case
//! of a chained case), `strain_sampled`, `stop_reason`, `force_tail_rate`, `regime`, and for every
//! estimate of `ObservedCase` three columns `<name>`, `<name>_se`, `<name>_n_eff` (e.g.
//! `mu_eff`, `mu_eff_se`, `mu_eff_n_eff`; `sigma_n_pa`, `sigma_n_pa_se`, …). A quantity that
//! was not asked for, or could not be measured, is NaN.

use granrheo_analysis::case::{Estimate, FlowRegime, ObservedCase};
use granrheo_analysis::histogram::{Binning, ForceHistogram, ForceQuantity, ForceUnit};
use granrheo_analysis::observe::{CaseObservation, ObserveSettings, Wanted};
use granrheo_analysis::profile::VelocityProfile;

use crate::error::{Error, Result};
use crate::manifest::{Campaign, Case, CaseStart};
use crate::parquet_io::{ColumnValues, Table};
use granrheo_analysis::stopping::StopReason;

/// The per-case row.
pub const OBSERVE_FILE: &str = "observe.parquet";
/// Force histograms (one row per bin).
pub const HISTOGRAMS_FILE: &str = "force_histograms.parquet";
/// Mean velocity profile (one row per bin).
pub const PROFILE_FILE: &str = "velocity_profile.parquet";

/// The analysis settings of a case: the manifest's analysis section, with only the
/// observables asked for *and* recordable by this case's protocol switched on.
pub fn observe_settings(campaign: &Campaign, case: &Case) -> ObserveSettings {
    let a = &campaign.analysis;
    let p = &case.protocol;
    let particles = p.snapshots > 0;
    let contacts = particles && p.record_contacts;
    ObserveSettings {
        onset_strain_override: a.steady_onset_strain,
        wall_band_diameters: a.wall_band_d,
        profile_bin_diameters: a.profile_bin_d,
        min_blocks: a.min_blocks as usize,
        histogram_bins_linear: a.histogram_bins_linear as usize,
        histogram_bins_log: a.histogram_bins_log as usize,
        mu_fl: a.mu_fl,
        beta: a.beta,
        wanted: Wanted {
            solid_fraction: particles,
            temperature: a.temperature && particles,
            contacts: a.coordination && contacts,
            bulk_stress: a.bulk_stress && (contacts || p.bulk_stress),
            histograms: a.force_histograms && contacts,
        },
        ..ObserveSettings::default()
    }
}

/// Every estimate of a row with its column name (`ObservedCase::estimates`).
pub fn estimate_columns(c: &ObservedCase) -> Vec<(&'static str, Estimate)> {
    c.estimates()
}

fn regime_name(r: Option<FlowRegime>) -> &'static str {
    match r {
        None => "",
        Some(FlowRegime::Frictionless) => "frictionless",
        Some(FlowRegime::FrictionalSliding) => "frictional_sliding",
        Some(FlowRegime::Rolling) => "rolling",
    }
}

fn regime_from_name(s: &str) -> Result<Option<FlowRegime>> {
    Ok(match s {
        "" => None,
        "frictionless" => Some(FlowRegime::Frictionless),
        "frictional_sliding" => Some(FlowRegime::FrictionalSliding),
        "rolling" => Some(FlowRegime::Rolling),
        other => {
            return Err(Error::Parquet {
                path: "<table>".into(),
                message: format!("unknown regime `{other}`"),
            })
        }
    })
}

/// Rows of observed cases as a table (one row per case, in the order given).
pub fn observed_table(rows: &[ObservedCase]) -> Table {
    let mut t = Table::new();
    t.push(
        "case_id",
        ColumnValues::Utf8(rows.iter().map(|r| r.case_id.clone()).collect()),
    );
    let f = |g: &dyn Fn(&ObservedCase) -> f64| ColumnValues::F64(rows.iter().map(g).collect());
    t.push("mu_p", f(&|r| r.mu_p));
    t.push("sigma_n_target_pa", f(&|r| r.sigma_n_target_pa));
    t.push("wall_speed_m_s", f(&|r| r.wall_speed_m_s));
    t.push("mean_diameter_m", f(&|r| r.mean_diameter_m));
    t.push("onset_strain", f(&|r| r.onset_strain));
    t.push(
        "trusted",
        ColumnValues::Bool(rows.iter().map(|r| r.trusted).collect()),
    );
    t.push(
        "start_from",
        ColumnValues::Utf8(rows.iter().map(|r| r.start_from.clone()).collect()),
    );
    t.push("strain_sampled", f(&|r| r.strain_sampled));
    t.push(
        "stop_reason",
        ColumnValues::Utf8(rows.iter().map(|r| r.stop_reason.clone()).collect()),
    );
    t.push("force_tail_rate", f(&|r| r.force_tail_rate));
    t.push(
        "regime",
        ColumnValues::Utf8(
            rows.iter()
                .map(|r| regime_name(r.regime).to_string())
                .collect(),
        ),
    );
    let names: Vec<&'static str> = estimate_columns(&ObservedCase::default())
        .into_iter()
        .map(|(n, _)| n)
        .collect();
    let per_row: Vec<Vec<(&'static str, Estimate)>> = rows.iter().map(estimate_columns).collect();
    for (k, name) in names.iter().enumerate() {
        t.push(
            name,
            ColumnValues::F64(per_row.iter().map(|e| e[k].1.mean).collect()),
        );
        t.push(
            &format!("{name}_se"),
            ColumnValues::F64(per_row.iter().map(|e| e[k].1.se).collect()),
        );
        t.push(
            &format!("{name}_n_eff"),
            ColumnValues::F64(per_row.iter().map(|e| e[k].1.n_eff).collect()),
        );
    }
    t.set_meta("granrheo.table", "observed cases");
    t
}

/// Observed cases back from their table.
pub fn observed_from_table(t: &Table) -> Result<Vec<ObservedCase>> {
    let n = t.n_rows();
    let ids = t.strings("case_id")?;
    let (mu_p, sigma, speed) = (
        t.f64s("mu_p")?,
        t.f64s("sigma_n_target_pa")?,
        t.f64s("wall_speed_m_s")?,
    );
    let (d, onset, tail) = (
        t.f64s("mean_diameter_m")?,
        t.f64s("onset_strain")?,
        t.f64s("force_tail_rate")?,
    );
    let (trusted, regime) = (t.bools("trusted")?, t.strings("regime")?);
    let (start_from, strain_sampled, stop_reason) = (
        t.strings("start_from")?,
        t.f64s("strain_sampled")?,
        t.strings("stop_reason")?,
    );
    let mut rows = Vec::with_capacity(n);
    for i in 0..n {
        rows.push(ObservedCase {
            start_from: start_from[i].clone(),
            strain_sampled: strain_sampled[i],
            stop_reason: stop_reason[i].clone(),
            case_id: ids[i].clone(),
            mu_p: mu_p[i],
            sigma_n_target_pa: sigma[i],
            wall_speed_m_s: speed[i],
            mean_diameter_m: d[i],
            onset_strain: onset[i],
            trusted: trusted[i],
            force_tail_rate: tail[i],
            regime: regime_from_name(&regime[i])?,
            ..ObservedCase::default()
        });
    }
    // Every estimate's three columns, in `ObservedCase::estimates_mut`'s order.
    let mut columns = Vec::new();
    for (name, _) in estimate_columns(&ObservedCase::default()) {
        columns.push((
            t.f64s(name)?,
            t.f64s(&format!("{name}_se"))?,
            t.f64s(&format!("{name}_n_eff"))?,
        ));
    }
    for (i, row) in rows.iter_mut().enumerate() {
        for ((_, e), (m, se, ne)) in row.estimates_mut().into_iter().zip(&columns) {
            *e = Estimate {
                mean: m[i],
                se: se[i],
                n_eff: ne[i],
            };
        }
    }
    Ok(rows)
}

fn quantity_name(q: ForceQuantity) -> &'static str {
    match q {
        ForceQuantity::Total => "f",
        ForceQuantity::Normal => "f_n",
        ForceQuantity::Tangential => "f_t",
    }
}

fn unit_name(u: ForceUnit) -> &'static str {
    match u {
        ForceUnit::Mean => "mean",
        ForceUnit::MeanWeight => "mean_weight",
    }
}

fn binning_name(b: Binning) -> &'static str {
    match b {
        Binning::Linear => "linear",
        Binning::Logarithmic => "log",
    }
}

/// Force histograms as one table (one row per bin; `quantity` ∈ {f, f_n, f_t}, `unit` ∈
/// {mean, mean_weight}, `binning` ∈ {linear, log}; abscissae in units of `unit_n`).
pub fn histograms_table(hists: &[ForceHistogram]) -> Table {
    let mut q = Vec::new();
    let mut u = Vec::new();
    let mut b = Vec::new();
    let (mut unit_n, mut lo, mut hi, mut centre, mut count, mut density, mut n_values) = (
        Vec::new(),
        Vec::new(),
        Vec::new(),
        Vec::new(),
        Vec::new(),
        Vec::new(),
        Vec::new(),
    );
    for h in hists {
        let centres = h.centres();
        for (k, &c) in centres.iter().enumerate().take(h.counts.len()) {
            q.push(quantity_name(h.quantity).to_string());
            u.push(unit_name(h.unit).to_string());
            b.push(binning_name(h.binning).to_string());
            unit_n.push(h.unit_n);
            lo.push(h.edges[k]);
            hi.push(h.edges[k + 1]);
            centre.push(c);
            count.push(h.counts[k]);
            density.push(h.density[k]);
            n_values.push(h.n_values);
        }
    }
    let mut t = Table::new();
    t.push("quantity", ColumnValues::Utf8(q));
    t.push("unit", ColumnValues::Utf8(u));
    t.push("binning", ColumnValues::Utf8(b));
    t.push("unit_n", ColumnValues::F64(unit_n));
    t.push("bin_lo", ColumnValues::F64(lo));
    t.push("bin_hi", ColumnValues::F64(hi));
    t.push("bin_centre", ColumnValues::F64(centre));
    t.push("count", ColumnValues::U64(count));
    t.push("density", ColumnValues::F64(density));
    t.push("n_values", ColumnValues::U64(n_values));
    t.set_meta("granrheo.table", "force histograms");
    t
}

/// Histograms back from their table, in table order.
pub fn histograms_from_table(t: &Table) -> Result<Vec<ForceHistogram>> {
    let (q, u, b) = (
        t.strings("quantity")?,
        t.strings("unit")?,
        t.strings("binning")?,
    );
    let (unit_n, lo, hi) = (t.f64s("unit_n")?, t.f64s("bin_lo")?, t.f64s("bin_hi")?);
    let (count, density, n_values) = (t.u64s("count")?, t.f64s("density")?, t.u64s("n_values")?);
    let bad = |what: &str, v: &str| Error::Parquet {
        path: "<table>".into(),
        message: format!("unknown {what} `{v}`"),
    };
    let mut out: Vec<ForceHistogram> = Vec::new();
    for i in 0..t.n_rows() {
        let quantity = match q[i].as_str() {
            "f" => ForceQuantity::Total,
            "f_n" => ForceQuantity::Normal,
            "f_t" => ForceQuantity::Tangential,
            v => return Err(bad("quantity", v)),
        };
        let unit = match u[i].as_str() {
            "mean" => ForceUnit::Mean,
            "mean_weight" => ForceUnit::MeanWeight,
            v => return Err(bad("unit", v)),
        };
        let binning = match b[i].as_str() {
            "linear" => Binning::Linear,
            "log" => Binning::Logarithmic,
            v => return Err(bad("binning", v)),
        };
        let same = out
            .last()
            .is_some_and(|h| h.quantity == quantity && h.unit == unit && h.binning == binning);
        if !same {
            out.push(ForceHistogram {
                quantity,
                unit,
                binning,
                unit_n: unit_n[i],
                edges: vec![lo[i]],
                counts: Vec::new(),
                density: Vec::new(),
                n_values: n_values[i],
            });
        }
        let h = out.last_mut().expect("just pushed");
        h.edges.push(hi[i]);
        h.counts.push(count[i]);
        h.density.push(density[i]);
    }
    Ok(out)
}

/// The velocity profile as a table (one row per bin; heights from the bottom wall's plane).
pub fn profile_table(p: &VelocityProfile) -> Table {
    let mut t = Table::new();
    t.push("bin", ColumnValues::U32((0..p.len() as u32).collect()));
    t.push("height_m", ColumnValues::F64(p.height_m.clone()));
    t.push(
        "u_x_m_s",
        ColumnValues::F64(p.velocity_m_s.iter().map(|v| v[0]).collect()),
    );
    t.push(
        "u_y_m_s",
        ColumnValues::F64(p.velocity_m_s.iter().map(|v| v[1]).collect()),
    );
    t.push(
        "u_z_m_s",
        ColumnValues::F64(p.velocity_m_s.iter().map(|v| v[2]).collect()),
    );
    t.push("count", ColumnValues::F64(p.count.clone()));
    t.set_meta("granrheo.table", "mean velocity profile");
    t
}

/// The profile back from its table.
pub fn profile_from_table(t: &Table) -> Result<VelocityProfile> {
    let (ux, uy, uz) = (t.f64s("u_x_m_s")?, t.f64s("u_y_m_s")?, t.f64s("u_z_m_s")?);
    Ok(VelocityProfile {
        height_m: t.f64s("height_m")?.to_vec(),
        velocity_m_s: (0..t.n_rows()).map(|i| [ux[i], uy[i], uz[i]]).collect(),
        count: t.f64s("count")?.to_vec(),
    })
}

/// The observe row table of one observation, with its diagnostics as metadata.
pub fn observation_table(obs: &CaseObservation) -> Table {
    let mut t = observed_table(std::slice::from_ref(&obs.row));
    t.set_meta("steady_samples", obs.steady_samples);
    t.set_meta("steady_snapshots", obs.steady_snapshots);
    t.set_meta("untrusted_reasons", obs.untrusted_reasons.join("; "));
    t
}

/// The case as the analysis sees it, for a run at wall speed `wall_speed_m_s` in an
/// `lx_m` × `ly_m` box.
pub fn case_meta(
    case: &Case,
    wall_speed_m_s: f64,
    lx_m: f64,
    ly_m: f64,
) -> granrheo_analysis::CaseMeta {
    granrheo_analysis::CaseMeta {
        case_id: case.id.clone(),
        mu_p: case.mu_p,
        sigma_n_target_pa: case.sigma_n_pa(),
        wall_speed_m_s,
        density_kg_m3: case.pack.contact.material.density_kg_m3,
        mean_diameter_m: case.mean_diameter_m(),
        lx_m,
        ly_m,
    }
}

/// Computes an observe node from its shear entry.
pub fn run(
    campaign: &Campaign,
    case: &Case,
    ctx: &crate::dag::RunContext<'_>,
) -> std::result::Result<std::collections::BTreeMap<String, String>, crate::error::BoxedSource> {
    use super::shear::{snapshot_frames, wall_series, FrameParts, TIMESERIES_FILE};
    let entry = super::single_upstream(ctx);
    let settings = observe_settings(campaign, case);
    let series_table = entry.read_table(TIMESERIES_FILE)?;
    let series = wall_series(&series_table)?;
    let parts = FrameParts {
        spheres: settings.wanted.needs_particles(),
        contacts: settings.wanted.needs_contacts(),
    };
    let frames = if parts.spheres || parts.contacts {
        snapshot_frames(entry, parts)?
    } else {
        Vec::new()
    };
    let meta = case_meta(
        case,
        series_table.meta_f64("wall_speed_m_s")?,
        series_table.meta_f64("lx_m")?,
        series_table.meta_f64("ly_m")?,
    );
    let mut obs = granrheo_analysis::observe_case(&series, &frames, &meta, &settings)?;
    let stop_reason = super::shear::stop_reason_of(&series_table)?;
    let row = &mut obs.row;
    row.start_from = match case.start {
        CaseStart::Packing => "packing".into(),
        CaseStart::Chain { upstream } => campaign.cases[upstream].id.clone(),
    };
    row.strain_sampled = series
        .strain
        .last()
        .map_or(0.0, |s| s - case.protocol.strain_discard);
    row.stop_reason = stop_reason.name().into();
    if stop_reason == StopReason::DriftingAtCap {
        row.trusted = false;
        obs.untrusted_reasons.push(
            "the adaptive run reached its strain cap with its wall series still drifting".into(),
        );
    }
    ctx.out
        .write_table(OBSERVE_FILE, &observation_table(&obs))?;
    if !obs.histograms.is_empty() {
        ctx.out
            .write_table(HISTOGRAMS_FILE, &histograms_table(&obs.histograms))?;
    }
    if let Some(p) = &obs.profile {
        ctx.out.write_table(PROFILE_FILE, &profile_table(p))?;
    }
    let r = &obs.row;
    let mut s = std::collections::BTreeMap::new();
    s.insert(
        "mu_eff".into(),
        format!("{:.4}±{:.4}", r.mu_eff.mean, r.mu_eff.se),
    );
    s.insert("I".into(), format!("{:.3e}", r.inertial_number.mean));
    s.insert("phi_s".into(), format!("{:.4}", r.phi_s.mean));
    s.insert("trusted".into(), r.trusted.to_string());
    if r.stop_reason != StopReason::FixedStrain.name() {
        s.insert("stop_reason".into(), r.stop_reason.clone());
        s.insert("strain_sampled".into(), format!("{:.2}", r.strain_sampled));
    }
    Ok(s)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn observed_rows_round_trip_through_parquet_columns() {
        let mut row = ObservedCase {
            case_id: "mu0.1_I0.01_r0".into(),
            mu_p: 0.1,
            sigma_n_target_pa: 100.0,
            wall_speed_m_s: 0.05,
            mean_diameter_m: 2.25e-3,
            onset_strain: 1.5,
            trusted: true,
            force_tail_rate: 1.3,
            regime: Some(FlowRegime::FrictionalSliding),
            ..ObservedCase::default()
        };
        let names: Vec<&str> = estimate_columns(&row).into_iter().map(|(n, _)| n).collect();
        for (k, name) in names.iter().enumerate() {
            let e = row.estimate_mut(name).unwrap();
            *e = Estimate {
                mean: k as f64 + 0.5,
                se: 0.01 * k as f64,
                n_eff: 10.0 + k as f64,
            };
        }
        let t = observed_table(&[row.clone(), ObservedCase::default()]);
        for col in [
            "mu_eff",
            "mu_eff_se",
            "mu_eff_n_eff",
            "inertial_number_se",
            "phi_s",
            "theta",
            "z_c",
            "phi_nr",
        ] {
            assert!(t.column(col).is_some(), "{col}");
        }
        let bytes = crate::parquet_io::table_bytes(&t).unwrap();
        let dir = std::env::temp_dir().join(format!("granrheo-obs-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("observe.parquet");
        std::fs::write(&path, bytes).unwrap();
        let back = observed_from_table(&crate::parquet_io::read_table(&path).unwrap()).unwrap();
        assert_eq!(back, vec![row, ObservedCase::default()]);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
