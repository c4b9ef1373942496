//! campaign_fits on synthetic rows built from the paper's own equations and constants.

use granrheo_analysis::campaign::{campaign_fits, CampaignFitSettings, PaperValues};
use granrheo_analysis::case::{Estimate, ObservedCase};
use granrheo_analysis::fits::{
    mu_p_label, CampaignFits, EquationFit, FitStatus, FrictionalNumberSource, Group, Model,
};
use granrheo_analysis::models;
use rand_chacha::rand_core::{RngCore, SeedableRng};
use rand_chacha::ChaCha20Rng;

const MU_P: [f64; 5] = [1e-5, 1e-3, 0.03, 0.1, 0.4];

fn est(mean: f64, se: f64) -> Estimate {
    Estimate {
        mean,
        se,
        n_eff: 20.0,
    }
}

fn inertial_numbers() -> Vec<f64> {
    (0..7)
        .map(|k| 1e-3 * (600.0f64).powf(k as f64 / 6.0))
        .collect()
}

/// Rows from Eq. 3 + Eq. 8a (μ_eff), Eq. 4 + φ_s = φ_m/(1 + b I) (φ_s), Θ = 0.5 I^(1 + 2.5 μ_p).
fn synthetic_rows(p: &PaperValues) -> Vec<ObservedCase> {
    let mut rows = Vec::new();
    for (a, &mu_p) in MU_P.iter().enumerate() {
        for (b, &i) in inertial_numbers().iter().enumerate() {
            let mu_s = models::mu_s_of_mu_p(mu_p, p.mu_c, p.delta_mu, p.mu_0);
            let m = models::frictional_number(i, mu_p, p.mu_fl, p.beta);
            let mu = mu_s + models::mu_excess_of_m(m, p.delta_mu_m, p.m0);
            let phi_m = models::phi_m_of_mu_p(mu_p, p.phi_1, p.delta_phi, p.mu_0);
            let phi = models::phi_of_i(i, phi_m, 0.3 + mu_p, 1.0);
            let theta = 0.5 * i.powf(1.0 + 2.5 * mu_p);
            let z_c = 4.0 + 2.0 / (1.0 + mu_p / 0.05) - 3.0 * i.sqrt();
            rows.push(ObservedCase {
                case_id: format!("c{a}{b}"),
                mu_p,
                trusted: true,
                mu_eff: est(mu, 0.002),
                inertial_number: est(i, 1e-3 * i),
                phi_s: est(phi, 0.001),
                theta: est(theta, 0.05 * theta),
                z_c: est(z_c, 0.05),
                phi_nr: est(phi - 0.01, 0.001),
                ..Default::default()
            });
        }
    }
    // Two untrusted rows and one with a NaN mean: must be excluded and counted.
    let mut bad = rows[3].clone();
    bad.trusted = false;
    bad.mu_eff.mean = 5.0;
    rows.push(bad.clone());
    rows.push(bad);
    let mut nan = rows[10].clone();
    nan.mu_eff.mean = f64::NAN;
    rows.push(nan);
    rows
}

/// The fit of a group named as in paper.toml, with this label.
fn find_fit<'a>(fits: &'a CampaignFits, group: &str, label: &str) -> Option<&'a EquationFit> {
    let g = Group::from_name(group).unwrap_or_else(|| panic!("no group named {group}"));
    fits.find(g, label)
}

fn param_value(fit: &EquationFit, name: &str) -> Option<f64> {
    fit.param(name)
}

fn value(fits: &CampaignFits, group: &str, label: &str, name: &str) -> f64 {
    let f = find_fit(fits, group, label).unwrap_or_else(|| panic!("no fit {group}/{label}"));
    assert!(
        matches!(f.status, FitStatus::Converged(_)),
        "{group}/{label}: {:?}",
        f.status
    );
    param_value(f, name).unwrap_or_else(|| panic!("{group}/{label} has no {name}"))
}

fn assert_rel(got: f64, want: f64, tol: f64, what: &str) {
    let rel = ((got - want) / want).abs();
    assert!(rel < tol, "{what}: {got:.12e} vs {want:.12e} (rel {rel:e})");
}

