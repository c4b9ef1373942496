//! Eqs. (3) and (4): μ_s and φ_m against μ_p, jointly with one μ_0 and each alone.

use crate::fit::{LmFit, Parameter};
use crate::fits::{label, EquationFit, Group, Model};
use crate::paper::PaperValues;

use super::common::*;
use super::{CampaignFitSettings, PerMuP};

/// (μ_p, (μ_s, se), (φ_m, se)) for a μ_p with both per-μ_p fits.
type JointPoint = (f64, (f64, f64), (f64, f64));

/// Which of the two equations.
#[derive(Clone, Copy, PartialEq)]
enum Which {
    /// Eq. 3, μ_s(μ_p).
    MuS,
    /// Eq. 4, φ_m(μ_p).
    PhiM,
}

impl Which {
    fn group(self) -> Group {
        match self {
            Which::MuS => Group::MuSOfMuP,
            Which::PhiM => Group::PhiMOfMuP,
        }
    }

    fn model(self) -> Model {
        match self {
            Which::MuS => Model::MuSOfMuP,
            Which::PhiM => Model::PhiMOfMuP,
        }
    }

    fn equation(self) -> &'static str {
        match self {
            Which::MuS => "mu_s = mu_c + delta_mu/(1 + mu_0/mu_p)   (Eq. 3)",
            Which::PhiM => "phi_m = phi_1 - delta_phi/(1 + mu_0/mu_p)   (Eq. 4)",
        }
    }

    /// The paper's (plateau, amplitude, μ_0).
    fn paper(self, p: &PaperValues) -> [f64; 3] {
        match self {
            Which::MuS => [p.mu_c, p.delta_mu, p.mu_0],
            Which::PhiM => [p.phi_1, p.delta_phi, p.mu_0],
        }
    }

    /// The equation's (plateau, amplitude) parameters started from the data's range:
    /// μ_s rises from μ_c, φ_m falls from φ_1.
    fn start(self, lo: f64, hi: f64) -> [Parameter; 2] {
        match self {
            Which::MuS => [
                Parameter::bounded("mu_c", lo.clamp(0.0, 1.0), 0.0, 1.0),
                Parameter::bounded("delta_mu", (hi - lo).clamp(0.0, 2.0), 0.0, 2.0),
            ],
            Which::PhiM => [
                Parameter::bounded("phi_1", hi.clamp(0.0, 1.0), 0.0, 1.0),
                Parameter::bounded("delta_phi", (hi - lo).clamp(0.0, 1.0), 0.0, 1.0),
            ],
        }
    }

    /// The equation's (plateau, amplitude) indices in the joint fit's parameters.
    fn joint_indices(self) -> [usize; 2] {
        match self {
            Which::MuS => [0, 1],
            Which::PhiM => [2, 3],
        }
    }

    fn eval(self, mu_p: f64, p: [f64; 3]) -> f64 {
        self.model().eval(mu_p, &p)
    }
}

/// μ_0 starts around the geometric middle of the μ_p values, and at the paper's scale.
fn mu0_starts(mu_p: &[f64]) -> Vec<f64> {
    let (lo, hi) = min_max(mu_p.iter().copied());
    let mid = (lo * hi).sqrt();
    vec![mid, mid * 30.0, mid / 30.0, 0.1]
}

fn mu0_param(m0: f64) -> Parameter {
    Parameter::bounded("mu_0", m0, 1e-9, 1e2)
}

/// Eqs. 3 and 4: the joint fit with one μ_0 (`shared_mu0`) and each alone (`free_mu0`).
pub(super) fn fit_eq3_eq4(settings: &CampaignFitSettings, per: &[PerMuP]) -> Vec<EquationFit> {
    let both: Vec<JointPoint> = per
        .iter()
        .filter_map(|q| match (q.mu_s, q.phi_m) {
            (Some(a), Some(b)) => Some((q.mu_p, a, b)),
            _ => None,
        })
        .collect();
    let joint = (both.len() >= settings.min_mu_p_values).then(|| JointFit::new(settings, &both));
    let mut out = Vec::new();
    for which in [Which::MuS, Which::PhiM] {
        out.push(match &joint {
            Some(j) => j.entry(settings, which),
            None => skipped(
                which.group(),
                label::SHARED_MU0,
                which.equation(),
                both.len(),
                format!(
                    "{} mu_p values with both mu_s and phi_m < {} needed",
                    both.len(),
                    settings.min_mu_p_values
                ),
            )
            .drawn_by(which.model()),
        });
        let pts: Vec<(f64, f64, f64)> = per
            .iter()
            .filter_map(|q| {
                match which {
                    Which::MuS => q.mu_s,
                    Which::PhiM => q.phi_m,
                }
                .map(|(v, e)| (q.mu_p, v, e))
            })
            .collect();
        out.push(single_fit(settings, which, &pts));
    }
    out
}

/// The joint fit of Eqs. 3 and 4, parameters (μ_c, Δμ, φ_1, Δφ, μ_0).
struct JointFit {
    fit: LmFit,
    weighted: bool,
    /// μ_s values then φ_m values.
    y: Vec<f64>,
    mu_p: Vec<f64>,
}

