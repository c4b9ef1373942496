//! The fit stage: every observe row of the campaign → `granrheo_analysis::campaign::campaign_fits`.
//!
//! Artifacts: `fits.parquet` (one row per fitted parameter: `group`, `label`, `mu_p` (NaN for
//! a campaign-wide fit), `model` (the curve's `granrheo_analysis::models::Model` name, also
//! on a skipped fit; empty for counts, collapse measures, verdicts and the one-plateau-per-μ_p
//! fit), `equation`, `param`, `value`, `se`, `paper` (NaN when the paper gives none),
//! `r_squared`, `reduced_chi2`, `n_points`, `status` ∈ {converged, not_converged, skipped}, `status_detail`;
//! a fit without parameters has one row with an empty `param`) and `observed.parquet` (every
//! case's observe row in case order, the table the fits read — handy for users).

use std::collections::BTreeMap;

use granrheo_analysis::campaign::{campaign_fits, CampaignFitSettings};
use granrheo_analysis::case::ObservedCase;
use granrheo_analysis::fits::{CampaignFits, EquationFit, FitStatus, FittedParam, Group, Model};

use super::observe::{observed_from_table, observed_table, OBSERVE_FILE};
use crate::dag::RunContext;
use crate::error::{BoxedSource, Error, Result};
use crate::manifest::Campaign;
use crate::parquet_io::{ColumnValues, Table};

/// Fitted parameters.
pub const FITS_FILE: &str = "fits.parquet";
/// All observe rows of the campaign.
pub const OBSERVED_FILE: &str = "observed.parquet";

/// The fit settings of a campaign: analysis defaults with the manifest's LM limits.
pub fn fit_settings(campaign: &Campaign) -> CampaignFitSettings {
    let mut s = CampaignFitSettings::default();
    s.lm.max_iterations = campaign.fit.max_iterations as usize;
    s.lm.xtol = campaign.fit.relative_tolerance;
    s.lm.ftol = campaign.fit.relative_tolerance;
    s.mu_fl = campaign.analysis.mu_fl;
    s
}

fn status_parts(s: &FitStatus) -> (&'static str, &str) {
    match s {
        FitStatus::Converged(m) => ("converged", m),
        FitStatus::NotConverged(m) => ("not_converged", m),
        FitStatus::Skipped(m) => ("skipped", m),
    }
}

/// The fits as a table (module docs).
pub fn fits_table(fits: &CampaignFits) -> Table {
    let mut cols: BTreeMap<&str, Vec<String>> = BTreeMap::new();
    let mut nums: BTreeMap<&str, Vec<f64>> = BTreeMap::new();
    let mut n_points = Vec::new();
    for fit in &fits.fits {
        let (status, detail) = status_parts(&fit.status);
        let params: Vec<Option<&FittedParam>> = if fit.params.is_empty() {
            vec![None]
        } else {
            fit.params.iter().map(Some).collect()
        };
        for p in params {
            for (name, v) in [
                ("group", fit.group.name()),
                ("label", fit.label.as_str()),
                ("model", fit.model.map_or("", Model::name)),
                ("equation", fit.equation.as_str()),
                ("param", p.map_or("", |p| p.name.as_str())),
                ("status", status),
                ("status_detail", detail),
            ] {
                cols.entry(name).or_default().push(v.to_string());
            }
            for (name, v) in [
                ("mu_p", fit.mu_p.unwrap_or(f64::NAN)),
                ("value", p.map_or(f64::NAN, |p| p.value)),
                ("se", p.map_or(f64::NAN, |p| p.se)),
                ("paper", p.and_then(|p| p.paper).unwrap_or(f64::NAN)),
                ("r_squared", fit.r_squared),
                ("reduced_chi2", fit.reduced_chi2),
            ] {
                nums.entry(name).or_default().push(v);
            }
            n_points.push(fit.n_points as u64);
        }
    }
    let mut t = Table::new();
    let s = |name: &str| ColumnValues::Utf8(cols.get(name).cloned().unwrap_or_default());
    let (group, label, equation, param) = (s("group"), s("label"), s("equation"), s("param"));
    let (status, detail) = (s("status"), s("status_detail"));
    let f = |name: &str| ColumnValues::F64(nums.get(name).cloned().unwrap_or_default());
    t.push("group", group);
    t.push("label", label);
    t.push("mu_p", f("mu_p"));
    t.push("model", s("model"));
    t.push("equation", equation);
    t.push("param", param);
    t.push("value", f("value"));
    t.push("se", f("se"));
    t.push("paper", f("paper"));
    t.push("r_squared", f("r_squared"));
    t.push("reduced_chi2", f("reduced_chi2"));
    t.push("n_points", ColumnValues::U64(n_points));
    t.push("status", status);
    t.push("status_detail", detail);
    t.set_meta("granrheo.table", "campaign fits");
    t
}

