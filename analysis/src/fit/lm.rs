//! Weighted Levenberg–Marquardt least squares with box bounds (faer for the small linear solves).
//!
//! Minimises χ²(p) = Σ_i [(y_i − f_i(p)) / σ_i]² over the free parameters p, where `f_i` is the
//! model's prediction for point `i` and σ_i its standard error (unit weights when none are given).
//!
//! Algorithm (Marquardt 1963 with Nielsen's damping update):
//! - G = ∂f/∂p / σ (model Jacobian scaled by the weights), r = (y − f)/σ.
//! - Step δ solves (GᵀG + λ D) δ = Gᵀr with D = running maximum of diag(GᵀG) (MINPACK-style
//!   scaling, which makes the step invariant to the parameters' units), by faer's Cholesky.
//!   GᵀG and Gᵀr are accumulated by our own loops in a fixed order, so a fit is reproducible for
//!   the same input on the same machine.
//! - Bounds: the trial point p + δ is projected onto the box [lower, upper] (a projected LM);
//!   a parameter that sits on a bound while the descent direction points out of the box is held
//!   there for that iteration (an active set). Which parameters carry bounds, and why, is decided
//!   by the caller (see `campaign/`); a parameter that ends on a bound is flagged in
//!   [`LmFit::at_bound`], because its standard error then describes the unconstrained curvature only.
//! - Step bound (MINPACK's trust region): λ is raised until ‖D^{1/2}δ‖ ≤ Δ, with
//!   Δ₀ = 10‖D^{1/2}p₀‖; Δ grows to 3‖D^{1/2}δ‖ after a good step (ρ > 0.75) and halves after a
//!   poor or rejected one. Without it, far starts (NIST BoxBOD start 1) jump onto an asymptote.
//! - A step is accepted when the gain ratio ρ = (actual χ² reduction)/(predicted reduction) > 0;
//!   λ shrinks by max(1/3, 1 − (2ρ − 1)³) on success and grows by ν (doubling) on failure.
//! - Stops: accepted step below xtol (relative), accepted χ² reduction below ftol, gradient
//!   cosine below gtol, χ² = 0; otherwise the iteration limit, or a stall (damping above 1e20, or
//!   steps below xtol that no longer reduce χ² while the gradient is not small) — both reported
//!   as not converged.
//! - Jacobian: analytic when the problem supplies one and the options ask for it, otherwise
//!   central differences with step h_j = ε^{1/3}·max(|p_j|, 10⁻³|p_j⁰|, 10⁻³⁰⁰) — a one-sided
//!   second-order stencil is used where the central one would leave the box.
//!
//! Standard errors: the covariance is C = (GᵀG)⁻¹ at the solution (free parameters only).
//! [`LmFit::se_absolute`] = √C_jj treats σ_i as absolute; [`LmFit::se_scaled`] multiplies by
//! √(χ²/ν) (ν = n − p_free), which is the convention of NIST StRD and of unweighted fits (where
//! the residual scatter is the only estimate of the noise); [`LmFit::se_conservative`] multiplies
//! by √max(1, χ²/ν): it keeps absolute errors when the model describes the data within them and
//! inflates them when the model misfits beyond the quoted σ (the campaign fits use this one).
//!
//! Nothing here panics on bad input: invalid problems and non-converged fits come back as an
//! [`LmOutcome`] in the result.

use faer::linalg::solvers::{DenseSolveCore, Solve};
use faer::{Mat, Side};

/// ε^{1/3} for f64 (the optimal relative step of a central difference), as a literal so that no
/// `powf` is involved.
const CBRT_EPS: f64 = 6.055_454_452_393_339_5e-6;

/// Initial trust radius relative to the scaled norm of the start point.
const TRUST_FACTOR: f64 = 10.0;

/// One model parameter: its name, starting value, box bounds and whether it is held fixed.
#[derive(Clone, Debug, PartialEq)]
pub struct Parameter {
    /// Name (as in paper.toml where the paper names it).
    pub name: String,
    /// Starting value (the fixed value when `fixed`).
    pub start: f64,
    /// Lower bound (−∞ for none).
    pub lower: f64,
    /// Upper bound (+∞ for none).
    pub upper: f64,
    /// Held at `start` and not fitted.
    pub fixed: bool,
}

impl Parameter {
    /// An unbounded free parameter.
    pub fn free(name: &str, start: f64) -> Self {
        Self {
            name: name.to_string(),
            start,
            lower: f64::NEG_INFINITY,
            upper: f64::INFINITY,
            fixed: false,
        }
    }
    /// A free parameter confined to [lower, upper].
    pub fn bounded(name: &str, start: f64, lower: f64, upper: f64) -> Self {
        Self {
            name: name.to_string(),
            start,
            lower,
            upper,
            fixed: false,
        }
    }
    /// A parameter held at `value`.
    pub fn fixed(name: &str, value: f64) -> Self {
        Self {
            name: name.to_string(),
            start: value,
            lower: value,
            upper: value,
            fixed: true,
        }
    }
}

