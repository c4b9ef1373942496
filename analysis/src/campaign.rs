//! The fit stage: every equation of the paper refitted to a campaign's per-case rows.
//!
//! [`campaign_fits`] reads the observe stage's [`ObservedCase`] rows and returns a
//! [`CampaignFits`] whose groups are the section names of `shared/reference/paper.toml`
//! (`mu_of_I`, `phi_of_I`, `mu_s_of_mu_p`, `phi_m_of_mu_p`, `frictional_number`, `mu_of_M`,
//! `phi_of_M`, `viscosity`, `theta`) plus an `input` group that counts the rows used.
//!
//! Choices (each one is also written into the fit's equation or status text):
//! - Rows with `trusted == false` are excluded, and so is a row for a fit whose inputs are not
//!   finite (μ_p ≤ 0, I ≤ 0, NaN means). The counts are in the `input` group.
//! - I is the nominal U_w/H inertial number unless [`CampaignFitSettings::inertial_number`] says
//!   bulk.
//! - Weights are 1/se² of the fitted quantity when every point has a positive finite se;
//!   otherwise the fit is unweighted (said in its status). Standard errors are
//!   [`LmFit::se_conservative`] for weighted fits (absolute, inflated by √χ²_ν when the model
//!   misfits beyond the quoted errors) and [`LmFit::se_scaled`] for unweighted ones.
//! - R² is the ordinary (unweighted) coefficient of determination, comparable to the paper's (for
//!   a fit done in log space it is the R² of ln y).
//! - Group `theta` gathers the fits of the paper's granular-temperature and coordination sections
//!   (paper.toml `granular_temperature`, `coordination`), whose paper values it attaches.
//! - Output order: `input`, then the groups in the order above, per-μ_p fits by ascending μ_p.
//! - Bounds keep parameters physical: transition scales (I_0, μ_0, M_0, Θ_t) > 0, amplitudes
//!   (Δμ, Δφ, Δμ_m, β_φ, β) ≥ 0, solid fractions in [0, 1], exponents within ±20. A parameter
//!   that ends on a bound is named in the status.
//! - μ_s(μ_p) and φ_m(μ_p) used downstream (Eqs. 3, 4, 8, 9, Θ) are the per-μ_p fits of Eq. 1 and
//!   of φ_s(I) (α free when the μ_p has enough points and that fit converged, else α = 1).
//! - Frictional number: with M_0 free, Eq. 8a depends on μ_fl and β only through
//!   M_0√(μ_fl + βμ_p), so only β/μ_fl is identifiable; μ_fl is held at
//!   [`CampaignFitSettings::mu_fl`] (the paper's 0.1) and β is fitted. The collapse measure is the
//!   reduced χ² of a single Eq. 8a curve through every case (μ_eff − μ_s against M, weights from
//!   se(μ_eff)). By default the per-μ_p μ_s are refitted jointly with that curve
//!   ([`CampaignFitSettings::joint_offsets`]), so their uncertainty enters the errors of β, M_0
//!   and Δμ_m (holding them at the Eq. 1 values, the paper's two-step way, under-states those
//!   errors by ~1.5× on synthetic campaigns); the same holds for φ_m in Eq. 8b.
//! - Viscosity: η* = τ/(γ̇ d̄ √(ρσ_n)) = μ_eff/I (dimensionless; η_eff = τ/γ̇ in Pa·s divided by the
//!   inertial scale d̄√(ρσ_n)), fitted in log space (ln η* is linear in ln A and ζ for both forms),
//!   against φ_s/φ_m with φ_m from the per-μ_p φ_s(I) fit. Both forms are fitted on the cases with
//!   φ_s/φ_m < 1 (where the diverging form is defined); the verdict compares their reduced χ².
//! - Θ fits are in log space (power laws): Θ = c I^ξ per μ_p; (μ_eff/μ_s)Θ^0.5 = c M^k;
//!   Z_cΘ^0.5 against M as a smoothly broken power law with transition M_t;
//!   1/(φ_J + φ_s − φ_m) = y_0(1 + Θ/Θ_t)^k for the metastable-to-liquid transition Θ_t; the
//!   Z_c(φ_NR) collapse is measured by the reduced χ² of one quadratic through all cases,
//!   reported beside the same measure for Z_c(φ_s).

use crate::case::{Estimate, ObservedCase};
use crate::fit::{levenberg_marquardt, LeastSquares, LmFit, LmOptions, LmOutcome, Parameter};
use crate::fits::{CampaignFits, EquationFit, FitStatus, FittedParam};
use crate::models;

/// Which inertial number the fits use.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum InertialNumberSource {
    /// I from the nominal shear rate U_w/H (the paper's).
    Nominal,
    /// I from the bulk velocity-profile slope.
    Bulk,
}

pub use crate::paper::PaperValues;

/// Settings of the fit stage.
#[derive(Clone, Debug, PartialEq)]
pub struct CampaignFitSettings {
    /// Which I the fits use.
    pub inertial_number: InertialNumberSource,
    /// Levenberg–Marquardt options.
    pub lm: LmOptions,
    /// Fewest points for a per-μ_p fit of Eq. 1 or φ_s(I) with α = 1 (3 parameters).
    pub min_points_per_mu_p: usize,
    /// Fewest points for a per-μ_p φ_s(I) fit with α free.
    pub min_points_alpha_free: usize,
    /// Fewest μ_p values for Eqs. 3 and 4.
    pub min_mu_p_values: usize,
    /// μ_fl held in the frictional-number collapse (only β/μ_fl is identifiable).
    pub mu_fl: f64,
    /// φ_J held in Eq. 8b and in 1/(φ_J + φ_s − φ_m).
    pub phi_j: f64,
    /// Transition width (in ln M) of the broken power law of Z_cΘ^0.5 against M.
    pub transition_width_ln: f64,
    /// Eq. 8 fits (and the collapse) refit the per-μ_p offsets μ_s and φ_m jointly with the
    /// curve (true: their uncertainty enters the errors of β, M_0, Δμ_m, …) instead of holding
    /// them at the per-μ_p Eq. 1 / φ_s(I) fits (false: the paper's two-step procedure).
    pub joint_offsets: bool,
    /// The paper's values attached to the parameters.
    pub paper: PaperValues,
}