#[test]
fn recovers_the_paper_constants_from_noiseless_rows() {
    let paper = PaperValues::default();
    let rows = synthetic_rows(&paper);
    let fits = campaign_fits(&rows, &CampaignFitSettings::default());

    let input = find_fit(&fits, "input", "").unwrap();
    assert_eq!(param_value(input, "rows_used"), Some(35.0));
    assert_eq!(param_value(input, "rows_excluded_untrusted"), Some(2.0));
    assert_eq!(param_value(input, "rows_excluded_not_finite"), Some(1.0));

    // Per-μ_p Eq. 1: μ_s equals Eq. 3 at that μ_p, μ_1 = μ_s + Δμ_m, I_0 = M_0 √μ_g.
    for &mu_p in &MU_P {
        let l = mu_p_label(mu_p);
        let mu_s = models::mu_s_of_mu_p(mu_p, paper.mu_c, paper.delta_mu, paper.mu_0);
        assert_rel(value(&fits, "mu_of_I", &l, "mu_s"), mu_s, 1e-7, "mu_s");
        assert_rel(fits.fitted_mu_s(mu_p).unwrap(), mu_s, 1e-7, "fitted_mu_s");
        assert_rel(
            value(&fits, "mu_of_I", &l, "mu_1"),
            mu_s + paper.delta_mu_m,
            1e-7,
            "mu_1",
        );
        let i0 = paper.m0 * (paper.mu_fl + paper.beta * mu_p).sqrt();
        assert_rel(value(&fits, "mu_of_I", &l, "I0"), i0, 1e-6, "I0");
        let phi_m = models::phi_m_of_mu_p(mu_p, paper.phi_1, paper.delta_phi, paper.mu_0);
        assert_rel(value(&fits, "phi_of_I", &l, "phi_m"), phi_m, 1e-7, "phi_m");
        assert_rel(
            fits.fitted_phi_m(mu_p).unwrap(),
            phi_m,
            1e-7,
            "fitted_phi_m",
        );
        assert_rel(value(&fits, "phi_of_I", &l, "alpha"), 1.0, 1e-6, "alpha");
        assert_rel(
            value(&fits, "phi_of_I", &format!("{l} alpha=1"), "phi_m"),
            phi_m,
            1e-7,
            "phi_m a=1",
        );
        // Θ ∝ I^ξ with ξ = 1 + 2.5 μ_p.
        assert_rel(
            value(&fits, "theta", &format!("xi {l}"), "xi"),
            1.0 + 2.5 * mu_p,
            1e-7,
            "xi",
        );
    }
    for label in ["shared_mu0", "free_mu0"] {
        assert_rel(
            value(&fits, "mu_s_of_mu_p", label, "mu_c"),
            paper.mu_c,
            1e-6,
            "mu_c",
        );
        assert_rel(
            value(&fits, "mu_s_of_mu_p", label, "delta_mu"),
            paper.delta_mu,
            1e-6,
            "delta_mu",
        );
        assert_rel(
            value(&fits, "mu_s_of_mu_p", label, "mu_0"),
            paper.mu_0,
            1e-6,
            "mu_0 (mu_s)",
        );
        assert_rel(
            value(&fits, "phi_m_of_mu_p", label, "phi_1"),
            paper.phi_1,
            1e-6,
            "phi_1",
        );
        assert_rel(
            value(&fits, "phi_m_of_mu_p", label, "delta_phi"),
            paper.delta_phi,
            1e-6,
            "delta_phi",
        );
        assert_rel(
            value(&fits, "phi_m_of_mu_p", label, "mu_0"),
            paper.mu_0,
            1e-6,
            "mu_0 (phi_m)",
        );
    }
    // Frictional number: β (with μ_fl held at 0.1) and Eq. 8a constants.
    assert_rel(
        value(&fits, "frictional_number", "best_collapse", "beta"),
        paper.beta,
        1e-6,
        "beta",
    );
    let (mu_fl, beta) = fits.best_frictional_number().unwrap();
    assert_eq!(mu_fl, 0.1);
    assert_eq!(
        fits.frictional_number_used(&paper),
        (mu_fl, beta, FrictionalNumberSource::Ours)
    );
    assert_rel(beta, 3.5, 1e-6, "beta");
    let at_paper = value(
        &fits,
        "frictional_number",
        "paper_mu_fl_beta",
        "collapse_measure",
    );
    let no_friction = value(&fits, "frictional_number", "beta=0", "collapse_measure");
    assert!(
        at_paper < 1e-10,
        "collapse measure at the paper's (mu_fl, beta): {at_paper}"
    );
    assert!(
        no_friction > 1.0,
        "M = I/sqrt(mu_fl) must collapse worse: {no_friction}"
    );
    for label in ["best_M", "paper_M"] {
        assert_rel(value(&fits, "mu_of_M", label, "M0"), paper.m0, 1e-6, "M0");
        assert_rel(
            value(&fits, "mu_of_M", label, "delta_mu_m"),
            paper.delta_mu_m,
            1e-6,
            "delta_mu_m",
        );
    }
    // Groups named as paper.toml's sections, each present.
    for g in [
        "mu_of_I",
        "phi_of_I",
        "mu_s_of_mu_p",
        "phi_m_of_mu_p",
        "frictional_number",
        "mu_of_M",
        "phi_of_M",
        "viscosity",
        "theta",
    ] {
        let group = Group::from_name(g).unwrap();
        assert_eq!(group.name(), g);
        assert!(fits.in_group(group).next().is_some(), "no group {g}");
    }
    // Paper values attached where the paper has them.
    let f = find_fit(&fits, "mu_s_of_mu_p", "shared_mu0").unwrap();
    assert_eq!(
        f.params.iter().find(|p| p.name == "mu_c").unwrap().paper,
        Some(0.13)
    );
    // Every Θ fit ran (none skipped on a full campaign).
    for label in [
        "mu_ratio_theta_vs_M",
        "zc_theta_vs_M",
        "inv_phi_transition",
        "inv_phi_s_transition",
        "zc_vs_phi_nr",
        "zc_vs_phi_s",
    ] {
        let f = find_fit(&fits, "theta", label).unwrap_or_else(|| panic!("no theta/{label}"));
        assert!(
            !matches!(f.status, FitStatus::Skipped(_)),
            "theta/{label}: {:?}",
            f.status
        );
    }
    // The viscosity verdict exists and names a form.
    let v = find_fit(&fits, "viscosity", "verdict").unwrap();
    assert!(v.equation.contains("form"), "{}", v.equation);
    // Fits are data: a per-μ_p fit carries its μ_p, a converged fit with a model draws its
    // curve, and the curve of the Eq. 1 and Eq. 8a fits gives the noiseless rows back.
    for f in &fits.fits {
        if f.label.contains("mu_p=") {
            assert!(f.mu_p.is_some(), "{}/{} has no mu_p", f.group, f.label);
        }
        if f.model.is_some() && f.converged() {
            assert!(f.curve().is_some(), "{}/{}: no curve", f.group, f.label);
        }
    }
    for &mu_p in &MU_P {
        let eq1 = fits.mu_s_fit(mu_p).unwrap();
        assert_eq!(eq1.model, Some(Model::MuOfI));
        let eq1 = eq1.curve().unwrap();
        let eq8a = fits.find(Group::MuOfM, "paper_M").unwrap().curve().unwrap();
        let mu_s = models::mu_s_of_mu_p(mu_p, paper.mu_c, paper.delta_mu, paper.mu_0);
        for &i in &inertial_numbers() {
            let m = models::frictional_number(i, mu_p, paper.mu_fl, paper.beta);
            let mu = mu_s + models::mu_excess_of_m(m, paper.delta_mu_m, paper.m0);
            assert_rel(eq1(i), mu, 1e-7, "Eq. 1 curve");
            assert_rel(mu_s + eq8a(m), mu, 1e-6, "Eq. 8a curve");
        }
        let phi = fits.phi_m_fit(mu_p).unwrap();
        assert_eq!(phi.model, Some(Model::PhiOfI { alpha_free: true }));
    }
    for m in Model::ALL {
        assert_eq!(Model::from_name(m.name()), Some(m));
    }
    // Same input, same output (bit for bit; Debug prints every f64 in round-trip form, and
    // NaN == NaN there, unlike PartialEq).
    let again = campaign_fits(&rows, &CampaignFitSettings::default());
    assert_eq!(format!("{fits:?}"), format!("{again:?}"));
}

