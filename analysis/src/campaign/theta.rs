//! The granular-temperature and coordination scalings: Θ(I), collapses against M, the
//! liquid transition in Θ, and Z_c against φ_NR. Every fit here is in group `theta`, one
//! function per fit, each through [`fit_group`].

use crate::fit::{LmFit, Parameter};
use crate::fits::{label, mu_p_label, same_mu_p, EquationFit, Group, Model};
use crate::models;

use super::common::*;
use super::{of_mu_p, CampaignFitSettings, PerMuP, Row};

/// What every Θ fit reads: the settings, the rows by μ_p, the per-μ_p μ_s and φ_m, and the
/// (μ_fl, β) of M.
struct ThetaInputs<'a> {
    settings: &'a CampaignFitSettings,
    groups: &'a [(f64, Vec<Row>)],
    per: &'a [PerMuP],
    mu_fl: f64,
    beta: f64,
}

impl ThetaInputs<'_> {
    fn all(&self) -> impl Iterator<Item = &Row> {
        self.groups.iter().flat_map(|(_, g)| g.iter())
    }

    fn with_theta(&self) -> impl Iterator<Item = &Row> {
        self.all().filter(|r| has_theta(r))
    }

    fn m_of(&self, r: &Row) -> f64 {
        models::frictional_number(r.i.mean, r.mu_p, self.mu_fl, self.beta)
    }

    fn m_text(&self) -> String {
        format!("M with mu_fl = {}, beta = {}", self.mu_fl, self.beta)
    }

    fn mu_s_of(&self, mu_p: f64) -> Option<(f64, f64)> {
        of_mu_p(self.per, mu_p).and_then(|q| q.mu_s)
    }

    fn phi_m_of(&self, mu_p: f64) -> Option<(f64, f64)> {
        of_mu_p(self.per, mu_p).and_then(|q| q.phi_m)
    }
}

fn has_theta(r: &Row) -> bool {
    finite(&r.theta) && r.theta.mean > 0.0
}

/// Every Θ and Z_c fit, in the fit stage's order.
pub(super) fn fit_theta(
    settings: &CampaignFitSettings,
    groups: &[(f64, Vec<Row>)],
    per: &[PerMuP],
    mu_fl: f64,
    beta: f64,
) -> Vec<EquationFit> {
    let inp = ThetaInputs {
        settings,
        groups,
        per,
        mu_fl,
        beta,
    };
    let mut out: Vec<EquationFit> = groups
        .iter()
        .map(|(mu_p, g)| theta_of_i(&inp, *mu_p, g))
        .collect();
    out.push(mu_ratio_theta_vs_m(&inp));
    out.push(zc_theta_vs_m(&inp));
    out.push(inv_phi_s_transition(&inp));
    out.push(inv_phi_transition(&inp));
    out.push(zc_collapse(&inp, true));
    out.push(zc_collapse(&inp, false));
    out
}

/// The one shape of every Θ fit: with fewer than `min` points a skip entry (`short` says
/// why), otherwise the fit; either way drawn by `model` when it is one curve.
#[allow(clippy::too_many_arguments)]
fn fit_group(
    label: &str,
    equation: &str,
    model: Option<Model>,
    n: usize,
    min: usize,
    short: impl FnOnce() -> String,
    fit: impl FnOnce() -> EquationFit,
) -> EquationFit {
    let f = if n < min {
        skipped(Group::Theta, label, equation, n, short())
    } else {
        fit()
    };
    match model {
        Some(m) => f.drawn_by(m),
        None => f,
    }
}

/// Fit ln y = ln c + k ln x (a power law) with σ_ln given.
fn log_power_law(
    settings: &CampaignFitSettings,
    x: &[f64],
    y_ln: &[f64],
    sig_ln: &[f64],
    names: [&str; 2],
) -> (LmFit, bool) {
    let w = weights(sig_ln);
    let model = |p: &[f64], k: usize| p[0] + p[1] * x[k].ln();
    let start = vec![
        Parameter::free(names[0], y_ln.iter().sum::<f64>() / y_ln.len() as f64),
        Parameter::bounded(names[1], 1.0, -20.0, 20.0),
    ];
    (
        fit_points(settings, y_ln, w.as_deref(), &model, &start),
        w.is_some(),
    )
}

/// Starts of a transition's ln position spread over the data's range (5 interior points).
fn ln_transition_starts(lo: f64, hi: f64) -> impl Iterator<Item = f64> {
    (1..6).map(move |q| lo.ln() + (hi.ln() - lo.ln()) * q as f64 / 6.0)
}