impl Default for CampaignFitSettings {
    fn default() -> Self {
        Self {
            inertial_number: InertialNumberSource::Nominal,
            lm: LmOptions::default(),
            min_points_per_mu_p: 4,
            min_points_alpha_free: 6,
            min_mu_p_values: 4,
            mu_fl: 0.1,
            phi_j: 0.634,
            transition_width_ln: 0.25,
            joint_offsets: true,
            paper: PaperValues::default(),
        }
    }
}

/// The label of a per-μ_p fit (`mu_p=0.1`, `mu_p=0.00001`: shortest round-trip decimal).
pub fn mu_p_label(mu_p: f64) -> String {
    format!("mu_p={mu_p}")
}

/// The fit of `group` with `label`, if present.
pub fn find_fit<'a>(fits: &'a CampaignFits, group: &str, label: &str) -> Option<&'a EquationFit> {
    fits.fits
        .iter()
        .find(|f| f.group == group && f.label == label)
}

/// The value of parameter `name` of a fit, if present.
pub fn param_value(fit: &EquationFit, name: &str) -> Option<f64> {
    fit.params.iter().find(|p| p.name == name).map(|p| p.value)
}

/// The (μ_fl, β) of the best collapse, if that fit converged.
pub fn best_frictional_number(fits: &CampaignFits) -> Option<(f64, f64)> {
    let f = find_fit(fits, "frictional_number", "best_collapse")?;
    if !matches!(f.status, FitStatus::Converged(_)) {
        return None;
    }
    Some((param_value(f, "mu_fl")?, param_value(f, "beta")?))
}

/// The μ_s of `mu_p` used downstream: the per-μ_p Eq. 1 fit's, when it converged.
pub fn fitted_mu_s(fits: &CampaignFits, mu_p: f64) -> Option<f64> {
    converged_param(find_fit(fits, "mu_of_I", &mu_p_label(mu_p))?, "mu_s")
}

/// A parameter of a converged fit with a finite standard error (the rule the fit stage uses for
/// the values it passes on).
fn converged_param(f: &EquationFit, name: &str) -> Option<f64> {
    if !matches!(f.status, FitStatus::Converged(_)) {
        return None;
    }
    let p = f.params.iter().find(|p| p.name == name)?;
    p.se.is_finite().then_some(p.value)
}

/// The φ_m of `mu_p` used downstream: the α-free φ_s(I) fit's when it converged, else the
/// α = 1 fit's.
pub fn fitted_phi_m(fits: &CampaignFits, mu_p: f64) -> Option<f64> {
    let label = mu_p_label(mu_p);
    for l in [label.clone(), format!("{label} alpha=1")] {
        if let Some(v) = find_fit(fits, "phi_of_I", &l).and_then(|f| converged_param(f, "phi_m")) {
            return Some(v);
        }
    }
    None
}

/// The (μ_fl, β) that the Θ fits used for M: the best collapse, or the paper's when that fit
/// did not converge.
pub fn frictional_number_used(fits: &CampaignFits, paper: &PaperValues) -> (f64, f64) {
    best_frictional_number(fits).unwrap_or((paper.mu_fl, paper.beta))
}

/// One usable case, reduced to what the fits read.
#[derive(Clone, Copy, Debug)]
struct Row {
    mu_p: f64,
    i: Estimate,
    mu: Estimate,
    phi: Estimate,
    theta: Estimate,
    z_c: Estimate,
    phi_nr: Estimate,
}

/// Per-μ_p results that later fits read.
#[derive(Clone, Copy, Debug)]
struct PerMuP {
    mu_p: f64,
    mu_s: Option<(f64, f64)>,
    phi_m: Option<(f64, f64)>,
}

fn finite(e: &Estimate) -> bool {
    e.mean.is_finite()
}

/// Weights when every σ is positive and finite.
fn weights(sig: &[f64]) -> Option<Vec<f64>> {
    if !sig.is_empty() && sig.iter().all(|s| s.is_finite() && *s > 0.0) {
        Some(sig.to_vec())
    } else {
        None
    }
}

fn fit_points(
    settings: &CampaignFitSettings,
    y: &[f64],
    sigma: Option<&[f64]>,
    model: &dyn Fn(&[f64], usize) -> f64,
    params: &[Parameter],
) -> LmFit {
    let problem = LeastSquares {
        y,
        sigma,
        model,
        gradient: None,
    };
    levenberg_marquardt(&problem, params, &settings.lm)
}

/// Fit from several starts; keep the converged fit of lowest χ² (or the lowest χ² if none).
fn best_of_starts(
    settings: &CampaignFitSettings,
    y: &[f64],
    sigma: Option<&[f64]>,
    model: &dyn Fn(&[f64], usize) -> f64,
    starts: &[Vec<Parameter>],
) -> LmFit {
    let mut best: Option<LmFit> = None;
    for s in starts {
        let f = fit_points(settings, y, sigma, model, s);
        let better = match &best {
            None => true,
            Some(b) => match (f.converged(), b.converged()) {
                (true, false) => true,
                (false, true) => false,
                _ => f.chi2 < b.chi2,
            },
        };
        if better {
            best = Some(f);
        }
    }
    // No start at all: an empty parameter list, which the fitter reports as invalid.
    best.unwrap_or_else(|| fit_points(settings, y, sigma, model, &[]))
}