impl JointFit {
    fn new(settings: &CampaignFitSettings, both: &[JointPoint]) -> Self {
        let n = both.len();
        let y: Vec<f64> = both
            .iter()
            .map(|t| t.1 .0)
            .chain(both.iter().map(|t| t.2 .0))
            .collect();
        let sig: Vec<f64> = both
            .iter()
            .map(|t| t.1 .1)
            .chain(both.iter().map(|t| t.2 .1))
            .collect();
        let mu_p: Vec<f64> = both.iter().map(|t| t.0).collect();
        let model = |p: &[f64], k: usize| {
            if k < n {
                Which::MuS.eval(mu_p[k], [p[0], p[1], p[4]])
            } else {
                Which::PhiM.eval(mu_p[k - n], [p[2], p[3], p[4]])
            }
        };
        let (slo, shi) = min_max(both.iter().map(|t| t.1 .0));
        let (plo, phi) = min_max(both.iter().map(|t| t.2 .0));
        let starts: Vec<Vec<Parameter>> = mu0_starts(&mu_p)
            .into_iter()
            .map(|m0| {
                let mut v = Which::MuS.start(slo, shi).to_vec();
                v.extend(Which::PhiM.start(plo, phi));
                v.push(mu0_param(m0));
                v
            })
            .collect();
        let w = weights(&sig);
        let fit = best_of_starts(settings, &y, w.as_deref(), &model, &starts);
        JointFit {
            fit,
            weighted: w.is_some(),
            y,
            mu_p,
        }
    }

    /// R² of one equation's half of the joint fit.
    fn half_r2(&self, which: Which) -> f64 {
        let n = self.mu_p.len();
        let ys = match which {
            Which::MuS => &self.y[..n],
            Which::PhiM => &self.y[n..],
        };
        let [a, b] = which.joint_indices();
        let p = [self.fit.params[a], self.fit.params[b], self.fit.params[4]];
        let mean = ys.iter().sum::<f64>() / n as f64;
        let (mut res, mut tot) = (0.0, 0.0);
        for (k, v) in ys.iter().enumerate() {
            let pred = which.eval(self.mu_p[k], p);
            res += (v - pred) * (v - pred);
            tot += (v - mean) * (v - mean);
        }
        1.0 - res / tot
    }

    /// The `shared_mu0` entry of one equation.
    fn entry(&self, settings: &CampaignFitSettings, which: Which) -> EquationFit {
        let fit = &self.fit;
        let se = ses(fit, self.weighted);
        let pv = which.paper(&settings.paper);
        let [a, b] = which.joint_indices();
        let params = vec![
            plain(fit, &se, a, Some(pv[0])),
            plain(fit, &se, b, Some(pv[1])),
            plain(fit, &se, 4, Some(pv[2])),
        ];
        let note = "joint fit of Eqs. 3 and 4 with one mu_0; reduced chi2 of the joint fit";
        let mut ef = equation_fit(
            which.group(),
            label::SHARED_MU0,
            which.equation(),
            fit,
            params,
            self.weighted,
            note,
        )
        .drawn_by(which.model());
        ef.r_squared = self.half_r2(which);
        ef.n_points = self.mu_p.len();
        ef
    }
}

/// One equation alone (`free_mu0`) on its per-μ_p points (μ_p, value, se).
fn single_fit(
    settings: &CampaignFitSettings,
    which: Which,
    pts: &[(f64, f64, f64)],
) -> EquationFit {
    let need = settings.min_mu_p_values;
    if pts.len() < need {
        return skipped(
            which.group(),
            label::FREE_MU0,
            which.equation(),
            pts.len(),
            format!("{} mu_p values < {need} needed", pts.len()),
        )
        .drawn_by(which.model());
    }
    let mu_p: Vec<f64> = pts.iter().map(|t| t.0).collect();
    let y: Vec<f64> = pts.iter().map(|t| t.1).collect();
    let w = weights(&pts.iter().map(|t| t.2).collect::<Vec<_>>());
    let (lo, hi) = min_max(y.iter().copied());
    let model = |p: &[f64], k: usize| which.eval(mu_p[k], [p[0], p[1], p[2]]);
    let starts: Vec<Vec<Parameter>> = mu0_starts(&mu_p)
        .into_iter()
        .map(|m0| {
            let mut v = which.start(lo, hi).to_vec();
            v.push(mu0_param(m0));
            v
        })
        .collect();
    let fit = best_of_starts(settings, &y, w.as_deref(), &model, &starts);
    let se = ses(&fit, w.is_some());
    let pv = which.paper(&settings.paper);
    let params = (0..3).map(|j| plain(&fit, &se, j, Some(pv[j]))).collect();
    equation_fit(
        which.group(),
        label::FREE_MU0,
        which.equation(),
        &fit,
        params,
        w.is_some(),
        "points: per-mu_p fits, weights from their se",
    )
    .drawn_by(which.model())
}
