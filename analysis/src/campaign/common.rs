//! What every campaign fit shares: weights, the fitter with several starts, the status and
//! standard-error conventions, and the constructors of an [`EquationFit`].

use crate::case::Estimate;
use crate::fit::{levenberg_marquardt, LeastSquares, LmFit, LmOutcome, Parameter};
use crate::fits::{same_mu_p, EquationFit, FitStatus, FittedParam, Group};

use super::{CampaignFitSettings, Row};

pub(super) fn finite(e: &Estimate) -> bool {
    e.mean.is_finite()
}

/// Weights when every σ is positive and finite.
pub(super) fn weights(sig: &[f64]) -> Option<Vec<f64>> {
    if !sig.is_empty() && sig.iter().all(|s| s.is_finite() && *s > 0.0) {
        Some(sig.to_vec())
    } else {
        None
    }
}

/// Points (x, y, σ) as three columns.
pub(super) fn columns(pts: &[(f64, f64, f64)]) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let x = pts.iter().map(|t| t.0).collect();
    let y = pts.iter().map(|t| t.1).collect();
    let s = pts.iter().map(|t| t.2).collect();
    (x, y, s)
}

pub(super) fn fit_points(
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
pub(super) fn best_of_starts(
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

pub(super) fn skipped(
    group: Group,
    label: &str,
    equation: &str,
    n: usize,
    reason: String,
) -> EquationFit {
    EquationFit {
        group,
        label: label.to_string(),
        mu_p: None,
        model: None,
        equation: equation.to_string(),
        params: Vec::new(),
        r_squared: f64::NAN,
        reduced_chi2: f64::NAN,
        n_points: n,
        status: FitStatus::Skipped(reason),
    }
}

pub(super) fn status_of(fit: &LmFit, weighted: bool, note: &str) -> FitStatus {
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
pub(super) fn ses(fit: &LmFit, weighted: bool) -> Vec<f64> {
    if weighted {
        fit.se_conservative()
    } else {
        fit.se_scaled()
    }
}

/// A parameter reported as it was fitted.
pub(super) fn plain(fit: &LmFit, se: &[f64], j: usize, paper: Option<f64>) -> FittedParam {
    FittedParam {
        name: fit.names[j].clone(),
        value: fit.params[j],
        se: se[j],
        paper,
    }
}

/// A parameter fitted as ln v, reported as v (se by the delta method).
pub(super) fn exp_param(
    name: &str,
    fit: &LmFit,
    se: &[f64],
    j: usize,
    paper: Option<f64>,
) -> FittedParam {
    let v = fit.params[j].exp();
    FittedParam {
        name: name.to_string(),
        value: v,
        se: v * se[j],
        paper,
    }
}

pub(super) fn measure(name: &str, value: f64) -> FittedParam {
    FittedParam {
        name: name.to_string(),
        value,
        se: f64::NAN,
        paper: None,
    }
}

#[allow(clippy::too_many_arguments)]
pub(super) fn equation_fit(
    group: Group,
    label: &str,
    equation: &str,
    fit: &LmFit,
    params: Vec<FittedParam>,
    weighted: bool,
    note: &str,
) -> EquationFit {
    EquationFit {
        params,
        r_squared: fit.r_squared,
        reduced_chi2: fit.reduced_chi2,
        n_points: fit.n_points,
        status: status_of(fit, weighted, note),
        ..skipped(group, label, equation, 0, String::new())
    }
}

pub(super) fn min_max(v: impl Iterator<Item = f64>) -> (f64, f64) {
    v.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), x| {
        (lo.min(x), hi.max(x))
    })
}

/// Group index of each point (points are sorted by μ_p) and the number of groups.
pub(super) fn group_indices(pts: &[(Row, f64)]) -> (Vec<usize>, Vec<f64>) {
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