/// Model prediction `f(params, i)` for data point `i`.
pub type ModelFn<'a> = dyn Fn(&[f64], usize) -> f64 + 'a;
/// Analytic gradient of the prediction for point `i`: writes ∂f_i/∂p_j into `out[j]` for every
/// parameter (fixed ones included; their entries are ignored).
pub type GradientFn<'a> = dyn Fn(&[f64], usize, &mut [f64]) + 'a;

/// A weighted least-squares problem: observations `y` with optional standard errors `sigma`.
pub struct LeastSquares<'a> {
    /// Observed values, one per point.
    pub y: &'a [f64],
    /// Standard errors of `y` (weights 1/σ²); `None` for unit weights.
    pub sigma: Option<&'a [f64]>,
    /// Model prediction for point `i`.
    pub model: &'a ModelFn<'a>,
    /// Analytic gradient, if available.
    pub gradient: Option<&'a GradientFn<'a>>,
}

/// How the Jacobian is obtained.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum JacobianMethod {
    /// Central differences (one-sided second-order stencils at a bound).
    CentralDifference,
    /// The problem's analytic gradient (falls back to central differences when none is given).
    Analytic,
}

/// Stopping rules and damping.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LmOptions {
    /// Maximum number of trial steps (accepted or rejected).
    pub max_iterations: usize,
    /// Converged when every accepted step satisfies |δ_j| ≤ xtol·(|p_j| + xtol).
    pub xtol: f64,
    /// Converged when an accepted step's actual and predicted relative χ² reductions are ≤ ftol.
    pub ftol: f64,
    /// Converged when max_j |(Gᵀr)_j| / √((GᵀG)_jj χ²) ≤ gtol (the gradient's cosine).
    pub gtol: f64,
    /// Initial damping λ (relative to the diagonal scaling D).
    pub initial_lambda: f64,
    /// Jacobian method.
    pub jacobian: JacobianMethod,
}

impl Default for LmOptions {
    fn default() -> Self {
        Self {
            max_iterations: 5000,
            xtol: 1e-12,
            ftol: 1e-15,
            gtol: 1e-13,
            initial_lambda: 1e-3,
            jacobian: JacobianMethod::CentralDifference,
        }
    }
}

/// Why a converged fit stopped.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Termination {
    /// Relative parameter step below `xtol`.
    SmallStep,
    /// Relative χ² reduction below `ftol`.
    SmallReduction,
    /// Gradient cosine below `gtol`.
    SmallGradient,
    /// χ² is exactly zero (noiseless data reproduced exactly).
    ZeroResidual,
}

impl Termination {
    /// A short human-readable name of the criterion.
    pub fn describe(&self) -> &'static str {
        match self {
            Termination::SmallStep => "relative parameter step below xtol",
            Termination::SmallReduction => "relative chi2 reduction below ftol",
            Termination::SmallGradient => "gradient cosine below gtol",
            Termination::ZeroResidual => "zero residual",
        }
    }
}

/// How a fit ended.
#[derive(Clone, Debug, PartialEq)]
pub enum LmOutcome {
    /// Converged by the named criterion.
    Converged(Termination),
    /// Ran out of iterations (the parameters are the best found).
    MaxIterations,
    /// Damping grew without bound: no step reduces χ² (a saddle, a kink, or a non-finite model).
    Stalled(String),
    /// The problem was rejected before fitting (reason).
    Invalid(String),
}

/// The result of [`levenberg_marquardt`].
#[derive(Clone, Debug, PartialEq)]
pub struct LmFit {
    /// Parameter names (all parameters, fixed ones included, in the given order).
    pub names: Vec<String>,
    /// Best-fit values (fixed ones at their given value).
    pub params: Vec<f64>,
    /// Whether each parameter was held fixed.
    pub fixed: Vec<bool>,
    /// Whether each free parameter ended on one of its bounds.
    pub at_bound: Vec<bool>,
    /// Covariance (GᵀG)⁻¹ with σ taken as absolute, row-major n×n over all parameters (rows and
    /// columns of fixed parameters are zero); `None` when GᵀG is singular or the fit is invalid.
    pub covariance: Option<Vec<f64>>,
    /// χ² at the best parameters (weighted sum of squared residuals; unweighted RSS when no σ).
    pub chi2: f64,
    /// Degrees of freedom n − p_free (0 if negative).
    pub dof: usize,
    /// χ²/dof (NaN when dof = 0).
    pub reduced_chi2: f64,
    /// Ordinary (unweighted) coefficient of determination 1 − Σ(y − f)²/Σ(y − ȳ)².
    pub r_squared: f64,
    /// Weighted coefficient of determination (weights 1/σ², weighted mean).
    pub r_squared_weighted: f64,
    /// Number of data points.
    pub n_points: usize,
    /// Trial steps taken.
    pub iterations: usize,
    /// Model evaluations (points × passes) are not counted; this counts χ² evaluations.
    pub chi2_evaluations: usize,
    /// How it ended.
    pub outcome: LmOutcome,
}