fn skipped(group: &str, label: &str, equation: &str, n: usize, reason: String) -> EquationFit {
    EquationFit {
        group: group.to_string(),
        label: label.to_string(),
        equation: equation.to_string(),
        params: Vec::new(),
        r_squared: f64::NAN,
        reduced_chi2: f64::NAN,
        n_points: n,
        status: FitStatus::Skipped(reason),
    }
}

fn status_of(fit: &LmFit, weighted: bool, note: &str) -> FitStatus {
    let w = if weighted {
        "weights 1/se^2"
    } else {
        "unweighted (some se missing)"
    };
    let bound: Vec<&str> = (0..fit.params.len())
        .filter(|&j| fit.at_bound[j])
        .map(|j| fit.names[j].as_str())
        .collect();
    let bound_note = if bound.is_empty() {
        String::new()
    } else {
        format!("; at bound: {}", bound.join(", "))
    };
    let extra = if note.is_empty() {
        String::new()
    } else {
        format!("; {note}")
    };
    match &fit.outcome {
        LmOutcome::Converged(t) => {
            FitStatus::Converged(format!("{}; {w}{bound_note}{extra}", t.describe()))
        }
        LmOutcome::MaxIterations => {
            FitStatus::NotConverged(format!("iteration limit reached; {w}{bound_note}{extra}"))
        }
        LmOutcome::Stalled(r) => FitStatus::NotConverged(format!("{r}; {w}{extra}")),
        LmOutcome::Invalid(r) => FitStatus::Skipped(format!("invalid problem: {r}")),
    }
}

/// Standard errors by the module's convention.
fn ses(fit: &LmFit, weighted: bool) -> Vec<f64> {
    if weighted {
        fit.se_conservative()
    } else {
        fit.se_scaled()
    }
}

/// A parameter reported as it was fitted.
fn plain(fit: &LmFit, se: &[f64], j: usize, paper: Option<f64>) -> FittedParam {
    FittedParam {
        name: fit.names[j].clone(),
        value: fit.params[j],
        se: se[j],
        paper,
    }
}

/// A parameter fitted as ln v, reported as v (se by the delta method).
fn exp_param(name: &str, fit: &LmFit, se: &[f64], j: usize, paper: Option<f64>) -> FittedParam {
    let v = fit.params[j].exp();
    FittedParam {
        name: name.to_string(),
        value: v,
        se: v * se[j],
        paper,
    }
}

fn measure(name: &str, value: f64) -> FittedParam {
    FittedParam {
        name: name.to_string(),
        value,
        se: f64::NAN,
        paper: None,
    }
}

#[allow(clippy::too_many_arguments)]
fn equation_fit(
    group: &str,
    label: &str,
    equation: &str,
    fit: &LmFit,
    params: Vec<FittedParam>,
    weighted: bool,
    note: &str,
) -> EquationFit {
    EquationFit {
        group: group.to_string(),
        label: label.to_string(),
        equation: equation.to_string(),
        params,
        r_squared: fit.r_squared,
        reduced_chi2: fit.reduced_chi2,
        n_points: fit.n_points,
        status: status_of(fit, weighted, note),
    }
}

/// Whether two μ_p values are the same state parameter: equal to 1e-9 relative (they reach
/// the fit, the figures and the paper's tables through labels and Parquet, exactly or as a
/// printed decimal; distinct manifest values differ far more). The one test everyone uses.
pub fn same_mu_p(a: f64, b: f64) -> bool {
    a == b || (a - b).abs() <= 1e-9 * a.abs().max(b.abs())
}

fn close_to(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-9 * b.abs()
}

fn min_max(v: impl Iterator<Item = f64>) -> (f64, f64) {
    v.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), x| {
        (lo.min(x), hi.max(x))
    })
}