/// Θ = c I^ξ for one μ_p.
fn theta_of_i(inp: &ThetaInputs, mu_p: f64, g: &[Row]) -> EquationFit {
    let (settings, paper) = (inp.settings, &inp.settings.paper);
    let label = format!("xi {}", mu_p_label(mu_p));
    let eq = "Theta = c I^xi (fitted as ln Theta)";
    let pts: Vec<&Row> = g.iter().filter(|r| has_theta(r)).collect();
    let short = || format!("{} points with Theta > 0 (< 3)", pts.len());
    let fit = fit_group(&label, eq, None, pts.len(), 3, short, || {
        let x: Vec<f64> = pts.iter().map(|r| r.i.mean).collect();
        let y: Vec<f64> = pts.iter().map(|r| r.theta.mean.ln()).collect();
        let s: Vec<f64> = pts.iter().map(|r| r.theta.se / r.theta.mean).collect();
        let (fit, weighted) = log_power_law(settings, &x, &y, &s, ["ln_c", "xi"]);
        let se = ses(&fit, weighted);
        let paper_xi = if same_mu_p(mu_p, 1e-5) {
            Some(paper.xi_at_mu_p_1e_5)
        } else if same_mu_p(mu_p, 0.4) {
            Some(paper.xi_at_mu_p_0_4)
        } else {
            None
        };
        let params = vec![
            exp_param("c", &fit, &se, 0, None),
            plain(&fit, &se, 1, paper_xi),
        ];
        equation_fit(Group::Theta, &label, eq, &fit, params, weighted, "")
    });
    fit.for_mu_p(mu_p).drawn_by(Model::ThetaOfI)
}

/// (μ_eff/μ_s) Θ^0.5 = c M^k.
fn mu_ratio_theta_vs_m(inp: &ThetaInputs) -> EquationFit {
    let label = label::MU_RATIO_THETA_VS_M;
    let eq = format!(
        "(mu_eff/mu_s) Theta^0.5 = c M^k (fitted in log space), {}",
        inp.m_text()
    );
    let pts: Vec<(f64, f64, f64)> = inp
        .with_theta()
        .filter_map(|r| {
            let (ms, _) = inp.mu_s_of(r.mu_p)?;
            let v = r.mu.mean / ms * r.theta.mean.sqrt();
            let s =
                ((r.mu.se / r.mu.mean).powi(2) + (0.5 * r.theta.se / r.theta.mean).powi(2)).sqrt();
            (v > 0.0).then_some((inp.m_of(r), v.ln(), s))
        })
        .collect();
    let short = || format!("{} points (< 3)", pts.len());
    fit_group(
        label,
        &eq,
        Some(Model::PowerLaw),
        pts.len(),
        3,
        short,
        || {
            let (x, y, s) = columns(&pts);
            let (fit, weighted) = log_power_law(inp.settings, &x, &y, &s, ["ln_c", "k"]);
            let se = ses(&fit, weighted);
            let params = vec![
                exp_param("c", &fit, &se, 0, None),
                plain(&fit, &se, 1, None),
                measure("theta_exponent", 0.5),
            ];
            let note = "collapse measure: reduced chi2";
            equation_fit(Group::Theta, label, &eq, &fit, params, weighted, note)
        },
    )
}