impl LmFit {
    /// True when the fit converged.
    pub fn converged(&self) -> bool {
        matches!(self.outcome, LmOutcome::Converged(_))
    }

    fn cov_diag(&self, j: usize) -> f64 {
        let n = self.params.len();
        match &self.covariance {
            Some(c) if !self.fixed[j] => c[j * n + j],
            _ => f64::NAN,
        }
    }

    /// Standard errors with σ taken as absolute: √C_jj (NaN for fixed parameters or singular C).
    pub fn se_absolute(&self) -> Vec<f64> {
        (0..self.params.len())
            .map(|j| {
                let c = self.cov_diag(j);
                if c.is_nan() {
                    f64::NAN
                } else {
                    c.max(0.0).sqrt()
                }
            })
            .collect()
    }

    /// Standard errors scaled by √(χ²/ν) (NIST StRD / unweighted convention).
    pub fn se_scaled(&self) -> Vec<f64> {
        let s = self.reduced_chi2.sqrt();
        self.se_absolute().into_iter().map(|e| e * s).collect()
    }

    /// Standard errors scaled by √max(1, χ²/ν): absolute unless the model misfits beyond σ
    /// (absolute when ν = 0).
    pub fn se_conservative(&self) -> Vec<f64> {
        // With no degrees of freedom χ²/ν is undefined: keep the absolute errors.
        let s = if self.reduced_chi2.is_finite() {
            self.reduced_chi2.max(1.0).sqrt()
        } else {
            1.0
        };
        self.se_absolute().into_iter().map(|e| e * s).collect()
    }

    /// Index of the parameter called `name`.
    pub fn index_of(&self, name: &str) -> Option<usize> {
        self.names.iter().position(|n| n == name)
    }

    /// Covariance element (i, j) (absolute σ), NaN when unavailable.
    pub fn covariance_at(&self, i: usize, j: usize) -> f64 {
        let n = self.params.len();
        match &self.covariance {
            Some(c) if i < n && j < n => c[i * n + j],
            _ => f64::NAN,
        }
    }
}

/// Internal: the data of one problem, validated.
struct Work<'p, 'a> {
    problem: &'p LeastSquares<'a>,
    weights_sqrt: Vec<f64>,
    n_params: usize,
    free: Vec<usize>,
    lower: Vec<f64>,
    upper: Vec<f64>,
    typical: Vec<f64>,
    use_analytic: bool,
}

impl Work<'_, '_> {
    /// Scaled residuals r_i = (y_i − f_i)/σ_i; false when any is non-finite.
    fn residuals(&self, p: &[f64], r: &mut [f64]) -> bool {
        for (i, ri) in r.iter_mut().enumerate() {
            *ri = (self.problem.y[i] - (self.problem.model)(p, i)) * self.weights_sqrt[i];
            if !ri.is_finite() {
                return false;
            }
        }
        true
    }

    /// χ² in a fixed order.
    fn chi2(r: &[f64]) -> f64 {
        let mut s = 0.0;
        for v in r {
            s += v * v;
        }
        s
    }

    /// Scaled model Jacobian G (n × n_free, row-major) at p; false when non-finite.
    fn jacobian(&self, p: &[f64], g: &mut [f64]) -> bool {
        let n = self.problem.y.len();
        let nf = self.free.len();
        if self.use_analytic {
            if let Some(grad) = self.problem.gradient {
                let mut out = vec![0.0; self.n_params];
                for i in 0..n {
                    grad(p, i, &mut out);
                    for (k, &j) in self.free.iter().enumerate() {
                        g[i * nf + k] = out[j] * self.weights_sqrt[i];
                    }
                }
                return g.iter().all(|v| v.is_finite());
            }
        }
        let mut q = p.to_vec();
        for (k, &j) in self.free.iter().enumerate() {
            let pj = p[j];
            let h = CBRT_EPS * pj.abs().max(1e-3 * self.typical[j]).max(1e-300);
            let (lo, hi) = (self.lower[j], self.upper[j]);
            // Choose the stencil that stays inside the box.
            let central = pj - h >= lo && pj + h <= hi;
            for i in 0..n {
                let d = if central {
                    q[j] = pj + h;
                    let fp = (self.problem.model)(&q, i);
                    q[j] = pj - h;
                    let fm = (self.problem.model)(&q, i);
                    (fp - fm) / (2.0 * h)
                } else {
                    // One-sided, second order: (−3f0 + 4f1 − f2)/(2s), s = ±h.
                    let s = if pj + 2.0 * h <= hi { h } else { -h };
                    q[j] = pj;
                    let f0 = (self.problem.model)(&q, i);
                    q[j] = pj + s;
                    let f1 = (self.problem.model)(&q, i);
                    q[j] = pj + 2.0 * s;
                    let f2 = (self.problem.model)(&q, i);
                    (-3.0 * f0 + 4.0 * f1 - f2) / (2.0 * s)
                };
                g[i * nf + k] = d * self.weights_sqrt[i];
            }
            q[j] = pj;
        }
        g.iter().all(|v| v.is_finite())
    }
}

