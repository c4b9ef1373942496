//! The fitter on synthetic data from the paper's equations: noiseless data must give the
//! generating parameters back to 1e-8 relative; noisy data must put the truth inside the reported
//! 2σ in at least 90 % of 200 seeded trials.

use granrheo_analysis::fit::{
    levenberg_marquardt, JacobianMethod, LeastSquares, LmFit, LmOptions, Parameter,
};
use granrheo_analysis::models;
use rand_chacha::rand_core::{RngCore, SeedableRng};
use rand_chacha::ChaCha20Rng;

fn log_space(lo: f64, hi: f64, n: usize) -> Vec<f64> {
    (0..n)
        .map(|k| lo * (hi / lo).powf(k as f64 / (n - 1) as f64))
        .collect()
}

/// Fit y = f(p, x) from `start` (unit weights unless `sigma`).
fn fit_xy(
    f: &dyn Fn(&[f64], f64) -> f64,
    x: &[f64],
    y: &[f64],
    sigma: Option<&[f64]>,
    params: &[Parameter],
) -> LmFit {
    let model = |p: &[f64], i: usize| f(p, x[i]);
    let problem = LeastSquares {
        y,
        sigma,
        model: &model,
        gradient: None,
    };
    levenberg_marquardt(&problem, params, &LmOptions::default())
}

fn assert_recovers(
    name: &str,
    f: &dyn Fn(&[f64], f64) -> f64,
    x: &[f64],
    truth: &[f64],
    start: &[Parameter],
) {
    let y: Vec<f64> = x.iter().map(|&v| f(truth, v)).collect();
    let fit = fit_xy(f, x, &y, None, start);
    assert!(fit.converged(), "{name}: {:?}", fit.outcome);
    for (k, t) in truth.iter().enumerate() {
        let rel = ((fit.params[k] - t) / t).abs();
        assert!(
            rel < 1e-8,
            "{name}: {} = {:.15e}, truth {t:e}, rel {rel:e}",
            fit.names[k],
            fit.params[k]
        );
    }
    assert!(fit.r_squared > 1.0 - 1e-12, "{name}: R² {}", fit.r_squared);
}

fn free(names: &[&str], start: &[f64]) -> Vec<Parameter> {
    names
        .iter()
        .zip(start)
        .map(|(n, s)| Parameter::free(n, *s))
        .collect()
}

#[test]
fn noiseless_eq1_mu_of_i() {
    let x = log_space(1e-3, 0.8, 9);
    let f = |p: &[f64], i: f64| models::mu_of_i(i, p[0], p[1], p[2]);
    assert_recovers(
        "Eq1",
        &f,
        &x,
        &[0.25, 0.62, 0.12],
        &free(&["mu_s", "mu_1", "I0"], &[0.2, 0.5, 0.3]),
    );
}

#[test]
fn noiseless_eq1_with_analytic_gradient() {
    let x = log_space(1e-3, 0.8, 9);
    let truth = [0.25, 0.62, 0.12];
    let y: Vec<f64> = x
        .iter()
        .map(|&i| models::mu_of_i(i, truth[0], truth[1], truth[2]))
        .collect();
    let model = |p: &[f64], k: usize| models::mu_of_i(x[k], p[0], p[1], p[2]);
    let grad = |p: &[f64], k: usize, out: &mut [f64]| {
        out.copy_from_slice(&models::mu_of_i_gradient(x[k], p[0], p[1], p[2]));
    };
    let problem = LeastSquares {
        y: &y,
        sigma: None,
        model: &model,
        gradient: Some(&grad),
    };
    let opts = LmOptions {
        jacobian: JacobianMethod::Analytic,
        ..LmOptions::default()
    };
    let fit = levenberg_marquardt(
        &problem,
        &free(&["mu_s", "mu_1", "I0"], &[0.2, 0.5, 0.3]),
        &opts,
    );
    assert!(fit.converged());
    for (got, want) in fit.params.iter().zip(truth) {
        assert!(((got - want) / want).abs() < 1e-8, "{got} vs {want}");
    }
}

