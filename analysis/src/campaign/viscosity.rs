//! Eq. (9): the dimensionless viscosity against φ_s/φ_m, printed and diverging forms.

use crate::fit::Parameter;
use crate::fits::{label, EquationFit, FitStatus, Group, Model};
use crate::models;

use super::common::*;
use super::{CampaignFitSettings, Row};

pub(super) fn fit_viscosity(
    settings: &CampaignFitSettings,
    pts: &[(Row, f64)],
) -> Vec<EquationFit> {
    let paper = &settings.paper;
    let group = Group::Viscosity;
    let eq_p = "eta* = A (1 + phi_s/phi_m)^(-zeta)   (Eq. 9 as printed); eta* = tau/(gamma_dot d sqrt(rho sigma_n)) = mu_eff/I, fitted as ln eta*";
    let eq_d = "eta* = A (1 - phi_s/phi_m)^(-zeta)   (Eq. 9, diverging form); eta* = mu_eff/I, fitted as ln eta*";
    // Points where the diverging form is defined.
    let use_pts: Vec<(f64, f64, f64)> = pts
        .iter()
        .filter_map(|(r, pm)| {
            let ratio = r.phi.mean / pm;
            let eta = models::dimensionless_viscosity(r.mu.mean, r.i.mean);
            let rel = ((r.mu.se / r.mu.mean).powi(2) + (r.i.se / r.i.mean).powi(2)).sqrt();
            (ratio > 0.0 && ratio < 1.0 && eta > 0.0).then_some((ratio, eta.ln(), rel))
        })
        .collect();
    let dropped = pts.len() - use_pts.len();
    if use_pts.len() < 3 {
        let reason = format!("{} cases with 0 < phi_s/phi_m < 1 (< 3)", use_pts.len());
        return vec![
            skipped(group, label::PRINTED, eq_p, use_pts.len(), reason.clone())
                .drawn_by(Model::ViscosityPrinted),
            skipped(group, label::DIVERGING, eq_d, use_pts.len(), reason.clone())
                .drawn_by(Model::ViscosityDiverging),
            skipped(
                group,
                "verdict",
                "which form of Eq. 9 describes the data",
                use_pts.len(),
                reason,
            ),
        ];
    }
    let y: Vec<f64> = use_pts.iter().map(|t| t.1).collect();
    let w = weights(&use_pts.iter().map(|t| t.2).collect::<Vec<_>>());
    let note = format!("{dropped} cases with phi_s/phi_m >= 1 or no phi_m left out");
    let mut out = Vec::new();
    let mut chi = [f64::NAN; 2];
    for (k, (label, eq, sign, drawn)) in [
        (label::PRINTED, eq_p, 1.0, Model::ViscosityPrinted),
        (label::DIVERGING, eq_d, -1.0, Model::ViscosityDiverging),
    ]
    .into_iter()
    .enumerate()
    {
        let model = |p: &[f64], j: usize| p[0] - p[1] * (1.0 + sign * use_pts[j].0).ln();
        let start = vec![
            Parameter::free("ln_A", y.iter().sum::<f64>() / y.len() as f64),
            Parameter::bounded("zeta", 1.0, -20.0, 20.0),
        ];
        let fit = fit_points(settings, &y, w.as_deref(), &model, &start);
        let se = ses(&fit, w.is_some());
        let params = vec![
            exp_param("prefactor", &fit, &se, 0, Some(paper.viscosity_prefactor)),
            plain(&fit, &se, 1, Some(paper.zeta)),
        ];
        chi[k] = if fit.converged() {
            fit.reduced_chi2
        } else {
            f64::NAN
        };
        out.push(equation_fit(group, label, eq, &fit, params, w.is_some(), &note).drawn_by(drawn));
    }
    // The paper's printed curve, evaluated (no free parameter).
    {
        let (a, z) = (paper.viscosity_prefactor, paper.zeta);
        let mut chi2 = 0.0;
        for (j, t) in use_pts.iter().enumerate() {
            let pred = a.ln() - z * (1.0 + t.0).ln();
            let s = w.as_ref().map_or(1.0, |w| w[j]);
            chi2 += ((y[j] - pred) / s).powi(2);
        }
        let n = use_pts.len();
        out.push(EquationFit {
            group,
            label: label::PAPER_PRINTED.to_string(),
            mu_p: None,
            // An evaluation of the paper's curve, which the figures draw from paper.toml.
            model: None,
            equation: "eta* = 0.08 (1 + phi_s/phi_m)^(-1.25) evaluated (paper's constants)"
                .to_string(),
            params: vec![
                measure("prefactor", a),
                measure("zeta", z),
                measure("ln_eta_rms_misfit", (chi2 / n as f64).sqrt()),
            ],
            r_squared: f64::NAN,
            reduced_chi2: chi2 / n as f64,
            n_points: n,
            status: FitStatus::Converged(format!("evaluated, no free parameter; {note}")),
        });
    }
    let verdict = match (chi[0].is_finite(), chi[1].is_finite()) {
        (true, true) if chi[1] < chi[0] => format!(
            "the diverging form (1 - phi_s/phi_m)^-zeta describes the data better (reduced chi2 {:.4} vs {:.4} printed)",
            chi[1], chi[0]
        ),
        (true, true) => format!(
            "the printed form (1 + phi_s/phi_m)^-zeta describes the data better (reduced chi2 {:.4} vs {:.4} diverging)",
            chi[0], chi[1]
        ),
        _ => "no verdict: a form did not converge".to_string(),
    };
    out.push(EquationFit {
        group,
        label: label::VERDICT.to_string(),
        mu_p: None,
        model: None,
        equation: verdict,
        params: vec![
            measure("reduced_chi2_printed", chi[0]),
            measure("reduced_chi2_diverging", chi[1]),
        ],
        r_squared: f64::NAN,
        reduced_chi2: f64::NAN,
        n_points: use_pts.len(),
        status: if chi[0].is_finite() && chi[1].is_finite() {
            FitStatus::Converged("model comparison by reduced chi2 on the same cases".to_string())
        } else {
            FitStatus::NotConverged("a form did not converge".to_string())
        },
    });
    out
}