/// ‖D^{1/2}δ‖ over the free parameters.
fn scaled_norm(step: &[f64], diag_scale: &[f64]) -> f64 {
    let mut s = 0.0;
    for (k, d) in step.iter().enumerate() {
        let w = if diag_scale[k] > 0.0 {
            diag_scale[k]
        } else {
            1.0
        };
        s += w * d * d;
    }
    s.sqrt()
}

/// Accumulate A = GᵀG and b = Gᵀr (fixed loop order).
fn normal_equations(g: &[f64], r: &[f64], nf: usize) -> (Vec<f64>, Vec<f64>) {
    let n = r.len();
    let mut a = vec![0.0; nf * nf];
    let mut b = vec![0.0; nf];
    for i in 0..n {
        let row = &g[i * nf..(i + 1) * nf];
        for j in 0..nf {
            b[j] += row[j] * r[i];
            for k in 0..=j {
                a[j * nf + k] += row[j] * row[k];
            }
        }
    }
    for j in 0..nf {
        for k in 0..j {
            a[k * nf + j] = a[j * nf + k];
        }
    }
    (a, b)
}

/// Solve the symmetric positive-definite system M x = b (M row-major m×m) by faer's Cholesky.
fn solve_spd(m: &[f64], b: &[f64]) -> Option<Vec<f64>> {
    let n = b.len();
    if n == 0 {
        return Some(Vec::new());
    }
    let mat = Mat::<f64>::from_fn(n, n, |i, j| m[i * n + j]);
    let llt = mat.llt(Side::Lower).ok()?;
    let rhs = Mat::<f64>::from_fn(n, 1, |i, _| b[i]);
    let x = llt.solve(&rhs);
    let out: Vec<f64> = (0..n).map(|i| x[(i, 0)]).collect();
    if out.iter().all(|v| v.is_finite()) {
        Some(out)
    } else {
        None
    }
}

/// Inverse of a symmetric positive-definite matrix by faer's Cholesky (None when not SPD).
fn inverse_spd(m: &[f64], n: usize) -> Option<Vec<f64>> {
    if n == 0 {
        return Some(Vec::new());
    }
    let mat = Mat::<f64>::from_fn(n, n, |i, j| m[i * n + j]);
    let llt = mat.llt(Side::Lower).ok()?;
    let inv = llt.inverse();
    let mut out = vec![0.0; n * n];
    for i in 0..n {
        for j in 0..n {
            // Symmetrise explicitly so C is exactly symmetric.
            out[i * n + j] = 0.5 * (inv[(i, j)] + inv[(j, i)]);
        }
    }
    if out.iter().all(|v| v.is_finite()) {
        Some(out)
    } else {
        None
    }
}

fn invalid(params: &[Parameter], n_points: usize, reason: String) -> LmFit {
    LmFit {
        names: params.iter().map(|p| p.name.clone()).collect(),
        params: params.iter().map(|p| p.start).collect(),
        fixed: params.iter().map(|p| p.fixed).collect(),
        at_bound: vec![false; params.len()],
        covariance: None,
        chi2: f64::NAN,
        dof: 0,
        reduced_chi2: f64::NAN,
        r_squared: f64::NAN,
        r_squared_weighted: f64::NAN,
        n_points,
        iterations: 0,
        chi2_evaluations: 0,
        outcome: LmOutcome::Invalid(reason),
    }
}

/// Fit `problem` starting from `params` (see the module documentation for the algorithm).
/// Never panics: inconsistent inputs give [`LmOutcome::Invalid`]. The phases: validation
/// ([`Work::new`]), the start ([`Iterate::start`]), the iterations ([`Iterate::run`], each
/// one damped step accepted by [`Iterate::accept_a_step`]) and the statistics at the final
/// point ([`Iterate::finish`]).
pub fn levenberg_marquardt(
    problem: &LeastSquares<'_>,
    params: &[Parameter],
    options: &LmOptions,
) -> LmFit {
    let work = match Work::new(problem, params, options) {
        Ok(w) => w,
        Err(reason) => return invalid(params, problem.y.len(), reason),
    };
    let Some(mut it) = Iterate::start(&work, params, options) else {
        let reason = "model is not finite at the start".to_string();
        return invalid(params, problem.y.len(), reason);
    };
    let outcome = it.run(&work, options);
    it.finish(&work, params, outcome)
}

