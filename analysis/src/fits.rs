//! Summary types of the campaign fits (what the fit stage produces and the report reads): the
//! equation groups, one fitted equation, and the lookups everyone downstream uses.

pub use crate::models::Model;
use crate::paper::PaperValues;

/// An equation group: one section of the paper's reference values (paper.toml) and one block
/// of the report; `Input` counts the rows the fits used.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Group {
    /// The rows the fits read (counts only).
    Input,
    /// Eq. (1), per μ_p.
    MuOfI,
    /// φ_s(I), per μ_p.
    PhiOfI,
    /// Eq. (3).
    MuSOfMuP,
    /// Eq. (4).
    PhiMOfMuP,
    /// Eqs. (6)–(7), the collapse.
    FrictionalNumber,
    /// Eq. (8a).
    MuOfM,
    /// Eq. (8b).
    PhiOfM,
    /// Eq. (9).
    Viscosity,
    /// The granular-temperature and coordination scalings.
    Theta,
}

impl Group {
    /// The fitted groups, in the fit stage's (and the report's) order.
    pub const FITTED: [Group; 9] = [
        Group::MuOfI,
        Group::PhiOfI,
        Group::MuSOfMuP,
        Group::PhiMOfMuP,
        Group::FrictionalNumber,
        Group::MuOfM,
        Group::PhiOfM,
        Group::Viscosity,
        Group::Theta,
    ];

    /// The group's name: its section of paper.toml, its key in fits.toml and fits.parquet.
    pub fn name(self) -> &'static str {
        match self {
            Group::Input => "input",
            Group::MuOfI => "mu_of_I",
            Group::PhiOfI => "phi_of_I",
            Group::MuSOfMuP => "mu_s_of_mu_p",
            Group::PhiMOfMuP => "phi_m_of_mu_p",
            Group::FrictionalNumber => "frictional_number",
            Group::MuOfM => "mu_of_M",
            Group::PhiOfM => "phi_of_M",
            Group::Viscosity => "viscosity",
            Group::Theta => "theta",
        }
    }

    /// The group of a name.
    pub fn from_name(name: &str) -> Option<Group> {
        std::iter::once(Group::Input)
            .chain(Group::FITTED)
            .find(|g| g.name() == name)
    }

    /// The report's heading of the group (Unicode).
    pub fn title(self) -> &'static str {
        match self {
            Group::Input => "rows used by the fits",
            Group::MuOfI => "Eq. (1): μ_eff = μ_s + (μ_1 − μ_s)/(1 + I_0/I), per μ_p",
            Group::PhiOfI => "φ_s = φ_m/(1 + β_φ I^α), per μ_p",
            Group::MuSOfMuP => "Eq. (3): μ_s = μ_c + Δμ/(1 + μ_0/μ_p)",
            Group::PhiMOfMuP => "Eq. (4): φ_m = φ_1 − Δφ/(1 + μ_0/μ_p)",
            Group::FrictionalNumber => "Eqs. (6)–(7): M = I/√(μ_fl + βμ_p), best collapse",
            Group::MuOfM => "Eq. (8a): μ_eff − μ_s = Δμ_m/(1 + M_0/M)",
            Group::PhiOfM => "Eq. (8b): φ_m − φ_s = φ_J − φ_J/(1 + β_φ M^α)",
            Group::Viscosity => "Eq. (9): η_eff = A(1 ± φ_s/φ_m)^(−ζ)",
            Group::Theta => "Θ = ρT_g/σ_n scalings (Θ ∝ I^ξ, collapses against M)",
        }
    }

    /// The paper's figures that show the group.
    pub fn paper_figures(self) -> &'static [u8] {
        match self {
            Group::Input => &[],
            Group::MuOfI | Group::PhiOfI => &[2],
            Group::MuSOfMuP => &[3],
            Group::PhiMOfMuP => &[4],
            Group::FrictionalNumber | Group::MuOfM | Group::PhiOfM => &[5],
            Group::Viscosity => &[6],
            Group::Theta => &[7, 8, 9],
        }
    }
}

