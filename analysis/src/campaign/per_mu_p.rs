//! Per-μ_p fits: Eq. (1) μ_eff(I) and φ_s(I), whose μ_s and φ_m every later fit reads.

use crate::fit::Parameter;
use crate::fits::{EquationFit, Group, Model};
use crate::models;

use super::common::*;
use super::{CampaignFitSettings, Row};

pub(super) const EQ1: &str = "mu_eff = mu_s + (mu_1 - mu_s)/(1 + I0/I)   (Eq. 1)";
pub(super) const EQ_PHI_I: &str = "phi_s = phi_m/(1 + beta_phi I^alpha)";

pub(super) fn fit_mu_of_i(
    settings: &CampaignFitSettings,
    mu_p: f64,
    g: &[Row],
    label: &str,
) -> (Option<(f64, f64)>, EquationFit) {
    let paper = &settings.paper;
    if g.len() < settings.min_points_per_mu_p {
        let reason = format!(
            "{} points < {} needed",
            g.len(),
            settings.min_points_per_mu_p
        );
        let skip = skipped(Group::MuOfI, label, EQ1, g.len(), reason);
        return (None, skip.for_mu_p(mu_p).drawn_by(Model::MuOfI));
    }
    let y: Vec<f64> = g.iter().map(|r| r.mu.mean).collect();
    let sig = weights(&g.iter().map(|r| r.mu.se).collect::<Vec<_>>());
    let x: Vec<f64> = g.iter().map(|r| r.i.mean).collect();
    let model = |p: &[f64], k: usize| models::mu_of_i(x[k], p[0], p[1], p[2]);
    let (ymin, ymax) = min_max(y.iter().copied());
    let (xmin, xmax) = min_max(x.iter().copied());
    let starts: Vec<Vec<Parameter>> = [0.1, 1.0, 10.0]
        .iter()
        .map(|f| {
            vec![
                Parameter::bounded("mu_s", ymin.clamp(0.0, 2.0), 0.0, 2.0),
                Parameter::bounded("mu_1", (ymax + 0.05).clamp(0.0, 5.0), 0.0, 5.0),
                Parameter::bounded("I0", (xmin * xmax).sqrt() * f, 1e-9, 1e3),
            ]
        })
        .collect();
    let fit = best_of_starts(settings, &y, sig.as_deref(), &model, &starts);
    let se = ses(&fit, sig.is_some());
    // The paper's μ_s at this μ_p is its Eq. 3 with its own constants.
    let paper_mu_s = models::mu_s_of_mu_p(mu_p, paper.mu_c, paper.delta_mu, paper.mu_0);
    let params = vec![
        plain(&fit, &se, 0, Some(paper_mu_s)),
        plain(&fit, &se, 1, None),
        plain(&fit, &se, 2, None),
    ];
    let note = "paper mu_s = its Eq. 3 at this mu_p";
    let ef = equation_fit(Group::MuOfI, label, EQ1, &fit, params, sig.is_some(), note)
        .for_mu_p(mu_p)
        .drawn_by(Model::MuOfI);
    let mu_s = (fit.converged() && se[0].is_finite()).then_some((fit.params[0], se[0]));
    (mu_s, ef)
}

pub(super) fn fit_phi_of_i(
    settings: &CampaignFitSettings,
    mu_p: f64,
    g: &[Row],
    label: &str,
) -> (Option<(f64, f64)>, Vec<EquationFit>) {
    let paper = &settings.paper;
    let label_fixed = format!("{label} alpha=1");
    if g.len() < settings.min_points_per_mu_p {
        let reason = format!(
            "{} points < {} needed",
            g.len(),
            settings.min_points_per_mu_p
        );
        return (
            None,
            vec![
                skipped(Group::PhiOfI, &label_fixed, EQ_PHI_I, g.len(), reason)
                    .for_mu_p(mu_p)
                    .drawn_by(Model::PhiOfI { alpha_free: false }),
            ],
        );
    }
    let y: Vec<f64> = g.iter().map(|r| r.phi.mean).collect();
    let sig = weights(&g.iter().map(|r| r.phi.se).collect::<Vec<_>>());
    let x: Vec<f64> = g.iter().map(|r| r.i.mean).collect();
    let model = |p: &[f64], k: usize| models::phi_of_i(x[k], p[0], p[1], p[2]);
    let (_, ymax) = min_max(y.iter().copied());
    let paper_phi_m = models::phi_m_of_mu_p(mu_p, paper.phi_1, paper.delta_phi, paper.mu_0);
    let mut out = Vec::new();
    let mut result = None;
    let mut run = |alpha_free: bool, label: &str| -> Option<(f64, f64)> {
        let starts: Vec<Vec<Parameter>> = [0.1, 1.0]
            .iter()
            .map(|b| {
                vec![
                    Parameter::bounded("phi_m", ymax.clamp(0.0, 1.0), 0.0, 1.0),
                    Parameter::bounded("beta_phi", *b, 0.0, 1e3),
                    if alpha_free {
                        Parameter::bounded("alpha", 1.0, 0.05, 5.0)
                    } else {
                        Parameter::fixed("alpha", 1.0)
                    },
                ]
            })
            .collect();
        let fit = best_of_starts(settings, &y, sig.as_deref(), &model, &starts);
        let se = ses(&fit, sig.is_some());
        let params = vec![
            plain(&fit, &se, 0, Some(paper_phi_m)),
            plain(&fit, &se, 1, None),
            plain(&fit, &se, 2, Some(paper.alpha_phi_of_i)),
        ];
        let note = "paper phi_m = its Eq. 4 at this mu_p";
        out.push(
            equation_fit(
                Group::PhiOfI,
                label,
                EQ_PHI_I,
                &fit,
                params,
                sig.is_some(),
                note,
            )
            .for_mu_p(mu_p)
            .drawn_by(Model::PhiOfI { alpha_free }),
        );
        (fit.converged() && se[0].is_finite()).then_some((fit.params[0], se[0]))
    };
    if g.len() >= settings.min_points_alpha_free {
        result = run(true, label);
    }
    let fixed = run(false, &label_fixed);
    if result.is_none() {
        result = fixed;
    }
    (result, out)
}