/// Z_c Θ^0.5 against M: a smoothly broken power law of fixed width in ln M.
fn zc_theta_vs_m(inp: &ThetaInputs) -> EquationFit {
    let (settings, paper) = (inp.settings, &inp.settings.paper);
    let label = label::ZC_THETA_VS_M;
    let wdt = settings.transition_width_ln;
    let eq = format!(
        "ln(Z_c Theta^0.5) = smoothly broken power law in M (slopes k1, k2, transition M_t, width {wdt} in ln M), {}",
        inp.m_text()
    );
    let pts: Vec<(f64, f64, f64)> = inp
        .with_theta()
        .filter(|r| finite(&r.z_c) && r.z_c.mean > 0.0)
        .map(|r| {
            let v = r.z_c.mean * r.theta.mean.sqrt();
            let s = ((r.z_c.se / r.z_c.mean).powi(2) + (0.5 * r.theta.se / r.theta.mean).powi(2))
                .sqrt();
            (inp.m_of(r), v.ln(), s)
        })
        .collect();
    let short = || format!("{} points (< 6)", pts.len());
    fit_group(
        label,
        &eq,
        Some(Model::BrokenPowerLaw),
        pts.len(),
        6,
        short,
        || {
            let (x, y, s) = columns(&pts);
            let w = weights(&s);
            let model = |p: &[f64], k: usize| {
                models::broken_power_law_ln(x[k], p[0], p[1], p[2], p[3], wdt)
            };
            let (xlo, xhi) = min_max(x.iter().copied());
            let ymean = y.iter().sum::<f64>() / y.len() as f64;
            let starts: Vec<Vec<Parameter>> = ln_transition_starts(xlo, xhi)
                .map(|lt| {
                    vec![
                        Parameter::free("ln_y_t", ymean),
                        Parameter::bounded("k1", 0.5, -20.0, 20.0),
                        Parameter::bounded("k2", 1.5, -20.0, 20.0),
                        Parameter::bounded("ln_M_t", lt, xlo.ln(), xhi.ln()),
                    ]
                })
                .collect();
            let fit = best_of_starts(settings, &y, w.as_deref(), &model, &starts);
            let se = ses(&fit, w.is_some());
            let params = vec![
                plain(&fit, &se, 1, None),
                plain(&fit, &se, 2, None),
                exp_param("M_t", &fit, &se, 3, Some(paper.zc_theta_vs_m_transition)),
                exp_param("y_t", &fit, &se, 0, None),
                measure("width_ln", wdt),
            ];
            let note = "M_t confined to the data's M range";
            equation_fit(Group::Theta, label, &eq, &fit, params, w.is_some(), note)
        },
    )
}

/// 1/φ_s = y0(μ_p) (1 + Θ/Θ_t)^k: one plateau per μ_p, a shared transition (not a single
/// curve, so no model: the figures draw Θ_t).
fn inv_phi_s_transition(inp: &ThetaInputs) -> EquationFit {
    let (settings, paper) = (inp.settings, &inp.settings.paper);
    let label = label::INV_PHI_S_TRANSITION;
    let eq =
        "1/phi_s = y0(mu_p) (1 + Theta/Theta_t)^k, one plateau y0 per mu_p, shared Theta_t and k";
    let pts: Vec<(Row, f64)> = inp
        .with_theta()
        .filter(|r| r.phi.mean > 0.0)
        .map(|r| (*r, 1.0 / r.phi.mean))
        .collect();
    let (gi, _) = group_indices(&pts);
    let n_groups = gi.last().map_or(0, |g| g + 1);
    let short = || {
        format!(
            "{} points over {n_groups} mu_p (need >= mu_p values + 4)",
            pts.len()
        )
    };
    fit_group(label, eq, None, pts.len(), n_groups + 4, short, || {
        let x: Vec<f64> = pts.iter().map(|t| t.0.theta.mean).collect();
        let y: Vec<f64> = pts.iter().map(|t| t.1).collect();
        let w = weights(
            &pts.iter()
                .map(|t| t.0.phi.se * t.1 * t.1)
                .collect::<Vec<_>>(),
        );
        let model =
            |p: &[f64], k: usize| models::plateau_transition(x[k], p[2 + gi[k]], p[0].exp(), p[1]);
        let (xlo, xhi) = min_max(x.iter().copied());
        let mut y0 = vec![f64::INFINITY; n_groups];
        for (k, v) in y.iter().enumerate() {
            y0[gi[k]] = y0[gi[k]].min(*v);
        }
        let starts: Vec<Vec<Parameter>> = ln_transition_starts(xlo, xhi)
            .map(|lt| {
                let mut v = vec![
                    Parameter::bounded("ln_theta_t", lt, xlo.ln() - 5.0, xhi.ln() + 5.0),
                    Parameter::bounded("k", 0.2, -20.0, 20.0),
                ];
                for (g, y0g) in y0.iter().enumerate() {
                    v.push(Parameter::bounded(&format!("y0[{g}]"), *y0g, 0.0, 1e3));
                }
                v
            })
            .collect();
        let fit = best_of_starts(settings, &y, w.as_deref(), &model, &starts);
        let se = ses(&fit, w.is_some());
        let params = vec![
            exp_param("theta_t", &fit, &se, 0, Some(paper.liquid_transition_theta)),
            plain(&fit, &se, 1, None),
        ];
        let note = "plateaus y0 per mu_p fitted, not reported";
        equation_fit(Group::Theta, label, eq, &fit, params, w.is_some(), note)
    })
}