impl<'p, 'a> Work<'p, 'a> {
    /// The problem and its parameters checked for consistency (the reason when they are not).
    fn new(
        problem: &'p LeastSquares<'a>,
        params: &[Parameter],
        options: &LmOptions,
    ) -> Result<Self, String> {
        let n = problem.y.len();
        if let Some(s) = problem.sigma {
            if s.len() != n {
                return Err(format!("{} sigmas for {} points", s.len(), n));
            }
            if let Some(i) = s.iter().position(|v| !(v.is_finite() && *v > 0.0)) {
                return Err(format!(
                    "sigma[{i}] = {} is not a positive finite number",
                    s[i]
                ));
            }
        }
        if let Some(i) = problem.y.iter().position(|v| !v.is_finite()) {
            return Err(format!("y[{i}] is not finite"));
        }
        for p in params {
            if !p.start.is_finite() {
                return Err(format!("start of {} is not finite", p.name));
            }
            if !(p.fixed || (p.lower <= p.start && p.start <= p.upper)) {
                return Err(format!(
                    "start of {} = {} lies outside [{}, {}]",
                    p.name, p.start, p.lower, p.upper
                ));
            }
        }
        let free: Vec<usize> = (0..params.len()).filter(|&j| !params[j].fixed).collect();
        let nf = free.len();
        if nf == 0 {
            return Err("no free parameter".to_string());
        }
        if n < nf {
            return Err(format!("{n} points for {nf} free parameters"));
        }
        let weights_sqrt: Vec<f64> = match problem.sigma {
            Some(s) => s.iter().map(|v| 1.0 / v).collect(),
            None => vec![1.0; n],
        };
        Ok(Work {
            problem,
            weights_sqrt,
            n_params: params.len(),
            free,
            lower: params.iter().map(|p| p.lower).collect(),
            upper: params.iter().map(|p| p.upper).collect(),
            typical: params
                .iter()
                .map(|p| if p.start != 0.0 { p.start.abs() } else { 1.0 })
                .collect(),
            use_analytic: options.jacobian == JacobianMethod::Analytic
                && problem.gradient.is_some(),
        })
    }
}

/// The state of the iterations.
struct Iterate {
    /// Parameters (all, fixed ones included).
    p: Vec<f64>,
    /// Scaled residuals at `p`, and scratch for a trial point's.
    r: Vec<f64>,
    r_trial: Vec<f64>,
    chi2: f64,
    /// Scaled Jacobian at `p` (n × n_free) and whether it is finite.
    g: Vec<f64>,
    have_jac: bool,
    /// Damping and its growth factor.
    lambda: f64,
    nu: f64,
    /// Running maximum of the normal matrix's diagonal (MINPACK's D).
    diag_scale: Vec<f64>,
    /// Trust radius in the scaled norm ‖D^{1/2}δ‖ (NaN until the first Jacobian).
    radius: f64,
    iterations: usize,
    evals: usize,
}

/// What one trial step did.
enum Step {
    /// Accepted; `Some` when the fit has converged there.
    Accepted(Option<LmOutcome>),
    /// Rejected; `Some` when no step can be accepted any more.
    Rejected(Option<LmOutcome>),
}

impl Iterate {
    /// The state at the start (None when the model is not finite there).
    fn start(work: &Work<'_, '_>, params: &[Parameter], options: &LmOptions) -> Option<Self> {
        let n = work.problem.y.len();
        let nf = work.free.len();
        let p: Vec<f64> = params.iter().map(|q| q.start).collect();
        let mut r = vec![0.0; n];
        if !work.residuals(&p, &mut r) {
            return None;
        }
        let chi2 = Work::chi2(&r);
        let mut g = vec![0.0; n * nf];
        let have_jac = work.jacobian(&p, &mut g);
        Some(Iterate {
            p,
            r,
            r_trial: vec![0.0; n],
            chi2,
            g,
            have_jac,
            lambda: options.initial_lambda,
            nu: 2.0,
            diag_scale: vec![0.0f64; nf],
            radius: f64::NAN,
            iterations: 0,
            evals: 1,
        })
    }

    /// Iterate until a termination test holds or the iteration budget is spent.
    fn run(&mut self, work: &Work<'_, '_>, options: &LmOptions) -> LmOutcome {
        let free = &work.free;
        let nf = free.len();
        while self.iterations < options.max_iterations {
            if !self.have_jac {
                return LmOutcome::Stalled("Jacobian is not finite".to_string());
            }
            if self.chi2 == 0.0 {
                return LmOutcome::Converged(Termination::ZeroResidual);
            }
            let (a, b) = normal_equations(&self.g, &self.r, nf);
            for k in 0..nf {
                self.diag_scale[k] = self.diag_scale[k].max(a[k * nf + k]);
            }
            if self.radius.is_nan() {
                // MINPACK: factor 100 × ‖D^{1/2}p₀‖; here TRUST_FACTOR, safer for far starts.
                let mut norm2 = 0.0;
                for (k, &j) in free.iter().enumerate() {
                    norm2 += self.diag_scale[k] * self.p[j] * self.p[j];
                }
                self.radius = if norm2 > 0.0 {
                    TRUST_FACTOR * norm2.sqrt()
                } else {
                    TRUST_FACTOR
                };
            }
            // Active set: parameters on a bound whose descent direction (b_k) points outwards.
            let active: Vec<bool> = (0..nf)
                .map(|k| {
                    let j = free[k];
                    (self.p[j] >= work.upper[j] && b[k] > 0.0)
                        || (self.p[j] <= work.lower[j] && b[k] < 0.0)
                })
                .collect();
            // Gradient test on the inactive components.
            let mut cos_max: f64 = 0.0;
            for k in 0..nf {
                if !active[k] && a[k * nf + k] > 0.0 {
                    cos_max = cos_max.max(b[k].abs() / (a[k * nf + k] * self.chi2).sqrt());
                }
            }
            if cos_max <= options.gtol {
                return LmOutcome::Converged(Termination::SmallGradient);
            }
            let idx: Vec<usize> = (0..nf).filter(|&k| !active[k]).collect();
            if let Some(outcome) = self.accept_a_step(work, options, (&a, &b), &idx, cos_max) {
                return outcome;
            }
        }
        LmOutcome::MaxIterations
    }