/// Refit every equation of the paper to a campaign's rows (see the module documentation).
pub fn campaign_fits(rows: &[ObservedCase], settings: &CampaignFitSettings) -> CampaignFits {
    let mut out = Vec::new();
    // ---- input selection
    let mut untrusted = 0usize;
    let mut not_finite = 0usize;
    let mut data: Vec<Row> = Vec::new();
    for c in rows {
        if !c.trusted {
            untrusted += 1;
            continue;
        }
        let i = match settings.inertial_number {
            InertialNumberSource::Nominal => c.inertial_number,
            InertialNumberSource::Bulk => c.inertial_number_bulk,
        };
        let ok = c.mu_p.is_finite()
            && c.mu_p > 0.0
            && finite(&i)
            && i.mean > 0.0
            && finite(&c.mu_eff)
            && finite(&c.phi_s);
        if !ok {
            not_finite += 1;
            continue;
        }
        data.push(Row {
            mu_p: c.mu_p,
            i,
            mu: c.mu_eff,
            phi: c.phi_s,
            theta: c.theta,
            z_c: c.z_c,
            phi_nr: c.phi_nr,
        });
    }
    // Deterministic order: μ_p, then I.
    data.sort_by(|a, b| {
        a.mu_p
            .total_cmp(&b.mu_p)
            .then(a.i.mean.total_cmp(&b.i.mean))
    });
    let i_name = match settings.inertial_number {
        InertialNumberSource::Nominal => "nominal I = U_w d/(H sqrt(sigma_n/rho))",
        InertialNumberSource::Bulk => "bulk I from the velocity-profile slope",
    };
    out.push(EquationFit {
        group: "input".to_string(),
        label: String::new(),
        equation: format!("rows used by the fits ({i_name})"),
        params: vec![
            measure("rows_total", rows.len() as f64),
            measure("rows_used", data.len() as f64),
            measure("rows_excluded_untrusted", untrusted as f64),
            measure("rows_excluded_not_finite", not_finite as f64),
        ],
        r_squared: f64::NAN,
        reduced_chi2: f64::NAN,
        n_points: data.len(),
        status: FitStatus::Converged("selection".to_string()),
    });

    // ---- group by μ_p
    let mut groups: Vec<(f64, Vec<Row>)> = Vec::new();
    for r in &data {
        match groups.last_mut() {
            Some((m, v)) if same_mu_p(*m, r.mu_p) => v.push(*r),
            _ => groups.push((r.mu_p, vec![*r])),
        }
    }
    let paper = &settings.paper;
    let mut per: Vec<PerMuP> = Vec::new();
    let mut mu_of_i_fits = Vec::new();
    let mut phi_of_i_fits = Vec::new();
    for (mu_p, g) in &groups {
        let label = mu_p_label(*mu_p);
        let (mu_s, f1) = fit_mu_of_i(settings, *mu_p, g, &label);
        mu_of_i_fits.push(f1);
        let (phi_m, f2) = fit_phi_of_i(settings, *mu_p, g, &label);
        phi_of_i_fits.extend(f2);
        per.push(PerMuP {
            mu_p: *mu_p,
            mu_s,
            phi_m,
        });
    }
    if groups.is_empty() {
        mu_of_i_fits.push(skipped("mu_of_I", "", EQ1, 0, "no usable rows".to_string()));
        phi_of_i_fits.push(skipped(
            "phi_of_I",
            "",
            EQ_PHI_I,
            0,
            "no usable rows".to_string(),
        ));
    }
    out.extend(mu_of_i_fits);
    out.extend(phi_of_i_fits);

    // ---- Eqs. 3 and 4
    out.extend(fit_eq3_eq4(settings, &per));

    // ---- frictional number and Eq. 8
    let mu_s_of = |mu_p: f64| {
        per.iter()
            .find(|q| same_mu_p(q.mu_p, mu_p))
            .and_then(|q| q.mu_s)
    };
    let phi_m_of = |mu_p: f64| {
        per.iter()
            .find(|q| same_mu_p(q.mu_p, mu_p))
            .and_then(|q| q.phi_m)
    };
    let excess: Vec<(Row, f64)> = data
        .iter()
        .filter_map(|r| mu_s_of(r.mu_p).map(|(ms, _)| (*r, ms)))
        .collect();
    let deficit: Vec<(Row, f64)> = data
        .iter()
        .filter_map(|r| phi_m_of(r.mu_p).map(|(pm, _)| (*r, pm)))
        .collect();
    let (fn_fits, best_beta) = fit_frictional_number(settings, &excess, &deficit);
    out.extend(fn_fits);
    let mut m_choices = vec![("paper_M", paper.mu_fl, paper.beta)];
    if let Some(b) = best_beta {
        m_choices.insert(0, ("best_M", settings.mu_fl, b));
    }
    for (label, mu_fl, beta) in &m_choices {
        out.push(fit_mu_of_m(settings, &excess, label, *mu_fl, *beta));
    }
    for (label, mu_fl, beta) in &m_choices {
        out.push(fit_phi_of_m(settings, &deficit, label, *mu_fl, *beta));
    }

    // ---- Eq. 9
    let with_phi_m: Vec<(Row, f64)> = data
        .iter()
        .filter_map(|r| phi_m_of(r.mu_p).map(|(pm, _)| (*r, pm)))
        .collect();
    out.extend(fit_viscosity(settings, &with_phi_m));

    // ---- Θ, Z_c
    let (mu_fl_m, beta_m) = match best_beta {
        Some(b) => (settings.mu_fl, b),
        None => (paper.mu_fl, paper.beta),
    };
    out.extend(fit_theta(settings, &groups, &per, mu_fl_m, beta_m));
    CampaignFits { fits: out }
}

const EQ1: &str = "mu_eff = mu_s + (mu_1 - mu_s)/(1 + I0/I)   (Eq. 1)";
const EQ_PHI_I: &str = "phi_s = phi_m/(1 + beta_phi I^alpha)";

fn fit_mu_of_i(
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
        return (None, skipped("mu_of_I", label, EQ1, g.len(), reason));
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
    let ef = equation_fit("mu_of_I", label, EQ1, &fit, params, sig.is_some(), note);
    let mu_s = (fit.converged() && se[0].is_finite()).then_some((fit.params[0], se[0]));
    (mu_s, ef)
}

