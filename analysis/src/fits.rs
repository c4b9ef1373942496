//! Summary types of the campaign fits (what the fit stage produces and the report reads).

/// One fitted parameter.
#[derive(Clone, Debug, PartialEq)]
pub struct FittedParam {
    /// Parameter name as in shared/reference/paper.toml (e.g. `mu_c`, `delta_mu`, `I0`).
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
    /// Equation group: a section name of paper.toml (`mu_of_I`, `phi_of_I`, `mu_s_of_mu_p`,
    /// `phi_m_of_mu_p`, `frictional_number`, `mu_of_M`, `phi_of_M`, `viscosity`, `theta`, …).
    pub group: String,
    /// Sub-label within the group (e.g. `mu_p=0.1`, `printed`, `diverging`), empty if none.
    pub label: String,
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

/// Every fit of a campaign, in a fixed order.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct CampaignFits {
    /// Fits, ordered by group then label.
    pub fits: Vec<EquationFit>,
}
