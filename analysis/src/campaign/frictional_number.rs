//! Eqs. (6)–(8): the frictional number M, its collapse measure, and Eqs. 8a/8b against M.

use crate::fit::{LmFit, Parameter};
use crate::fits::{label, mu_p_label, same_mu_p, EquationFit, FittedParam, Group, Model};
use crate::models;

use super::common::*;
use super::{CampaignFitSettings, Row};

const EQ8A: &str = "mu_eff - mu_s = delta_mu_m/(1 + M0/M)   (Eq. 8a)";
const EQ8B: &str = "phi_m - phi_s = phi_J - phi_J/(1 + beta_phi M^alpha)   (Eq. 8b)";
const EQ_M: &str = "M = I/sqrt(mu_fl + beta mu_p)   (Eqs. 6-7)";

fn offset_note(settings: &CampaignFitSettings, name: &str, source: &str) -> String {
    if settings.joint_offsets {
        format!("{name} per mu_p refitted jointly (started at the per-mu_p {source} fits)")
    } else {
        format!("{name} per mu_p held at the per-mu_p {source} fits")
    }
}

/// The per-μ_p offsets (μ_s or φ_m) as parameters: free (joint fit) or held at the per-μ_p fits.
fn offset_params(
    settings: &CampaignFitSettings,
    name: &str,
    starts: &[f64],
    pts: &[(Row, f64)],
) -> Vec<Parameter> {
    let (idx, _) = group_indices(pts);
    starts
        .iter()
        .enumerate()
        .map(|(g, &v)| {
            let mu_p = pts[idx.iter().position(|&i| i == g).unwrap_or(0)].0.mu_p;
            let n = format!("{name}[{}]", mu_p_label(mu_p));
            if settings.joint_offsets {
                Parameter::bounded(&n, v.clamp(0.0, 2.0), 0.0, 2.0)
            } else {
                Parameter::fixed(&n, v)
            }
        })
        .collect()
}

/// The (μ_fl, β) parameters of M = I/√(μ_fl + βμ_p) for each start of an Eq. 8 fit: μ_fl held;
/// β held at the given value (one start) or free in [0, 1e4] from 1, 10 and 0.1.
fn frictional_number_starts(mu_fl: f64, beta: Option<f64>) -> Vec<[Parameter; 2]> {
    let mu_fl = Parameter::fixed("mu_fl", mu_fl);
    match beta {
        Some(b) => vec![[mu_fl, Parameter::fixed("beta", b)]],
        None => [1.0, 10.0, 0.1]
            .map(|b| [mu_fl.clone(), Parameter::bounded("beta", b, 0.0, 1e4)])
            .to_vec(),
    }
}

/// Eq. 8a through all cases, μ_eff = μ_s(μ_p) + Δμ_m/(1 + M_0/M) with μ_g = μ_fl + βμ_p; β fixed
/// or free; the points carry their per-μ_p μ_s (start of the offsets, or their held values).
fn eq8a_fit(
    settings: &CampaignFitSettings,
    pts: &[(Row, f64)],
    mu_fl: f64,
    beta: Option<f64>,
) -> (LmFit, bool) {
    let (gi, offs) = group_indices(pts);
    let y: Vec<f64> = pts.iter().map(|t| t.0.mu.mean).collect();
    let w = weights(&pts.iter().map(|t| t.0.mu.se).collect::<Vec<_>>());
    let model = |p: &[f64], k: usize| {
        let r = &pts[k].0;
        p[4 + gi[k]]
            + models::mu_excess_of_m(
                models::frictional_number(r.i.mean, r.mu_p, p[2], p[3]),
                p[0],
                p[1],
            )
    };
    let (_, ymax) = min_max(pts.iter().map(|t| t.0.mu.mean - t.1));
    let m_ref = {
        let (lo, hi) = min_max(pts.iter().map(|t| t.0.i.mean));
        (lo * hi).sqrt() / mu_fl.sqrt()
    };
    let mut starts = Vec::new();
    for m_params in frictional_number_starts(mu_fl, beta) {
        for f in [1.0, 10.0] {
            let mut v = vec![
                Parameter::bounded("delta_mu_m", ymax.clamp(1e-6, 5.0), 0.0, 5.0),
                Parameter::bounded("M0", m_ref * f, 1e-9, 1e4),
            ];
            v.extend(m_params.iter().cloned());
            v.extend(offset_params(settings, "mu_s", &offs, pts));
            starts.push(v);
        }
    }
    (
        best_of_starts(settings, &y, w.as_deref(), &model, &starts),
        w.is_some(),
    )
}