#[test]
fn too_few_points_are_skipped_with_a_reason() {
    let paper = PaperValues::default();
    let rows: Vec<ObservedCase> = synthetic_rows(&paper).into_iter().take(3).collect();
    let fits = campaign_fits(&rows, &CampaignFitSettings::default());
    let f = find_fit(&fits, "mu_of_I", &mu_p_label(1e-5)).unwrap();
    assert!(
        matches!(&f.status, FitStatus::Skipped(r) if r.contains("3 points")),
        "{:?}",
        f.status
    );
    assert_eq!(
        f.model,
        Some(Model::MuOfI),
        "a skipped fit still names its model"
    );
    let f = find_fit(&fits, "mu_s_of_mu_p", "free_mu0").unwrap();
    assert!(matches!(f.status, FitStatus::Skipped(_)));
    assert_eq!(f.model, Some(Model::MuSOfMuP));
    // Nothing at all: still a complete, non-panicking answer.
    let empty = campaign_fits(&[], &CampaignFitSettings::default());
    assert!(empty
        .fits
        .iter()
        .all(|f| !matches!(f.status, FitStatus::NotConverged(_))));
}

/// The constants the fits use are the ones the paper prints (Eqs. 3, 4, 7, 8), read from the
/// one reference file; a reference file without one of them is refused, naming the key.
#[test]
fn paper_values_are_the_papers_printed_constants() {
    let p = PaperValues::default();
    // Printed in the paper's text: μ_c ≈ 0.13, Δμ ≈ 0.28, μ_0 ≈ 0.1, φ_1 ≈ 0.625, Δφ ≈ 0.048.
    assert_eq!(
        (p.mu_c, p.delta_mu, p.mu_0, p.phi_1, p.delta_phi),
        (0.13, 0.28, 0.1, 0.625, 0.048)
    );
    let without = granrheo_analysis::paper::PAPER_REFERENCE_TOML.replace("M0 = 0.45", "");
    let e = PaperValues::from_reference_toml(&without).unwrap_err();
    assert!(e.contains("mu_of_M.M0"), "{e}");
    // Printed in Eqs. 7 and 8: μ_fl ≈ 0.1, β ≈ 3.5, Δμ_m ≈ 0.35, M_0 ≈ 0.45.
    assert_eq!(
        (p.mu_fl, p.beta, p.delta_mu_m, p.m0),
        (0.1, 3.5, 0.35, 0.45)
    );
}