    /// Raise λ until a step is accepted (None: go on iterating) or the fit ends (Some).
    fn accept_a_step(
        &mut self,
        work: &Work<'_, '_>,
        options: &LmOptions,
        (a, b): (&[f64], &[f64]),
        idx: &[usize],
        cos_max: f64,
    ) -> Option<LmOutcome> {
        loop {
            self.iterations += 1;
            if self.iterations > options.max_iterations {
                return Some(LmOutcome::MaxIterations);
            }
            if self.lambda.is_nan() || self.lambda >= 1e20 {
                return Some(LmOutcome::Stalled(format!(
                    "damping exceeded 1e20 at chi2 = {:e}",
                    self.chi2
                )));
            }
            let Some(delta_red) = self.damped_solution(a, b, idx, work.free.len()) else {
                continue;
            };
            match self.try_step(work, options, (a, b), idx, &delta_red, cos_max) {
                Step::Accepted(end) => return end,
                Step::Rejected(Some(end)) => return Some(end),
                Step::Rejected(None) => {}
            }
        }
    }

    /// The damped system's solution on the inactive parameters `idx`, with λ raised until the
    /// scaled step ‖D^{1/2}δ‖ fits the trust radius (MINPACK's step bound); None when no
    /// solve succeeded within 200 tries.
    fn damped_solution(
        &mut self,
        a: &[f64],
        b: &[f64],
        idx: &[usize],
        nf: usize,
    ) -> Option<Vec<f64>> {
        let m = idx.len();
        let diag = &self.diag_scale;
        let scale = |ku: usize| if diag[ku] > 0.0 { diag[ku] } else { 1.0 };
        for _ in 0..200 {
            let mut mm = vec![0.0; m * m];
            let mut bb = vec![0.0; m];
            for (u, &ku) in idx.iter().enumerate() {
                bb[u] = b[ku];
                for (v, &kv) in idx.iter().enumerate() {
                    mm[u * m + v] = a[ku * nf + kv];
                }
                mm[u * m + u] += self.lambda * scale(ku);
            }
            match solve_spd(&mm, &bb) {
                Some(d) => {
                    let mut norm2 = 0.0;
                    for (u, &ku) in idx.iter().enumerate() {
                        norm2 += scale(ku) * d[u] * d[u];
                    }
                    if norm2.sqrt() <= self.radius * (1.0 + 1e-12)
                        || self.lambda.is_nan()
                        || self.lambda >= 1e20
                    {
                        return Some(d);
                    }
                    self.lambda *= 2.0;
                }
                None => {
                    self.lambda *= self.nu;
                    self.nu *= 2.0;
                }
            }
        }
        None
    }