/// Eq. 8b through all cases, φ_s = φ_m(μ_p) − [φ_J − φ_J/(1 + β_φ M^α)] with φ_J held; β (of M)
/// fixed or free; the points carry their per-μ_p φ_m.
fn eq8b_fit(
    settings: &CampaignFitSettings,
    pts: &[(Row, f64)],
    mu_fl: f64,
    beta: Option<f64>,
) -> (LmFit, bool) {
    let (gi, offs) = group_indices(pts);
    let y: Vec<f64> = pts.iter().map(|t| t.0.phi.mean).collect();
    let w = weights(&pts.iter().map(|t| t.0.phi.se).collect::<Vec<_>>());
    let model = |p: &[f64], k: usize| {
        let r = &pts[k].0;
        p[5 + gi[k]]
            - models::phi_deficit_of_m(
                models::frictional_number(r.i.mean, r.mu_p, p[3], p[4]),
                p[0],
                p[1],
                p[2],
            )
    };
    let mut starts = Vec::new();
    for m_params in frictional_number_starts(mu_fl, beta) {
        for bp in [0.1, 1.0] {
            let mut v = vec![
                Parameter::fixed("phi_J", settings.phi_j),
                Parameter::bounded("beta_phi", bp, 0.0, 1e4),
                Parameter::bounded("alpha", 1.0, 0.05, 5.0),
            ];
            v.extend(m_params.iter().cloned());
            v.extend(offset_params(settings, "phi_m", &offs, pts));
            starts.push(v);
        }
    }
    (
        best_of_starts(settings, &y, w.as_deref(), &model, &starts),
        w.is_some(),
    )
}

pub(super) fn fit_frictional_number(
    settings: &CampaignFitSettings,
    excess: &[(Row, f64)],
    deficit: &[(Row, f64)],
) -> (Vec<EquationFit>, Option<f64>) {
    let paper = &settings.paper;
    let group = Group::FrictionalNumber;
    let mut out = Vec::new();
    let n_mu_p = |pts: &[(Row, f64)]| {
        let mut v: Vec<f64> = pts.iter().map(|t| t.0.mu_p).collect();
        v.dedup_by(|a, b| same_mu_p(*a, *b));
        v.len()
    };
    let mut best_beta = None;
    let eq =
        format!("{EQ_M}; collapse measure = reduced chi2 of one Eq. 8a curve through all cases");
    if excess.len() < n_mu_p(excess) + 5 || n_mu_p(excess) < 2 {
        let reason = format!(
            "{} cases over {} mu_p values: need >= 2 mu_p and >= (mu_p values + 5) cases",
            excess.len(),
            n_mu_p(excess)
        );
        out.push(skipped(
            group,
            label::BEST_COLLAPSE,
            &eq,
            excess.len(),
            reason.clone(),
        ));
        out.push(skipped(
            group,
            label::PAPER_MU_FL_BETA,
            &eq,
            excess.len(),
            reason,
        ));
        return (out, None);
    }
    let note = format!(
        "mu_fl held at {} (only beta/mu_fl is identifiable: M0 absorbs the scale of mu_g); {}",
        settings.mu_fl,
        offset_note(settings, "mu_s", "Eq. 1")
    );
    let (fit, weighted) = eq8a_fit(settings, excess, settings.mu_fl, None);
    let se = ses(&fit, weighted);
    let beta = fit.params[3];
    if fit.converged() {
        best_beta = Some(beta);
    }
    let params = vec![
        plain(&fit, &se, 2, Some(paper.mu_fl)),
        plain(&fit, &se, 3, Some(paper.beta)),
        FittedParam {
            name: "beta_over_mu_fl".to_string(),
            value: beta / settings.mu_fl,
            se: se[3] / settings.mu_fl,
            paper: Some(paper.beta / paper.mu_fl),
        },
        measure("collapse_measure", fit.reduced_chi2),
    ];
    out.push(equation_fit(
        group,
        label::BEST_COLLAPSE,
        &eq,
        &fit,
        params,
        weighted,
        &note,
    ));
    // The measure at the paper's (μ_fl, β) and with no friction term (M ∝ I).
    for (sub, mu_fl, b) in [
        (label::PAPER_MU_FL_BETA, paper.mu_fl, paper.beta),
        (label::BETA_ZERO, settings.mu_fl, 0.0),
    ] {
        let (fit, weighted) = eq8a_fit(settings, excess, mu_fl, Some(b));
        let se = ses(&fit, weighted);
        let params = vec![
            plain(&fit, &se, 2, Some(paper.mu_fl)),
            plain(&fit, &se, 3, Some(paper.beta)),
            measure("collapse_measure", fit.reduced_chi2),
        ];
        out.push(equation_fit(
            group,
            sub,
            &eq,
            &fit,
            params,
            weighted,
            &format!(
                "mu_fl and beta held; {}",
                offset_note(settings, "mu_s", "Eq. 1")
            ),
        ));
    }
    // The same collapse judged on φ_m − φ_s with Eq. 8b.
    let eqb =
        format!("{EQ_M}; collapse measure = reduced chi2 of one Eq. 8b curve through all cases");
    if deficit.len() >= n_mu_p(deficit) + 5 && n_mu_p(deficit) >= 2 {
        let (fit, weighted) = eq8b_fit(settings, deficit, settings.mu_fl, None);
        let se = ses(&fit, weighted);
        let params = vec![
            plain(&fit, &se, 3, Some(paper.mu_fl)),
            plain(&fit, &se, 4, Some(paper.beta)),
            measure("collapse_measure", fit.reduced_chi2),
        ];
        let note = format!(
            "phi_J held at {}; mu_fl held at {}; {}",
            settings.phi_j,
            settings.mu_fl,
            offset_note(settings, "phi_m", "phi_s(I)")
        );
        out.push(equation_fit(
            group,
            label::BEST_COLLAPSE_PHI,
            &eqb,
            &fit,
            params,
            weighted,
            &note,
        ));
        let (fit, weighted) = eq8b_fit(settings, deficit, paper.mu_fl, Some(paper.beta));
        let se = ses(&fit, weighted);
        let params = vec![
            plain(&fit, &se, 3, Some(paper.mu_fl)),
            plain(&fit, &se, 4, Some(paper.beta)),
            measure("collapse_measure", fit.reduced_chi2),
        ];
        out.push(equation_fit(
            group,
            label::PAPER_MU_FL_BETA_PHI,
            &eqb,
            &fit,
            params,
            weighted,
            &format!(
                "mu_fl and beta held; {}",
                offset_note(settings, "phi_m", "phi_s(I)")
            ),
        ));
    } else {
        out.push(skipped(
            group,
            label::BEST_COLLAPSE_PHI,
            &eqb,
            deficit.len(),
            "need >= 2 mu_p and >= (mu_p values + 5) cases".to_string(),
        ));
    }
    (out, best_beta)
}