/// 1/(φ_J + φ_s − φ_m) = y0 (1 + Θ/Θ_t)^k.
fn inv_phi_transition(inp: &ThetaInputs) -> EquationFit {
    let (settings, paper) = (inp.settings, &inp.settings.paper);
    let label = label::INV_PHI_TRANSITION;
    let eq = format!(
        "1/(phi_J + phi_s - phi_m) = y0 (1 + Theta/Theta_t)^k, phi_J = {}",
        settings.phi_j
    );
    let pts: Vec<(f64, f64, f64)> = inp
        .with_theta()
        .filter_map(|r| {
            let (pm, _) = inp.phi_m_of(r.mu_p)?;
            let d = settings.phi_j + r.phi.mean - pm;
            (d > 0.0).then(|| (r.theta.mean, 1.0 / d, r.phi.se / (d * d)))
        })
        .collect();
    let short = || format!("{} points (< 5)", pts.len());
    fit_group(
        label,
        &eq,
        Some(Model::PlateauTransition),
        pts.len(),
        5,
        short,
        || {
            let (x, y, s) = columns(&pts);
            let w = weights(&s);
            let model =
                |p: &[f64], k: usize| models::plateau_transition(x[k], p[0], p[1].exp(), p[2]);
            let (ylo, _) = min_max(y.iter().copied());
            let (xlo, xhi) = min_max(x.iter().copied());
            let starts: Vec<Vec<Parameter>> = ln_transition_starts(xlo, xhi)
                .map(|lt| {
                    vec![
                        Parameter::bounded("y0", ylo, 0.0, 1e3),
                        Parameter::bounded("ln_theta_t", lt, xlo.ln() - 5.0, xhi.ln() + 5.0),
                        Parameter::bounded("k", 0.2, -20.0, 20.0),
                    ]
                })
                .collect();
            let fit = best_of_starts(settings, &y, w.as_deref(), &model, &starts);
            let se = ses(&fit, w.is_some());
            let params = vec![
                plain(&fit, &se, 0, None),
                exp_param("theta_t", &fit, &se, 1, Some(paper.liquid_transition_theta)),
                plain(&fit, &se, 2, None),
            ];
            let note = "phi_m per mu_p from phi_s(I) fits";
            equation_fit(Group::Theta, label, &eq, &fit, params, w.is_some(), note)
        },
    )
}

/// Z_c against φ_NR (`use_nr`) or against φ_s for contrast: one quadratic through all cases.
fn zc_collapse(inp: &ThetaInputs, use_nr: bool) -> EquationFit {
    let (label, eq) = if use_nr {
        (
            label::ZC_VS_PHI_NR,
            "Z_c = a + b phi_NR + c phi_NR^2 through all cases; collapse measure = reduced chi2",
        )
    } else {
        (
            label::ZC_VS_PHI_S,
            "Z_c = a + b phi_s + c phi_s^2 through all cases; collapse measure = reduced chi2",
        )
    };
    let pts: Vec<(f64, f64, f64)> = inp
        .all()
        .filter(|r| finite(&r.z_c) && (!use_nr || finite(&r.phi_nr)))
        .map(|r| {
            let x = if use_nr { r.phi_nr.mean } else { r.phi.mean };
            (x, r.z_c.mean, r.z_c.se)
        })
        .collect();
    let short = || format!("{} points (< 5)", pts.len());
    fit_group(
        label,
        eq,
        Some(Model::Quadratic),
        pts.len(),
        5,
        short,
        || {
            let (xlo, xhi) = min_max(pts.iter().map(|t| t.0));
            let xc = 0.5 * (xlo + xhi);
            let x: Vec<f64> = pts.iter().map(|t| t.0 - xc).collect();
            let y: Vec<f64> = pts.iter().map(|t| t.1).collect();
            let w = weights(&pts.iter().map(|t| t.2).collect::<Vec<_>>());
            let model = |p: &[f64], k: usize| p[0] + p[1] * x[k] + p[2] * x[k] * x[k];
            let start = vec![
                Parameter::free("a", y.iter().sum::<f64>() / y.len() as f64),
                Parameter::free("b", 0.0),
                Parameter::free("c", 0.0),
            ];
            let fit = fit_points(inp.settings, &y, w.as_deref(), &model, &start);
            let se = ses(&fit, w.is_some());
            let params = vec![
                plain(&fit, &se, 0, None),
                plain(&fit, &se, 1, None),
                plain(&fit, &se, 2, None),
                measure("x_centre", xc),
                measure("collapse_measure", fit.reduced_chi2),
            ];
            let note = "polynomial in (x - x_centre)";
            equation_fit(Group::Theta, label, eq, &fit, params, w.is_some(), note)
        },
    )
}