#[test]
fn noiseless_phi_of_i_alpha_free_and_fixed() {
    let x = log_space(1e-3, 0.8, 9);
    let f = |p: &[f64], i: f64| models::phi_of_i(i, p[0], p[1], p[2]);
    assert_recovers(
        "phi(I)",
        &f,
        &x,
        &[0.61, 0.35, 0.8],
        &free(&["phi_m", "beta_phi", "alpha"], &[0.6, 0.2, 1.0]),
    );
    // α held at 1: the other two are recovered exactly from α = 1 data.
    let truth = [0.59, 0.42, 1.0];
    let y: Vec<f64> = x.iter().map(|&i| f(&truth, i)).collect();
    let params = [
        Parameter::free("phi_m", 0.6),
        Parameter::free("beta_phi", 0.2),
        Parameter::fixed("alpha", 1.0),
    ];
    let fit = fit_xy(&f, &x, &y, None, &params);
    assert!(fit.converged());
    assert!(
        ((fit.params[0] - 0.59) / 0.59).abs() < 1e-8
            && ((fit.params[1] - 0.42) / 0.42).abs() < 1e-8
    );
    assert_eq!(fit.params[2], 1.0);
    assert!(fit.se_absolute()[2].is_nan());
    assert_eq!(fit.dof, 7);
}

#[test]
fn noiseless_eq3_eq4() {
    let mu_p = [1e-5, 1e-4, 1e-3, 1e-2, 0.05, 0.1, 0.2, 0.4];
    let f3 = |p: &[f64], m: f64| models::mu_s_of_mu_p(m, p[0], p[1], p[2]);
    assert_recovers(
        "Eq3",
        &f3,
        &mu_p,
        &[0.13, 0.28, 0.1],
        &free(&["mu_c", "delta_mu", "mu_0"], &[0.1, 0.3, 0.05]),
    );
    let f4 = |p: &[f64], m: f64| models::phi_m_of_mu_p(m, p[0], p[1], p[2]);
    assert_recovers(
        "Eq4",
        &f4,
        &mu_p,
        &[0.625, 0.048, 0.1],
        &free(&["phi_1", "delta_phi", "mu_0"], &[0.6, 0.03, 0.05]),
    );
}

#[test]
fn noiseless_eq8() {
    let m = log_space(1e-3, 2.0, 12);
    let f8a = |p: &[f64], x: f64| models::mu_excess_of_m(x, p[0], p[1]);
    assert_recovers(
        "Eq8a",
        &f8a,
        &m,
        &[0.35, 0.45],
        &free(&["delta_mu_m", "M0"], &[0.2, 0.2]),
    );
    let f8b = |p: &[f64], x: f64| models::phi_deficit_of_m(x, p[0], p[1], p[2]);
    assert_recovers(
        "Eq8b",
        &f8b,
        &m,
        &[0.634, 0.12, 0.7],
        &free(&["phi_J", "beta_phi", "alpha"], &[0.6, 0.2, 0.9]),
    );
}

#[test]
fn noiseless_eq9_both_forms() {
    let r: Vec<f64> = (0..10).map(|k| 0.80 + 0.019 * k as f64).collect();
    let fp = |p: &[f64], x: f64| models::viscosity_printed(x, p[0], p[1]);
    assert_recovers(
        "Eq9 printed",
        &fp,
        &r,
        &[0.08, 1.25],
        &free(&["prefactor", "zeta"], &[0.1, 1.0]),
    );
    let fd = |p: &[f64], x: f64| models::viscosity_diverging(x, p[0], p[1]);
    assert_recovers(
        "Eq9 diverging",
        &fd,
        &r,
        &[0.08, 1.25],
        &free(&["prefactor", "zeta"], &[0.1, 1.0]),
    );
}

#[test]
fn noiseless_theta_models() {
    let x = log_space(1e-3, 1.0, 10);
    let fpow = |p: &[f64], v: f64| models::power_law(v, p[0], p[1]);
    assert_recovers(
        "power law",
        &fpow,
        &x,
        &[0.7, 1.6],
        &free(&["c", "xi"], &[1.0, 1.0]),
    );
    let fb = |p: &[f64], v: f64| models::broken_power_law_ln(v, p[0], p[1], p[2], p[3], 0.25);
    let x = log_space(1e-3, 3.0, 14);
    assert_recovers(
        "broken power law",
        &fb,
        &x,
        &[0.4, 0.3, 1.5, (0.1f64).ln()],
        &free(
            &["ln_y_t", "k1", "k2", "ln_M_t"],
            &[0.2, 0.5, 1.0, (0.05f64).ln()],
        ),
    );
    let ft = |p: &[f64], v: f64| models::plateau_transition(v, p[0], p[1], p[2]);
    let x = log_space(1e-6, 1.0, 14);
    assert_recovers(
        "plateau",
        &ft,
        &x,
        &[1.65, 0.01, 0.3],
        &free(&["y0", "theta_t", "k"], &[1.5, 0.03, 0.5]),
    );
}