impl std::fmt::Display for Group {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// The sub-labels of the campaign-wide fits (the labels of per-μ_p fits are
/// [`mu_p_label`]-based and carry their μ_p in [`EquationFit::mu_p`]).
pub mod label {
    /// Eqs. 3–4 fitted jointly with one μ_0.
    pub const SHARED_MU0: &str = "shared_mu0";
    /// Eq. 3 or 4 alone.
    pub const FREE_MU0: &str = "free_mu0";
    /// The collapse with β fitted.
    pub const BEST_COLLAPSE: &str = "best_collapse";
    /// The collapse measure at the paper's (μ_fl, β).
    pub const PAPER_MU_FL_BETA: &str = "paper_mu_fl_beta";
    /// Eq. 8 with our fitted β in M.
    pub const BEST_M: &str = "best_M";
    /// Eq. 8 with the paper's (μ_fl, β) in M.
    pub const PAPER_M: &str = "paper_M";
    /// Eq. 9's model comparison.
    pub const VERDICT: &str = "verdict";
    /// Eq. 9 as printed.
    pub const PRINTED: &str = "printed";
    /// Eq. 9 in the diverging form.
    pub const DIVERGING: &str = "diverging";
    /// Eq. 9 as printed with the paper's constants, evaluated on our points.
    pub const PAPER_PRINTED: &str = "paper_printed";
    /// The collapse measure with no friction term (M ∝ I).
    pub const BETA_ZERO: &str = "beta=0";
    /// The collapse with β fitted, judged on φ_m − φ_s (Eq. 8b).
    pub const BEST_COLLAPSE_PHI: &str = "best_collapse_phi";
    /// The Eq. 8b collapse measure at the paper's (μ_fl, β).
    pub const PAPER_MU_FL_BETA_PHI: &str = "paper_mu_fl_beta_phi";
    /// (μ_eff/μ_s) Θ^0.5 against M.
    pub const MU_RATIO_THETA_VS_M: &str = "mu_ratio_theta_vs_M";
    /// Z_c Θ^0.5 against M.
    pub const ZC_THETA_VS_M: &str = "zc_theta_vs_M";
    /// 1/φ_s against Θ, one plateau per μ_p.
    pub const INV_PHI_S_TRANSITION: &str = "inv_phi_s_transition";
    /// 1/(φ_J + φ_s − φ_m) against Θ.
    pub const INV_PHI_TRANSITION: &str = "inv_phi_transition";
    /// Z_c against φ_NR through all cases.
    pub const ZC_VS_PHI_NR: &str = "zc_vs_phi_nr";
    /// Z_c against φ_s through all cases.
    pub const ZC_VS_PHI_S: &str = "zc_vs_phi_s";
}

/// The label of a per-μ_p fit (`mu_p=0.1`, `mu_p=0.00001`: shortest round-trip decimal).
pub fn mu_p_label(mu_p: f64) -> String {
    format!("mu_p={mu_p}")
}

/// Whether two μ_p values are the same state parameter: equal to 1e-9 relative (they reach
/// the fit, the figures and the paper's tables through Parquet and printed decimals; distinct
/// manifest values differ far more). The one test everyone uses.
pub fn same_mu_p(a: f64, b: f64) -> bool {
    a == b || (a - b).abs() <= 1e-9 * a.abs().max(b.abs())
}

/// One fitted parameter.
#[derive(Clone, Debug, PartialEq)]
pub struct FittedParam {
    /// Parameter name as in analysis/paper_reference.toml (e.g. `mu_c`, `delta_mu`, `I0`).
    pub name: String,
    /// Best-fit value.
    pub value: f64,
    /// Standard error from the covariance (NaN when unavailable).
    pub se: f64,
    /// The paper's value, where the paper gives one.
    pub paper: Option<f64>,
}

/// How a fit ended.
#[derive(Clone, Debug, PartialEq)]
pub enum FitStatus {
    /// Converged (the criterion is named).
    Converged(String),
    /// Stopped without converging (reason).
    NotConverged(String),
    /// Not attempted: too few points or missing data (reason).
    Skipped(String),
}

/// One fitted equation (for one μ_p, or for the whole campaign).
#[derive(Clone, Debug, PartialEq)]
pub struct EquationFit {
    /// Equation group.
    pub group: Group,
    /// Sub-label within the group (e.g. `mu_p=0.1`, `printed`, `diverging`), empty if none.
    pub label: String,
    /// The μ_p of a per-μ_p fit.
    pub mu_p: Option<f64>,
    /// The fitted curve, for a fit that is one (None for counts, measures and verdicts).
    pub model: Option<Model>,
    /// The equation in plain text.
    pub equation: String,
    /// Parameters.
    pub params: Vec<FittedParam>,
    /// Coefficient of determination.
    pub r_squared: f64,
    /// Reduced χ² (weighted).
    pub reduced_chi2: f64,
    /// Number of data points used.
    pub n_points: usize,
    /// How it ended.
    pub status: FitStatus,
}

impl EquationFit {
    /// This fit, made a per-μ_p fit of `mu_p`.
    pub fn for_mu_p(mut self, mu_p: f64) -> Self {
        self.mu_p = Some(mu_p);
        self
    }