fn fit_phi_of_i(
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
            vec![skipped("phi_of_I", &label_fixed, EQ_PHI_I, g.len(), reason)],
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
        out.push(equation_fit(
            "phi_of_I",
            label,
            EQ_PHI_I,
            &fit,
            params,
            sig.is_some(),
            note,
        ));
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

/// (μ_p, (μ_s, se), (φ_m, se)) for a μ_p with both per-μ_p fits.
type JointPoint = (f64, (f64, f64), (f64, f64));

const EQ3: &str = "mu_s = mu_c + delta_mu/(1 + mu_0/mu_p)   (Eq. 3)";
const EQ4: &str = "phi_m = phi_1 - delta_phi/(1 + mu_0/mu_p)   (Eq. 4)";

fn fit_eq3_eq4(settings: &CampaignFitSettings, per: &[PerMuP]) -> Vec<EquationFit> {
    let paper = &settings.paper;
    let mut out = Vec::new();
    let s_pts: Vec<(f64, f64, f64)> = per
        .iter()
        .filter_map(|q| q.mu_s.map(|(v, e)| (q.mu_p, v, e)))
        .collect();
    let p_pts: Vec<(f64, f64, f64)> = per
        .iter()
        .filter_map(|q| q.phi_m.map(|(v, e)| (q.mu_p, v, e)))
        .collect();
    let both: Vec<JointPoint> = per
        .iter()
        .filter_map(|q| match (q.mu_s, q.phi_m) {
            (Some(a), Some(b)) => Some((q.mu_p, a, b)),
            _ => None,
        })
        .collect();
    let need = settings.min_mu_p_values;
    let mu0_starts = |pts: &[f64]| -> Vec<f64> {
        let (lo, hi) = min_max(pts.iter().copied());
        let mid = (lo * hi).sqrt();
        vec![mid, mid * 30.0, mid / 30.0, 0.1]
    };

    // Shared μ_0: joint fit of Eq. 3 and Eq. 4.
    let joint = if both.len() >= need {
        let n = both.len();
        let mut y = Vec::new();
        let mut sig = Vec::new();
        for (_, a, _) in &both {
            y.push(a.0);
            sig.push(a.1);
        }
        for (_, _, b) in &both {
            y.push(b.0);
            sig.push(b.1);
        }
        let mp: Vec<f64> = both.iter().map(|t| t.0).collect();
        let model = |p: &[f64], k: usize| {
            if k < n {
                models::mu_s_of_mu_p(mp[k], p[0], p[1], p[4])
            } else {
                models::phi_m_of_mu_p(mp[k - n], p[2], p[3], p[4])
            }
        };
        let (slo, shi) = min_max(both.iter().map(|t| t.1 .0));
        let (plo, phi) = min_max(both.iter().map(|t| t.2 .0));
        let starts: Vec<Vec<Parameter>> = mu0_starts(&mp)
            .into_iter()
            .map(|m0| {
                vec![
                    Parameter::bounded("mu_c", slo.clamp(0.0, 1.0), 0.0, 1.0),
                    Parameter::bounded("delta_mu", (shi - slo).clamp(0.0, 2.0), 0.0, 2.0),
                    Parameter::bounded("phi_1", phi.clamp(0.0, 1.0), 0.0, 1.0),
                    Parameter::bounded("delta_phi", (phi - plo).clamp(0.0, 1.0), 0.0, 1.0),
                    Parameter::bounded("mu_0", m0, 1e-9, 1e2),
                ]
            })
            .collect();
        let w = weights(&sig);
        let fit = best_of_starts(settings, &y, w.as_deref(), &model, &starts);
        Some((fit, w.is_some(), y, mp))
    } else {
        None
    };
    let joint_note = "joint fit of Eqs. 3 and 4 with one mu_0; reduced chi2 of the joint fit";
    // R² of one equation's half of the joint fit.
    let half_r2 = |fit: &LmFit, y: &[f64], mp: &[f64], first: bool| -> f64 {
        let n = mp.len();
        let ys = if first { &y[..n] } else { &y[n..] };
        let pred = |k: usize| {
            if first {
                models::mu_s_of_mu_p(mp[k], fit.params[0], fit.params[1], fit.params[4])
            } else {
                models::phi_m_of_mu_p(mp[k], fit.params[2], fit.params[3], fit.params[4])
            }
        };
        let mean = ys.iter().sum::<f64>() / n as f64;
        let (mut res, mut tot) = (0.0, 0.0);
        for (k, v) in ys.iter().enumerate() {
            res += (v - pred(k)) * (v - pred(k));
            tot += (v - mean) * (v - mean);
        }
        1.0 - res / tot
    };

    for (group, eq, pts, first) in [
        ("mu_s_of_mu_p", EQ3, &s_pts, true),
        ("phi_m_of_mu_p", EQ4, &p_pts, false),
    ] {
        // shared_mu0
        match &joint {
            Some((fit, weighted, y, mp)) => {
                let se = ses(fit, *weighted);
                let params = if first {
                    vec![
                        plain(fit, &se, 0, Some(paper.mu_c)),
                        plain(fit, &se, 1, Some(paper.delta_mu)),
                        plain(fit, &se, 4, Some(paper.mu_0)),
                    ]
                } else {
                    vec![
                        plain(fit, &se, 2, Some(paper.phi_1)),
                        plain(fit, &se, 3, Some(paper.delta_phi)),
                        plain(fit, &se, 4, Some(paper.mu_0)),
                    ]
                };
                let mut ef =
                    equation_fit(group, "shared_mu0", eq, fit, params, *weighted, joint_note);
                ef.r_squared = half_r2(fit, y, mp, first);
                ef.n_points = mp.len();
                out.push(ef);
            }
            None => out.push(skipped(
                group,
                "shared_mu0",
                eq,
                both.len(),
                format!(
                    "{} mu_p values with both mu_s and phi_m < {need} needed",
                    both.len()
                ),
            )),
        }
        // free_mu0
        if pts.len() < need {
            out.push(skipped(
                group,
                "free_mu0",
                eq,
                pts.len(),
                format!("{} mu_p values < {need} needed", pts.len()),
            ));
            continue;
        }
        let mp: Vec<f64> = pts.iter().map(|t| t.0).collect();
        let y: Vec<f64> = pts.iter().map(|t| t.1).collect();
        let w = weights(&pts.iter().map(|t| t.2).collect::<Vec<_>>());
        let (lo, hi) = min_max(y.iter().copied());
        let model = |p: &[f64], k: usize| {
            if first {
                models::mu_s_of_mu_p(mp[k], p[0], p[1], p[2])
            } else {
                models::phi_m_of_mu_p(mp[k], p[0], p[1], p[2])
            }
        };
        let starts: Vec<Vec<Parameter>> = mu0_starts(&mp)
            .into_iter()
            .map(|m0| {
                if first {
                    vec![
                        Parameter::bounded("mu_c", lo.clamp(0.0, 1.0), 0.0, 1.0),
                        Parameter::bounded("delta_mu", (hi - lo).clamp(0.0, 2.0), 0.0, 2.0),
                        Parameter::bounded("mu_0", m0, 1e-9, 1e2),
                    ]
                } else {
                    vec![
                        Parameter::bounded("phi_1", hi.clamp(0.0, 1.0), 0.0, 1.0),
                        Parameter::bounded("delta_phi", (hi - lo).clamp(0.0, 1.0), 0.0, 1.0),
                        Parameter::bounded("mu_0", m0, 1e-9, 1e2),
                    ]
                }
            })
            .collect();
        let fit = best_of_starts(settings, &y, w.as_deref(), &model, &starts);
        let se = ses(&fit, w.is_some());
        let pv = if first {
            [paper.mu_c, paper.delta_mu, paper.mu_0]
        } else {
            [paper.phi_1, paper.delta_phi, paper.mu_0]
        };
        let params = (0..3).map(|j| plain(&fit, &se, j, Some(pv[j]))).collect();
        out.push(equation_fit(
            group,
            "free_mu0",
            eq,
            &fit,
            params,
            w.is_some(),
            "points: per-mu_p fits, weights from their se",
        ));
    }
    out
}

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

/// Group index of each point (points are sorted by μ_p) and the number of groups.
fn group_indices(pts: &[(Row, f64)]) -> (Vec<usize>, Vec<f64>) {
    let mut idx = Vec::with_capacity(pts.len());
    let mut starts: Vec<f64> = Vec::new();
    let mut last: Option<f64> = None;
    for (r, off) in pts {
        if !last.is_some_and(|m| same_mu_p(m, r.mu_p)) {
            starts.push(*off);
            last = Some(r.mu_p);
        }
        idx.push(starts.len() - 1);
    }
    (idx, starts)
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

fn fit_frictional_number(
    settings: &CampaignFitSettings,
    excess: &[(Row, f64)],
    deficit: &[(Row, f64)],
) -> (Vec<EquationFit>, Option<f64>) {
    let paper = &settings.paper;
    let group = "frictional_number";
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
            "best_collapse",
            &eq,
            excess.len(),
            reason.clone(),
        ));
        out.push(skipped(
            group,
            "paper_mu_fl_beta",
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
        "best_collapse",
        &eq,
        &fit,
        params,
        weighted,
        &note,
    ));
    // The measure at the paper's (μ_fl, β) and with no friction term (M ∝ I).
    for (label, mu_fl, b) in [
        ("paper_mu_fl_beta", paper.mu_fl, paper.beta),
        ("beta=0", settings.mu_fl, 0.0),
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
            label,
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
            "best_collapse_phi",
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
            "paper_mu_fl_beta_phi",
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
            "best_collapse_phi",
            &eqb,
            deficit.len(),
            "need >= 2 mu_p and >= (mu_p values + 5) cases".to_string(),
        ));
    }
    (out, best_beta)
}