/// Standard normal deviates by Box–Muller from the raw ChaCha20 stream.
struct Gauss(ChaCha20Rng);
impl Gauss {
    fn uniform(&mut self) -> f64 {
        // (k + 0.5)/2^53: uniform on (0, 1), never 0.
        ((self.0.next_u64() >> 11) as f64 + 0.5) * (1.0 / 9_007_199_254_740_992.0)
    }
    fn normal(&mut self) -> f64 {
        let (u1, u2) = (self.uniform(), self.uniform());
        (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
    }
}

/// Eq. 1 with Gaussian noise of known σ: coverage of the reported 2σ intervals over 200 trials.
#[test]
fn noisy_eq1_coverage_of_two_sigma() {
    let x = log_space(1e-3, 0.8, 10);
    let truth = [0.25, 0.62, 0.12];
    let sigma_y: Vec<f64> = x.iter().map(|_| 0.004).collect();
    let f = |p: &[f64], i: f64| models::mu_of_i(i, p[0], p[1], p[2]);
    let mut g = Gauss(ChaCha20Rng::seed_from_u64(20240601));
    let trials = 200;
    let mut inside_abs = [0usize; 3];
    let mut inside_cons = [0usize; 3];
    let mut chi2_sum = 0.0;
    for _ in 0..trials {
        let y: Vec<f64> = x
            .iter()
            .zip(&sigma_y)
            .map(|(&i, s)| f(&truth, i) + s * g.normal())
            .collect();
        let fit = fit_xy(
            &f,
            &x,
            &y,
            Some(&sigma_y),
            &free(&["mu_s", "mu_1", "I0"], &[0.2, 0.5, 0.3]),
        );
        assert!(fit.converged(), "{:?}", fit.outcome);
        chi2_sum += fit.reduced_chi2;
        let (sa, sc) = (fit.se_absolute(), fit.se_conservative());
        // The conservative se is the absolute one scaled up by √(χ²/ν) when the scatter
        // exceeds the stated σ, and never scaled down.
        let scale = fit.reduced_chi2.sqrt().max(1.0);
        for k in 0..3 {
            assert!(
                (sc[k] / sa[k] - scale).abs() < 1e-12,
                "{} {}",
                sc[k] / sa[k],
                scale
            );
        }
        for k in 0..3 {
            let d = (fit.params[k] - truth[k]).abs();
            inside_abs[k] += usize::from(d <= 2.0 * sa[k]);
            inside_cons[k] += usize::from(d <= 2.0 * sc[k]);
        }
    }
    println!(
        "coverage (absolute se) {inside_abs:?}, (conservative se) {inside_cons:?} of {trials}"
    );
    let mean_chi2 = chi2_sum / trials as f64;
    println!("mean reduced chi2 {mean_chi2}");
    // E[χ²/ν] = 1; its standard error over 200 trials of ν = 7 is ≈ √(2/7)/√200 ≈ 0.038.
    assert!(
        (mean_chi2 - 1.0).abs() < 0.15,
        "mean reduced chi2 {mean_chi2}"
    );
    // A Gaussian 2σ interval covers 95.4 %: 190.8 ± 3.0 of 200. The bounds are ±2.5 of that
    // spread (these seeds give 192, 195, 193): an se 1.5× too wide covers 99.7 % and fails
    // the upper one nine times in ten, one 1.5× too narrow covers 82 % and always fails the
    // lower one.
    for (k, inside) in inside_abs.iter().enumerate() {
        assert!(
            (184..=198).contains(inside),
            "param {k}: {inside} of {trials} inside 2σ"
        );
    }
}