fn gaussian(rng: &mut ChaCha20Rng) -> f64 {
    let mut u = || ((rng.next_u64() >> 11) as f64 + 0.5) * (1.0 / 9_007_199_254_740_992.0);
    let (u1, u2) = (u(), u());
    (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
}

/// With Gaussian noise at the quoted se, the constants come back within 4 reported σ.
#[test]
fn noisy_rows_recover_constants_within_reported_errors() {
    let paper = PaperValues::default();
    let mut rng = ChaCha20Rng::seed_from_u64(7);
    let mut rows = synthetic_rows(&paper);
    for r in rows.iter_mut() {
        r.mu_eff.mean += r.mu_eff.se * gaussian(&mut rng);
        r.phi_s.mean += r.phi_s.se * gaussian(&mut rng);
    }
    let fits = campaign_fits(&rows, &CampaignFitSettings::default());
    let check = |group: &str, label: &str, name: &str, truth: f64| {
        let f = find_fit(&fits, group, label).unwrap();
        assert!(
            matches!(f.status, FitStatus::Converged(_)),
            "{group}/{label}: {:?}",
            f.status
        );
        let p = f.params.iter().find(|p| p.name == name).unwrap();
        let z = (p.value - truth) / p.se;
        println!(
            "{group}/{label} {name}: {:.5} ± {:.5} (truth {truth}, z = {z:.2})",
            p.value, p.se
        );
        assert!(
            z.abs() < 4.0,
            "{group}/{label} {name}: {} ± {} vs {truth}",
            p.value,
            p.se
        );
    };
    check("mu_s_of_mu_p", "free_mu0", "mu_c", paper.mu_c);
    check("mu_s_of_mu_p", "free_mu0", "delta_mu", paper.delta_mu);
    check("mu_s_of_mu_p", "free_mu0", "mu_0", paper.mu_0);
    check("mu_s_of_mu_p", "shared_mu0", "mu_0", paper.mu_0);
    check("phi_m_of_mu_p", "free_mu0", "phi_1", paper.phi_1);
    check("phi_m_of_mu_p", "free_mu0", "delta_phi", paper.delta_phi);
    check("frictional_number", "best_collapse", "beta", paper.beta);
    check("mu_of_M", "paper_M", "M0", paper.m0);
    check("mu_of_M", "paper_M", "delta_mu_m", paper.delta_mu_m);
}

/// Over 60 seeded noisy campaigns the reported errors are calibrated: the rms of
/// (fit − truth)/se is near 1 for the collapse and Eq. 8a constants (the per-μ_p μ_s are refitted
/// jointly; holding them fixed gave rms ≈ 1.5 for β) and for Eq. 3.
#[test]
fn campaign_errors_are_calibrated_over_seeds() {
    let paper = PaperValues::default();
    let targets = [
        ("mu_s_of_mu_p", "free_mu0", "mu_c", paper.mu_c),
        ("frictional_number", "best_collapse", "beta", paper.beta),
        ("mu_of_M", "paper_M", "M0", paper.m0),
        ("mu_of_M", "paper_M", "delta_mu_m", paper.delta_mu_m),
    ];
    let seeds = 60u64;
    let mut sum_z2 = [0.0; 4];
    for seed in 0..seeds {
        let mut rng = ChaCha20Rng::seed_from_u64(1000 + seed);
        let mut rows = synthetic_rows(&paper);
        for r in rows.iter_mut() {
            r.mu_eff.mean += r.mu_eff.se * gaussian(&mut rng);
            r.phi_s.mean += r.phi_s.se * gaussian(&mut rng);
        }
        let fits = campaign_fits(&rows, &CampaignFitSettings::default());
        for (k, (g, l, n, t)) in targets.iter().enumerate() {
            let f = find_fit(&fits, g, l).unwrap();
            assert!(
                matches!(f.status, FitStatus::Converged(_)),
                "{g}/{l}: {:?}",
                f.status
            );
            let p = f.params.iter().find(|p| p.name == *n).unwrap();
            sum_z2[k] += ((p.value - t) / p.se).powi(2);
        }
    }
    for (k, (g, l, n, _)) in targets.iter().enumerate() {
        let rms = (sum_z2[k] / seeds as f64).sqrt();
        println!("{g}/{l} {n}: rms z = {rms:.3}");
        assert!((0.7..1.35).contains(&rms), "{g}/{l} {n}: rms z = {rms}");
    }
}

/// The two transition fits of the Θ group recover a transition built into the rows: 1/φ_s with
/// per-μ_p plateaus and a shared Θ_t = 1e-2, and Z_cΘ^0.5 broken at M_t = 0.1.
#[test]
fn theta_transitions_are_recovered() {
    let paper = PaperValues::default();
    let settings = CampaignFitSettings::default();
    let mut rows = synthetic_rows(&paper);
    rows.retain(|r| r.trusted && r.mu_eff.mean.is_finite());
    for r in rows.iter_mut() {
        let theta = r.theta.mean;
        let y0 = 1.55 + 0.2 * r.mu_p;
        r.phi_s.mean = 1.0 / models::plateau_transition(theta, y0, 1e-2, 0.25);
        let m = models::frictional_number(r.inertial_number.mean, r.mu_p, paper.mu_fl, paper.beta);
        let ln_y = models::broken_power_law_ln(
            m,
            0.0,
            0.2,
            1.0,
            0.1f64.ln(),
            settings.transition_width_ln,
        );
        r.z_c.mean = ln_y.exp() / theta.sqrt();
    }
    let fits = campaign_fits(&rows, &settings);
    assert_rel(
        value(&fits, "theta", "inv_phi_s_transition", "theta_t"),
        1e-2,
        1e-6,
        "theta_t",
    );
    assert_rel(
        value(&fits, "theta", "inv_phi_s_transition", "k"),
        0.25,
        1e-6,
        "k",
    );
    // M in the Θ fits is the best-collapse M, which is the paper's here (β = 3.5 recovered).
    assert_rel(
        value(&fits, "theta", "zc_theta_vs_M", "M_t"),
        0.1,
        1e-6,
        "M_t",
    );
    assert_rel(
        value(&fits, "theta", "zc_theta_vs_M", "k1"),
        0.2,
        1e-6,
        "k1",
    );
    assert_rel(
        value(&fits, "theta", "zc_theta_vs_M", "k2"),
        1.0,
        1e-6,
        "k2",
    );
}