    /// This fit, drawn by `model`.
    pub fn drawn_by(mut self, model: Model) -> Self {
        self.model = Some(model);
        self
    }

    /// Whether the fit converged.
    pub fn converged(&self) -> bool {
        matches!(self.status, FitStatus::Converged(_))
    }

    /// The value of parameter `name`, if present.
    pub fn param(&self, name: &str) -> Option<f64> {
        self.params.iter().find(|p| p.name == name).map(|p| p.value)
    }

    /// A parameter this fit passes downstream: converged, with a finite standard error.
    pub fn passed_on(&self, name: &str) -> Option<f64> {
        if !self.converged() {
            return None;
        }
        let p = self.params.iter().find(|p| p.name == name)?;
        p.se.is_finite().then_some(p.value)
    }

    /// The fitted curve y(x): the model evaluated at the fit's values (None without a model,
    /// or with a parameter missing or not finite).
    pub fn curve(&self) -> Option<impl Fn(f64) -> f64> {
        let model = self.model?;
        let p: Vec<f64> = model
            .param_names()
            .iter()
            .map(|n| self.param(n).filter(|v| v.is_finite()))
            .collect::<Option<_>>()?;
        Some(move |x| model.eval(x, &p))
    }
}

/// Where the (μ_fl, β) of the frictional number M come from.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum FrictionalNumberSource {
    /// Our best-collapse fit (the fits labelled [`label::BEST_M`] use it).
    Ours,
    /// The paper's (fits labelled [`label::PAPER_M`]).
    Paper,
}

/// Every fit of a campaign, in a fixed order.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct CampaignFits {
    /// Fits, ordered by group then label.
    pub fits: Vec<EquationFit>,
}

impl CampaignFits {
    /// The fits of a group, in their stored order.
    pub fn in_group(&self, group: Group) -> impl Iterator<Item = &EquationFit> {
        self.fits.iter().filter(move |f| f.group == group)
    }

    /// The fit of `group` with `label`, if present.
    pub fn find(&self, group: Group, label: &str) -> Option<&EquationFit> {
        self.in_group(group).find(|f| f.label == label)
    }

    /// The per-μ_p fits of a group for this μ_p.
    pub fn per_mu_p(&self, group: Group, mu_p: f64) -> impl Iterator<Item = &EquationFit> {
        self.in_group(group)
            .filter(move |f| f.mu_p.is_some_and(|m| same_mu_p(m, mu_p)))
    }

    /// The Eq. 1 fit whose μ_s is used downstream for this μ_p (converged, finite se).
    pub fn mu_s_fit(&self, mu_p: f64) -> Option<&EquationFit> {
        self.per_mu_p(Group::MuOfI, mu_p)
            .find(|f| f.passed_on("mu_s").is_some())
    }

    /// The μ_s of `mu_p` used downstream.
    pub fn fitted_mu_s(&self, mu_p: f64) -> Option<f64> {
        self.mu_s_fit(mu_p)?.passed_on("mu_s")
    }

    /// The φ_s(I) fit whose φ_m is used downstream: the α-free fit when it passes φ_m on,
    /// else the α = 1 fit.
    pub fn phi_m_fit(&self, mu_p: f64) -> Option<&EquationFit> {
        [true, false].into_iter().find_map(|alpha_free| {
            self.per_mu_p(Group::PhiOfI, mu_p).find(|f| {
                f.model == Some(Model::PhiOfI { alpha_free }) && f.passed_on("phi_m").is_some()
            })
        })
    }

    /// The φ_m of `mu_p` used downstream.
    pub fn fitted_phi_m(&self, mu_p: f64) -> Option<f64> {
        self.phi_m_fit(mu_p)?.passed_on("phi_m")
    }

    /// The (μ_fl, β) of the best collapse, if that fit converged.
    pub fn best_frictional_number(&self) -> Option<(f64, f64)> {
        let f = self.find(Group::FrictionalNumber, label::BEST_COLLAPSE)?;
        if !f.converged() {
            return None;
        }
        Some((f.param("mu_fl")?, f.param("beta")?))
    }

    /// The (μ_fl, β) that M uses downstream (the Θ fits and the figures): the best collapse,
    /// or the paper's when that fit did not converge; and which of the two it is.
    pub fn frictional_number_used(
        &self,
        paper: &PaperValues,
    ) -> (f64, f64, FrictionalNumberSource) {
        match self.best_frictional_number() {
            Some((mu_fl, beta)) => (mu_fl, beta, FrictionalNumberSource::Ours),
            None => (paper.mu_fl, paper.beta, FrictionalNumberSource::Paper),
        }
    }
}