    /// Try the step `delta_red` (on the parameters `idx`, projected onto the box): accept it
    /// when χ² falls (then adapt λ and the radius, and test convergence), else shrink.
    fn try_step(
        &mut self,
        work: &Work<'_, '_>,
        options: &LmOptions,
        (a, b): (&[f64], &[f64]),
        idx: &[usize],
        delta_red: &[f64],
        cos_max: f64,
    ) -> Step {
        let free = &work.free;
        let nf = free.len();
        let p = &self.p;
        let mut p_trial = p.clone();
        for (u, &ku) in idx.iter().enumerate() {
            let j = free[ku];
            p_trial[j] = (p[j] + delta_red[u]).clamp(work.lower[j], work.upper[j]);
        }
        // Actual step after projection, and the predicted reduction of the linear model:
        // χ²(p) − ‖r − Gδ‖² = 2δᵀb − δᵀAδ.
        let step: Vec<f64> = free.iter().map(|&j| p_trial[j] - p[j]).collect();
        let mut pred = 0.0;
        for k in 0..nf {
            let mut ad = 0.0;
            for l in 0..nf {
                ad += a[k * nf + l] * step[l];
            }
            pred += 2.0 * step[k] * b[k] - step[k] * ad;
        }
        let small_step = free
            .iter()
            .enumerate()
            .all(|(k, &j)| step[k].abs() <= options.xtol * (p[j].abs() + options.xtol));
        self.evals += 1;
        let finite = work.residuals(&p_trial, &mut self.r_trial);
        let chi2_trial = if finite {
            Work::chi2(&self.r_trial)
        } else {
            f64::INFINITY
        };
        let actual = self.chi2 - chi2_trial;
        let rho = if pred > 0.0 { actual / pred } else { -1.0 };
        if finite && actual >= 0.0 && (rho > 0.0 || (actual == 0.0 && small_step)) {
            let rel_actual = actual / self.chi2;
            let rel_pred = pred / self.chi2;
            let lambda_used = self.lambda;
            self.p = p_trial;
            std::mem::swap(&mut self.r, &mut self.r_trial);
            self.chi2 = chi2_trial;
            self.have_jac = work.jacobian(&self.p, &mut self.g);
            let t = 2.0 * rho - 1.0;
            self.lambda *= (1.0 - t * t * t).max(1.0 / 3.0);
            self.nu = 2.0;
            let snorm = scaled_norm(&step, &self.diag_scale);
            if rho > 0.75 {
                self.radius = self.radius.max(3.0 * snorm);
            } else if rho < 0.25 {
                self.radius = self.radius.min(0.5 * snorm.max(self.radius * 1e-3));
            }
            if small_step && (lambda_used < 1.0 || cos_max < 1e-6) {
                return Step::Accepted(Some(LmOutcome::Converged(Termination::SmallStep)));
            }
            if rel_actual <= options.ftol && rel_pred <= options.ftol {
                return Step::Accepted(Some(LmOutcome::Converged(Termination::SmallReduction)));
            }
            return Step::Accepted(None);
        }
        if small_step && self.lambda > 1.0 {
            // The damped step no longer moves the parameters: no descent is left at this
            // resolution. Converged in the step sense only if the gradient is also small.
            return Step::Rejected(Some(if cos_max <= 1e-6 {
                LmOutcome::Converged(Termination::SmallStep)
            } else {
                LmOutcome::Stalled(format!(
                    "steps below xtol do not reduce chi2 (gradient cosine {cos_max:e})"
                ))
            }));
        }
        self.radius = 0.5 * scaled_norm(&step, &self.diag_scale).max(self.radius * 1e-3);
        self.lambda *= self.nu;
        self.nu *= 2.0;
        Step::Rejected(None)
    }

    /// The fit at the final point: covariance, χ² per degree of freedom, R², bounds hit.
    fn finish(self, work: &Work<'_, '_>, params: &[Parameter], outcome: LmOutcome) -> LmFit {
        let problem = work.problem;
        let (free, nf) = (&work.free, work.free.len());
        let n = problem.y.len();
        let p = self.p;
        let dof = n.saturating_sub(nf);
        let reduced_chi2 = if dof > 0 {
            self.chi2 / dof as f64
        } else {
            f64::NAN
        };
        let mut g_final = vec![0.0; n * nf];
        let covariance = if work.jacobian(&p, &mut g_final) {
            let (a, _) = normal_equations(&g_final, &self.r, nf);
            inverse_spd(&a, nf).map(|c| {
                let np = params.len();
                let mut full = vec![0.0; np * np];
                for (u, &ju) in free.iter().enumerate() {
                    for (v, &jv) in free.iter().enumerate() {
                        full[ju * np + jv] = c[u * nf + v];
                    }
                }
                full
            })
        } else {
            None
        };
        let (r2, r2w) = r_squared(problem, &p);
        let at_bound = (0..params.len())
            .map(|j| !params[j].fixed && (p[j] <= params[j].lower || p[j] >= params[j].upper))
            .collect();
        LmFit {
            names: params.iter().map(|q| q.name.clone()).collect(),
            params: p,
            fixed: params.iter().map(|q| q.fixed).collect(),
            at_bound,
            covariance,
            chi2: self.chi2,
            dof,
            reduced_chi2,
            r_squared: r2,
            r_squared_weighted: r2w,
            n_points: n,
            iterations: self.iterations,
            chi2_evaluations: self.evals,
            outcome,
        }
    }
}