/// The fits back from their table (same order).
pub fn fits_from_table(t: &Table) -> Result<CampaignFits> {
    let (group, label, equation, param) = (
        t.strings("group")?,
        t.strings("label")?,
        t.strings("equation")?,
        t.strings("param")?,
    );
    let (value, se, paper) = (t.f64s("value")?, t.f64s("se")?, t.f64s("paper")?);
    let (r2, chi2, n) = (
        t.f64s("r_squared")?,
        t.f64s("reduced_chi2")?,
        t.u64s("n_points")?,
    );
    let (status, detail) = (t.strings("status")?, t.strings("status_detail")?);
    let (mu_p, model) = (t.f64s("mu_p")?, t.strings("model")?);
    let bad = |what: &str, v: &str| Error::Parquet {
        path: "<table>".into(),
        message: format!("unknown fit {what} `{v}`"),
    };
    let mut fits: Vec<EquationFit> = Vec::new();
    let mut prev: Option<(String, String, String)> = None;
    for i in 0..t.n_rows() {
        let id = (group[i].clone(), label[i].clone(), equation[i].clone());
        if prev.as_ref() != Some(&id) {
            let st = match status[i].as_str() {
                "converged" => FitStatus::Converged(detail[i].clone()),
                "not_converged" => FitStatus::NotConverged(detail[i].clone()),
                "skipped" => FitStatus::Skipped(detail[i].clone()),
                other => return Err(bad("status", other)),
            };
            let g = Group::from_name(&group[i]).ok_or_else(|| bad("group", &group[i]))?;
            let m = match model[i].as_str() {
                "" => None,
                name => Some(Model::from_name(name).ok_or_else(|| bad("model", name))?),
            };
            fits.push(EquationFit {
                group: g,
                label: id.1.clone(),
                mu_p: (!mu_p[i].is_nan()).then_some(mu_p[i]),
                model: m,
                equation: id.2.clone(),
                params: Vec::new(),
                r_squared: r2[i],
                reduced_chi2: chi2[i],
                n_points: n[i] as usize,
                status: st,
            });
            prev = Some(id);
        }
        if !param[i].is_empty() {
            fits.last_mut()
                .expect("just pushed")
                .params
                .push(FittedParam {
                    name: param[i].clone(),
                    value: value[i],
                    se: se[i],
                    paper: if paper[i].is_nan() {
                        None
                    } else {
                        Some(paper[i])
                    },
                });
        }
    }
    Ok(CampaignFits { fits })
}

/// Reads the observe rows of the given observe entries, in order.
pub fn observed_rows(entries: &[&crate::cache::Entry]) -> Result<Vec<ObservedCase>> {
    let mut rows = Vec::with_capacity(entries.len());
    for e in entries {
        rows.extend(observed_from_table(&e.read_table(OBSERVE_FILE)?)?);
    }
    Ok(rows)
}

/// Computes the fit node.
pub fn run(
    campaign: &Campaign,
    ctx: &RunContext<'_>,
) -> Result<BTreeMap<String, String>, BoxedSource> {
    let entries: Vec<&crate::cache::Entry> = ctx.upstream.iter().collect();
    let rows = observed_rows(&entries)?;
    let fits = campaign_fits(&rows, &fit_settings(campaign));
    ctx.out.write_table(FITS_FILE, &fits_table(&fits))?;
    ctx.out.write_table(OBSERVED_FILE, &observed_table(&rows))?;
    let converged = fits
        .fits
        .iter()
        .filter(|f| matches!(f.status, FitStatus::Converged(_)))
        .count();
    let mut s = BTreeMap::new();
    s.insert("fits".into(), fits.fits.len().to_string());
    s.insert("converged".into(), converged.to_string());
    s.insert("cases".into(), rows.len().to_string());
    Ok(s)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fits_round_trip_through_their_table() {
        let fits = CampaignFits {
            fits: vec![
                EquationFit {
                    group: Group::MuOfI,
                    label: "mu_p=0.1".into(),
                    mu_p: Some(0.1),
                    model: Some(Model::MuOfI),
                    equation: "mu_eff = mu_s + (mu_1 - mu_s)/(1 + I0/I)".into(),
                    params: vec![
                        FittedParam {
                            name: "mu_s".into(),
                            value: 0.3,
                            se: 0.01,
                            paper: None,
                        },
                        FittedParam {
                            name: "I0".into(),
                            value: 0.2,
                            se: 0.05,
                            paper: Some(0.279),
                        },
                    ],
                    r_squared: 0.99,
                    reduced_chi2: 1.2,
                    n_points: 4,
                    status: FitStatus::Converged("xtol".into()),
                },
                EquationFit {
                    group: Group::Viscosity,
                    label: "diverging".into(),
                    mu_p: None,
                    model: None,
                    equation: "eta".into(),
                    params: vec![],
                    r_squared: f64::NAN,
                    reduced_chi2: f64::NAN,
                    n_points: 1,
                    status: FitStatus::Skipped("too few points".into()),
                },
            ],
        };
        let t = fits_table(&fits);
        assert_eq!(t.n_rows(), 3);
        let back = fits_from_table(&t).unwrap();
        assert_eq!(back.fits.len(), 2);
        assert_eq!(back.fits[0], fits.fits[0]);
        assert_eq!(back.fits[1].status, fits.fits[1].status);
        assert!(back.fits[1].params.is_empty());
    }
}