/// The skip entry of an Eq. 8 fit over M when it has fewer than (μ_p values + 3) cases.
fn too_few_for_m(group: &str, label: &str, eq: &str, pts: &[(Row, f64)]) -> Option<EquationFit> {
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

fn fit_mu_of_m(
    settings: &CampaignFitSettings,
    excess: &[(Row, f64)],
    label: &str,
    mu_fl: f64,
    beta: f64,
) -> EquationFit {
    let paper = &settings.paper;
    let eq = format!("{EQ8A}, M with mu_fl = {mu_fl}, beta = {beta}");
    if let Some(skip) = too_few_for_m("mu_of_M", label, &eq, excess) {
        return skip;
    }
    let (fit, weighted) = eq8a_fit(settings, excess, mu_fl, Some(beta));
    let se = ses(&fit, weighted);
    let params = vec![
        plain(&fit, &se, 0, Some(paper.delta_mu_m)),
        plain(&fit, &se, 1, Some(paper.m0)),
    ];
    equation_fit(
        "mu_of_M",
        label,
        &eq,
        &fit,
        params,
        weighted,
        &offset_note(settings, "mu_s", "Eq. 1"),
    )
}

fn fit_phi_of_m(
    settings: &CampaignFitSettings,
    deficit: &[(Row, f64)],
    label: &str,
    mu_fl: f64,
    beta: f64,
) -> EquationFit {
    let paper = &settings.paper;
    let eq = format!("{EQ8B}, M with mu_fl = {mu_fl}, beta = {beta}");
    if let Some(skip) = too_few_for_m("phi_of_M", label, &eq, deficit) {
        return skip;
    }
    let (fit, weighted) = eq8b_fit(settings, deficit, mu_fl, Some(beta));
    let se = ses(&fit, weighted);
    let params = vec![
        plain(&fit, &se, 0, Some(paper.phi_j)),
        plain(&fit, &se, 1, Some(paper.beta_phi)),
        plain(&fit, &se, 2, Some(paper.alpha)),
    ];
    let note = format!(
        "phi_J held at {}; {}",
        settings.phi_j,
        offset_note(settings, "phi_m", "phi_s(I)")
    );
    equation_fit("phi_of_M", label, &eq, &fit, params, weighted, &note)
}

fn fit_viscosity(settings: &CampaignFitSettings, pts: &[(Row, f64)]) -> Vec<EquationFit> {
    let paper = &settings.paper;
    let group = "viscosity";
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
            skipped(group, "printed", eq_p, use_pts.len(), reason.clone()),
            skipped(group, "diverging", eq_d, use_pts.len(), reason.clone()),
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
    for (k, (label, eq, sign)) in [("printed", eq_p, 1.0), ("diverging", eq_d, -1.0)]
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
        out.push(equation_fit(
            group,
            label,
            eq,
            &fit,
            params,
            w.is_some(),
            &note,
        ));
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
            group: group.to_string(),
            label: "paper_printed".to_string(),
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
        group: group.to_string(),
        label: "verdict".to_string(),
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

fn fit_theta(
    settings: &CampaignFitSettings,
    groups: &[(f64, Vec<Row>)],
    per: &[PerMuP],
    mu_fl: f64,
    beta: f64,
) -> Vec<EquationFit> {
    let paper = &settings.paper;
    let group = "theta";
    let mut out = Vec::new();
    let ok_theta = |r: &Row| finite(&r.theta) && r.theta.mean > 0.0;
    // Θ = c I^ξ per μ_p.
    for (mu_p, g) in groups {
        let label = format!("xi {}", mu_p_label(*mu_p));
        let eq = "Theta = c I^xi (fitted as ln Theta)";
        let pts: Vec<&Row> = g.iter().filter(|r| ok_theta(r)).collect();
        if pts.len() < 3 {
            out.push(skipped(
                group,
                &label,
                eq,
                pts.len(),
                format!("{} points with Theta > 0 (< 3)", pts.len()),
            ));
            continue;
        }
        let x: Vec<f64> = pts.iter().map(|r| r.i.mean).collect();
        let y: Vec<f64> = pts.iter().map(|r| r.theta.mean.ln()).collect();
        let s: Vec<f64> = pts.iter().map(|r| r.theta.se / r.theta.mean).collect();
        let (fit, weighted) = log_power_law(settings, &x, &y, &s, ["ln_c", "xi"]);
        let se = ses(&fit, weighted);
        let paper_xi = if close_to(*mu_p, 1e-5) {
            Some(paper.xi_at_mu_p_1e_5)
        } else if close_to(*mu_p, 0.4) {
            Some(paper.xi_at_mu_p_0_4)
        } else {
            None
        };
        let params = vec![
            exp_param("c", &fit, &se, 0, None),
            plain(&fit, &se, 1, paper_xi),
        ];
        out.push(equation_fit(group, &label, eq, &fit, params, weighted, ""));
    }
    let mu_s_of = |mu_p: f64| {
        per.iter()
            .find(|q| same_mu_p(q.mu_p, mu_p))
            .and_then(|q| q.mu_s)
    };
    let phi_m_of = |mu_p: f64| {
        per.iter()
            .find(|q| same_mu_p(q.mu_p, mu_p))
            .and_then(|q| q.phi_m)
    };
    let all: Vec<&Row> = groups.iter().flat_map(|(_, g)| g.iter()).collect();
    let m_of = |r: &Row| models::frictional_number(r.i.mean, r.mu_p, mu_fl, beta);
    let m_text = format!("M with mu_fl = {mu_fl}, beta = {beta}");

    // (μ_eff/μ_s) Θ^0.5 = c M^k.
    {
        let eq = format!("(mu_eff/mu_s) Theta^0.5 = c M^k (fitted in log space), {m_text}");
        let pts: Vec<(f64, f64, f64)> = all
            .iter()
            .filter(|r| ok_theta(r))
            .filter_map(|r| {
                let (ms, _) = mu_s_of(r.mu_p)?;
                let v = r.mu.mean / ms * r.theta.mean.sqrt();
                let s = ((r.mu.se / r.mu.mean).powi(2) + (0.5 * r.theta.se / r.theta.mean).powi(2))
                    .sqrt();
                (v > 0.0).then_some((m_of(r), v.ln(), s))
            })
            .collect();
        if pts.len() < 3 {
            out.push(skipped(
                group,
                "mu_ratio_theta_vs_M",
                &eq,
                pts.len(),
                format!("{} points (< 3)", pts.len()),
            ));
        } else {
            let x: Vec<f64> = pts.iter().map(|t| t.0).collect();
            let y: Vec<f64> = pts.iter().map(|t| t.1).collect();
            let s: Vec<f64> = pts.iter().map(|t| t.2).collect();
            let (fit, weighted) = log_power_law(settings, &x, &y, &s, ["ln_c", "k"]);
            let se = ses(&fit, weighted);
            let params = vec![
                exp_param("c", &fit, &se, 0, None),
                plain(&fit, &se, 1, None),
                measure("theta_exponent", 0.5),
            ];
            out.push(equation_fit(
                group,
                "mu_ratio_theta_vs_M",
                &eq,
                &fit,
                params,
                weighted,
                "collapse measure: reduced chi2",
            ));
        }
    }

    // Z_c Θ^0.5 against M: smoothly broken power law.
    {
        let wdt = settings.transition_width_ln;
        let eq = format!("ln(Z_c Theta^0.5) = smoothly broken power law in M (slopes k1, k2, transition M_t, width {wdt} in ln M), {m_text}");
        let pts: Vec<(f64, f64, f64)> = all
            .iter()
            .filter(|r| ok_theta(r) && finite(&r.z_c) && r.z_c.mean > 0.0)
            .map(|r| {
                let v = r.z_c.mean * r.theta.mean.sqrt();
                let s = ((r.z_c.se / r.z_c.mean).powi(2)
                    + (0.5 * r.theta.se / r.theta.mean).powi(2))
                .sqrt();
                (m_of(r), v.ln(), s)
            })
            .collect();
        if pts.len() < 6 {
            out.push(skipped(
                group,
                "zc_theta_vs_M",
                &eq,
                pts.len(),
                format!("{} points (< 6)", pts.len()),
            ));
        } else {
            let x: Vec<f64> = pts.iter().map(|t| t.0).collect();
            let y: Vec<f64> = pts.iter().map(|t| t.1).collect();
            let w = weights(&pts.iter().map(|t| t.2).collect::<Vec<_>>());
            let model = |p: &[f64], k: usize| {
                models::broken_power_law_ln(x[k], p[0], p[1], p[2], p[3], wdt)
            };
            let (xlo, xhi) = min_max(x.iter().copied());
            let ymean = y.iter().sum::<f64>() / y.len() as f64;
            let starts: Vec<Vec<Parameter>> = (1..6)
                .map(|q| {
                    let lt = xlo.ln() + (xhi.ln() - xlo.ln()) * q as f64 / 6.0;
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
            ];
            out.push(equation_fit(
                group,
                "zc_theta_vs_M",
                &eq,
                &fit,
                params,
                w.is_some(),
                "M_t confined to the data's M range",
            ));
        }
    }

    // 1/φ_s = y0(μ_p) (1 + Θ/Θ_t)^k: one plateau per μ_p, a shared transition.
    {
        let eq = "1/phi_s = y0(mu_p) (1 + Theta/Theta_t)^k, one plateau y0 per mu_p, shared Theta_t and k";
        let pts: Vec<(Row, f64)> = all
            .iter()
            .filter(|r| ok_theta(r) && r.phi.mean > 0.0)
            .map(|r| (**r, 1.0 / r.phi.mean))
            .collect();
        let (gi, _) = group_indices(&pts);
        let n_groups = gi.last().map_or(0, |g| g + 1);
        if pts.len() < n_groups + 4 {
            out.push(skipped(
                group,
                "inv_phi_s_transition",
                eq,
                pts.len(),
                format!(
                    "{} points over {n_groups} mu_p (need >= mu_p values + 4)",
                    pts.len()
                ),
            ));
        } else {
            let x: Vec<f64> = pts.iter().map(|t| t.0.theta.mean).collect();
            let y: Vec<f64> = pts.iter().map(|t| t.1).collect();
            let w = weights(
                &pts.iter()
                    .map(|t| t.0.phi.se * t.1 * t.1)
                    .collect::<Vec<_>>(),
            );
            let model = |p: &[f64], k: usize| {
                models::plateau_transition(x[k], p[2 + gi[k]], p[0].exp(), p[1])
            };
            let (xlo, xhi) = min_max(x.iter().copied());
            let mut y0 = vec![f64::INFINITY; n_groups];
            for (k, v) in y.iter().enumerate() {
                y0[gi[k]] = y0[gi[k]].min(*v);
            }
            let starts: Vec<Vec<Parameter>> = (1..6)
                .map(|q| {
                    let lt = xlo.ln() + (xhi.ln() - xlo.ln()) * q as f64 / 6.0;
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
            out.push(equation_fit(
                group,
                "inv_phi_s_transition",
                eq,
                &fit,
                params,
                w.is_some(),
                "plateaus y0 per mu_p fitted, not reported",
            ));
        }
    }

    // 1/(φ_J + φ_s − φ_m) = y0 (1 + Θ/Θ_t)^k.
    {
        let eq = format!(
            "1/(phi_J + phi_s - phi_m) = y0 (1 + Theta/Theta_t)^k, phi_J = {}",
            settings.phi_j
        );
        let pts: Vec<(f64, f64, f64)> = all
            .iter()
            .filter(|r| ok_theta(r))
            .filter_map(|r| {
                let (pm, _) = phi_m_of(r.mu_p)?;
                let d = settings.phi_j + r.phi.mean - pm;
                (d > 0.0).then(|| (r.theta.mean, 1.0 / d, r.phi.se / (d * d)))
            })
            .collect();
        if pts.len() < 5 {
            out.push(skipped(
                group,
                "inv_phi_transition",
                &eq,
                pts.len(),
                format!("{} points (< 5)", pts.len()),
            ));
        } else {
            let x: Vec<f64> = pts.iter().map(|t| t.0).collect();
            let y: Vec<f64> = pts.iter().map(|t| t.1).collect();
            let w = weights(&pts.iter().map(|t| t.2).collect::<Vec<_>>());
            let model =
                |p: &[f64], k: usize| models::plateau_transition(x[k], p[0], p[1].exp(), p[2]);
            let (ylo, _) = min_max(y.iter().copied());
            let (xlo, xhi) = min_max(x.iter().copied());
            let starts: Vec<Vec<Parameter>> = (1..6)
                .map(|q| {
                    let lt = xlo.ln() + (xhi.ln() - xlo.ln()) * q as f64 / 6.0;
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
            out.push(equation_fit(
                group,
                "inv_phi_transition",
                &eq,
                &fit,
                params,
                w.is_some(),
                "phi_m per mu_p from phi_s(I) fits",
            ));
        }
    }

    // Z_c against φ_NR (and against φ_s for contrast): one quadratic through all cases.
    for (label, use_nr) in [("zc_vs_phi_nr", true), ("zc_vs_phi_s", false)] {
        let eq = if use_nr {
            "Z_c = a + b phi_NR + c phi_NR^2 through all cases; collapse measure = reduced chi2"
        } else {
            "Z_c = a + b phi_s + c phi_s^2 through all cases; collapse measure = reduced chi2"
        };
        let pts: Vec<(f64, f64, f64)> = all
            .iter()
            .filter(|r| finite(&r.z_c) && (!use_nr || finite(&r.phi_nr)))
            .map(|r| {
                (
                    if use_nr { r.phi_nr.mean } else { r.phi.mean },
                    r.z_c.mean,
                    r.z_c.se,
                )
            })
            .collect();
        if pts.len() < 5 {
            out.push(skipped(
                group,
                label,
                eq,
                pts.len(),
                format!("{} points (< 5)", pts.len()),
            ));
            continue;
        }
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
        let fit = fit_points(settings, &y, w.as_deref(), &model, &start);
        let se = ses(&fit, w.is_some());
        let params = vec![
            plain(&fit, &se, 0, None),
            plain(&fit, &se, 1, None),
            plain(&fit, &se, 2, None),
            measure("x_centre", xc),
            measure("collapse_measure", fit.reduced_chi2),
        ];
        out.push(equation_fit(
            group,
            label,
            eq,
            &fit,
            params,
            w.is_some(),
            "polynomial in (x - x_centre)",
        ));
    }
    out
}