/// The skip entry of an Eq. 8 fit over M when it has fewer than (μ_p values + 3) cases.
fn too_few_for_m(group: Group, label: &str, eq: &str, pts: &[(Row, f64)]) -> Option<EquationFit> {
    let groups = group_indices(pts).1.len();
    (pts.len() < groups + 3).then(|| {
        skipped(
            group,
            label,
            eq,
            pts.len(),
            format!(
                "{} cases over {groups} mu_p values: need >= mu_p values + 3",
                pts.len()
            ),
        )
    })
}

/// Which half of Eq. 8.
#[derive(Clone, Copy)]
pub(super) enum Eq8 {
    /// Eq. 8a, μ_eff − μ_s against M.
    Excess,
    /// Eq. 8b, φ_m − φ_s against M.
    Deficit,
}

/// Eq. 8a or 8b against M with (μ_fl, β) held, on points carrying their per-μ_p offset.
pub(super) fn fit_of_m(
    settings: &CampaignFitSettings,
    which: Eq8,
    pts: &[(Row, f64)],
    label: &str,
    mu_fl: f64,
    beta: f64,
) -> EquationFit {
    let paper = &settings.paper;
    let (group, model, text) = match which {
        Eq8::Excess => (Group::MuOfM, Model::MuExcessOfM, EQ8A),
        Eq8::Deficit => (Group::PhiOfM, Model::PhiDeficitOfM, EQ8B),
    };
    let eq = format!("{text}, M with mu_fl = {mu_fl}, beta = {beta}");
    if let Some(skip) = too_few_for_m(group, label, &eq, pts) {
        return skip.drawn_by(model);
    }
    let (fit, weighted) = match which {
        Eq8::Excess => eq8a_fit(settings, pts, mu_fl, Some(beta)),
        Eq8::Deficit => eq8b_fit(settings, pts, mu_fl, Some(beta)),
    };
    let se = ses(&fit, weighted);
    let (params, note) = match which {
        Eq8::Excess => (
            vec![
                plain(&fit, &se, 0, Some(paper.delta_mu_m)),
                plain(&fit, &se, 1, Some(paper.m0)),
            ],
            offset_note(settings, "mu_s", "Eq. 1"),
        ),
        Eq8::Deficit => (
            vec![
                plain(&fit, &se, 0, Some(paper.phi_j)),
                plain(&fit, &se, 1, Some(paper.beta_phi)),
                plain(&fit, &se, 2, Some(paper.alpha)),
            ],
            format!(
                "phi_J held at {}; {}",
                settings.phi_j,
                offset_note(settings, "phi_m", "phi_s(I)")
            ),
        ),
    };
    equation_fit(group, label, &eq, &fit, params, weighted, &note).drawn_by(model)
}