/// Ordinary and weighted R² of the model at `p`.
fn r_squared(problem: &LeastSquares<'_>, p: &[f64]) -> (f64, f64) {
    let n = problem.y.len();
    let w = |i: usize| problem.sigma.map_or(1.0, |s| 1.0 / (s[i] * s[i]));
    let (mut sy, mut sw, mut swy) = (0.0, 0.0, 0.0);
    for i in 0..n {
        sy += problem.y[i];
        sw += w(i);
        swy += w(i) * problem.y[i];
    }
    let mean = sy / n as f64;
    let wmean = swy / sw;
    let (mut ss_res, mut ss_tot, mut wss_res, mut wss_tot) = (0.0, 0.0, 0.0, 0.0);
    for i in 0..n {
        let e = problem.y[i] - (problem.model)(p, i);
        ss_res += e * e;
        ss_tot += (problem.y[i] - mean) * (problem.y[i] - mean);
        wss_res += w(i) * e * e;
        wss_tot += w(i) * (problem.y[i] - wmean) * (problem.y[i] - wmean);
    }
    (1.0 - ss_res / ss_tot, 1.0 - wss_res / wss_tot)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Fit `model` to `y` (weights 1/σ² when `sigma` is given) with a finite-difference Jacobian.
    fn fit_to(
        y: &[f64],
        sigma: Option<&[f64]>,
        model: &ModelFn,
        params: &[Parameter],
        opts: &LmOptions,
    ) -> LmFit {
        let prob = LeastSquares {
            y,
            sigma,
            model,
            gradient: None,
        };
        levenberg_marquardt(&prob, params, opts)
    }

    #[test]
    fn straight_line_is_exact_in_one_step_family() {
        let x = [0.0, 1.0, 2.0, 3.0, 4.0];
        let y: Vec<f64> = x.iter().map(|v| 2.0 + 0.5 * v).collect();
        let model = |p: &[f64], i: usize| p[0] + p[1] * x[i];
        let fit = fit_to(
            &y,
            None,
            &model,
            &[Parameter::free("a", 0.0), Parameter::free("b", 0.0)],
            &LmOptions::default(),
        );
        assert!(fit.converged(), "{:?}", fit.outcome);
        assert!((fit.params[0] - 2.0).abs() < 1e-12 && (fit.params[1] - 0.5).abs() < 1e-12);
    }

    /// Straight line with constant σ: C = σ²(XᵀX)⁻¹ in closed form, and the three conventions.
    #[test]
    fn standard_errors_match_the_closed_form() {
        let x = [0.0, 1.0, 2.0, 3.0, 4.0, 5.0];
        let y = [1.1, 2.9, 5.2, 6.8, 9.1, 11.0];
        let sigma = [0.2; 6];
        let model = |p: &[f64], i: usize| p[0] + p[1] * x[i];
        let fit = fit_to(
            &y,
            Some(&sigma),
            &model,
            &[Parameter::free("a", 0.0), Parameter::free("b", 0.0)],
            &LmOptions::default(),
        );
        assert!(fit.converged(), "{:?}", fit.outcome);
        let n = x.len() as f64;
        let (sx, sxx) = (x.iter().sum::<f64>(), x.iter().map(|v| v * v).sum::<f64>());
        let det = n * sxx - sx * sx;
        let var_a = 0.04 * sxx / det;
        let var_b = 0.04 * n / det;
        let se = fit.se_absolute();
        assert!(
            (se[0] - var_a.sqrt()).abs() < 1e-9 * var_a.sqrt(),
            "{} vs {}",
            se[0],
            var_a.sqrt()
        );
        assert!((se[1] - var_b.sqrt()).abs() < 1e-9 * var_b.sqrt());
        assert!((fit.covariance_at(0, 1) - (-0.04 * sx / det)).abs() < 1e-9 * 0.04 * sx / det);
        assert_eq!(fit.dof, 4);
        let s = fit.reduced_chi2.sqrt();
        assert!((fit.se_scaled()[1] - se[1] * s).abs() < 1e-15);
        assert!((fit.se_conservative()[1] - se[1] * s.max(1.0)).abs() < 1e-15);
    }

    #[test]
    fn invalid_inputs_are_reported_not_panicked() {
        let y = [1.0, 2.0];
        let model = |p: &[f64], _i: usize| p[0];
        let sigma = [1.0, 0.0];
        let fit = fit_to(
            &y,
            Some(&sigma),
            &model,
            &[Parameter::free("a", 0.0)],
            &LmOptions::default(),
        );
        assert!(matches!(fit.outcome, LmOutcome::Invalid(_)));
        let fit = fit_to(
            &y,
            None,
            &model,
            &[Parameter::bounded("a", 5.0, 0.0, 1.0)],
            &LmOptions::default(),
        );
        assert!(matches!(fit.outcome, LmOutcome::Invalid(_)));
        let fit = fit_to(
            &y,
            None,
            &model,
            &[
                Parameter::free("a", 0.0),
                Parameter::free("b", 0.0),
                Parameter::free("c", 0.0),
            ],
            &LmOptions::default(),
        );
        assert!(matches!(fit.outcome, LmOutcome::Invalid(_)));
    }

    #[test]
    fn bound_is_respected_and_flagged() {
        // Data want a = 3 but a ≤ 2.
        let y = [3.0, 3.0, 3.0];
        let model = |p: &[f64], _i: usize| p[0];
        let fit = fit_to(
            &y,
            None,
            &model,
            &[Parameter::bounded("a", 0.5, 0.0, 2.0)],
            &LmOptions::default(),
        );
        assert!(fit.converged(), "{:?}", fit.outcome);
        assert_eq!(fit.params[0], 2.0);
        assert!(fit.at_bound[0]);
    }

    #[test]
    fn iteration_limit_is_reported() {
        let x = [1.0, 2.0, 3.0, 4.0];
        let y = [2.7, 7.4, 20.1, 54.6];
        let model = |p: &[f64], i: usize| p[0] * (p[1] * x[i]).exp();
        let opts = LmOptions {
            max_iterations: 2,
            ..LmOptions::default()
        };
        let fit = fit_to(
            &y,
            None,
            &model,
            &[Parameter::free("a", 0.1), Parameter::free("b", 0.1)],
            &opts,
        );
        assert_eq!(fit.outcome, LmOutcome::MaxIterations);
        assert!(!fit.converged());
    }
}
