//! Report tests on a synthetic campaign generated from the paper's own equations.

use super::*;
use crate::figures::svg::tests::check_well_formed;
use crate::figures::{
    CaseHistograms, CaseProfile, Pdf, ShearStressSeries, SideView, SideViewSphere,
};
use granrheo_analysis::case::{Estimate, FlowRegime, ObservedCase};
use granrheo_analysis::fits::{FittedParam, Model};
use granrheo_analysis::models;

const MU_PS: [f64; 4] = [1e-5, 1e-3, 0.1, 0.4];
const RHO: f64 = 2650.0;
const D_M: f64 = 2.25e-3;

fn est(mean: f64, rel_se: f64) -> Estimate {
    Estimate {
        mean,
        se: rel_se * mean.abs(),
        n_eff: 20.0,
    }
}

/// True per-μ_p Eq. 1 parameters of the synthetic campaign (μ_s from the paper's Eq. 3).
fn mu_of_i_params(mu_p: f64) -> (f64, f64, f64) {
    let mu_s = models::mu_s_of_mu_p(mu_p, 0.13, 0.28, 0.1);
    (mu_s, mu_s + 0.35, 0.05 + 0.5 * mu_p)
}

fn phi_m(mu_p: f64) -> f64 {
    models::phi_m_of_mu_p(mu_p, 0.625, 0.048, 0.1)
}

fn synthetic_rows() -> Vec<ObservedCase> {
    let mut rows = Vec::new();
    for (k, &mu_p) in MU_PS.iter().enumerate() {
        for j in 0..6 {
            let i = 1e-3 * 10f64.powf(j as f64 * 0.5);
            let sigma = 100.0;
            let rate = i * (sigma / RHO).sqrt() / D_M;
            let (mu_s, mu_1, i0) = mu_of_i_params(mu_p);
            let mu = models::mu_of_i(i, mu_s, mu_1, i0);
            let phi = models::phi_of_i(i, phi_m(mu_p), 0.4, 1.0);
            let theta = 0.05 * i.powf(1.0 + 2.5 * mu_p);
            let regime = match (mu_p < 1e-3, i < 1e-2 && mu_p > 0.2) {
                (true, _) => FlowRegime::Frictionless,
                (false, true) => FlowRegime::Rolling,
                _ => FlowRegime::FrictionalSliding,
            };
            rows.push(ObservedCase {
                case_id: format!("mu{k}-i{j}"),
                mu_p,
                sigma_n_target_pa: sigma,
                wall_speed_m_s: rate * 0.03,
                mean_diameter_m: D_M,
                onset_strain: 1.0,
                trusted: j != 5,
                sigma_n_pa: est(sigma, 0.01),
                tau_pa: est(mu * sigma, 0.02),
                mu_eff: est(mu, 0.02),
                shear_rate_per_s: est(rate, 0.0),
                inertial_number: est(i, 0.01),
                inertial_number_bulk: est(i * 1.1, 0.02),
                phi_s: est(phi, 0.002),
                phi_gap: est(phi * 0.97, 0.002),
                eta_eff_pa_s: est(mu * sigma / rate, 0.02),
                granular_temperature_m2_s2: est(theta * sigma / RHO, 0.05),
                theta: est(theta, 0.05),
                z_c: est(6.0 - 5.0 * mu_p - 8.0 * i, 0.01),
                phi_nr: est(phi * (1.0 - 2.0 * i), 0.005),
                rattler_fraction: est(0.05 + i, 0.05),
                bulk_tau_pa: est(mu * sigma, 0.03),
                bulk_sigma_n_pa: est(sigma, 0.02),
                force_tail_rate: 1.2 + mu_p,
                regime: Some(regime),
                ..Default::default()
            });
        }
    }
    rows
}

fn p(name: &str, value: f64, se: f64) -> FittedParam {
    FittedParam {
        name: name.into(),
        value,
        se,
        paper: None,
    }
}

/// A converged fit of the group named `group`; a `mu_p=` label makes it a per-μ_p fit, and
/// the group's usual model is attached (as the fit stage does).
fn fit(group: &str, label: &str, params: Vec<FittedParam>) -> EquationFit {
    let g = Group::from_name(group).unwrap_or_else(|| panic!("no group {group}"));
    let mu_p = label
        .find("mu_p=")
        .and_then(|k| label[k + 5..].split(' ').next()?.parse().ok());
    let model = match g {
        Group::MuOfI => Some(Model::MuOfI),
        Group::PhiOfI => Some(Model::PhiOfI {
            alpha_free: !label.ends_with("alpha=1"),
        }),
        Group::MuSOfMuP => Some(Model::MuSOfMuP),
        Group::PhiMOfMuP => Some(Model::PhiMOfMuP),
        Group::MuOfM => Some(Model::MuExcessOfM),
        Group::Theta if mu_p.is_some() => Some(Model::ThetaOfI),
        _ => None,
    };
    EquationFit {
        group: g,
        label: label.into(),
        mu_p,
        model,
        equation: format!("{group} model"),
        params,
        r_squared: 0.99,
        reduced_chi2: 1.1,
        n_points: 6,
        status: FitStatus::Converged("relative step below 1e-10".into()),
    }
}

fn synthetic_fits() -> CampaignFits {
    let mut fits = Vec::new();
    for &mu_p in &MU_PS {
        let (mu_s, mu_1, i0) = mu_of_i_params(mu_p);
        let label = format!("mu_p={mu_p}");
        fits.push(fit(
            "mu_of_I",
            &label,
            vec![
                p("mu_s", mu_s, 0.004),
                p("mu_1", mu_1, 0.01),
                p("I0", i0, 0.005),
            ],
        ));
        fits.push(fit(
            "phi_of_I",
            &label,
            vec![
                p("phi_m", phi_m(mu_p), 0.001),
                p("beta_phi", 0.4, 0.02),
                p("alpha", 1.0, 0.03),
            ],
        ));
        fits.push(fit(
            "theta",
            &format!("xi {label}"),
            vec![p("c", 0.05, 0.002), p("xi", 1.0 + 2.5 * mu_p, 0.05)],
        ));
    }
    fits.push(fit(
        "mu_s_of_mu_p",
        "shared mu_0",
        vec![
            p("mu_c", 0.13, 0.004),
            p("delta_mu", 0.28, 0.01),
            p("mu_0", 0.1, 0.01),
        ],
    ));
    fits.push(fit(
        "phi_m_of_mu_p",
        "shared mu_0",
        vec![
            p("phi_1", 0.625, 0.001),
            p("delta_phi", 0.048, 0.002),
            p("mu_0", 0.1, 0.01),
        ],
    ));
    fits.push(fit(
        "frictional_number",
        "best_collapse",
        vec![p("mu_fl", 0.1, 0.01), p("beta", 3.5, 0.3)],
    ));
    // Deliberately off: M0 = 0.6 ± 0.02 against the paper's 0.45 is a clear disagreement.
    fits.push(fit(
        "mu_of_M",
        "best_M",
        vec![p("delta_mu_m", 0.35, 0.01), p("M0", 0.6, 0.02)],
    ));
    let mut visc = fit("viscosity", "printed", vec![]);
    visc.status = FitStatus::Skipped("no phi_m for any mu_p".into());
    fits.push(visc);
    CampaignFits { fits }
}

fn synthetic_histograms() -> Vec<CaseHistograms> {
    [1e-5, 0.4]
        .iter()
        .map(|&mu_p| {
            let pdf = |rate: f64| {
                let centres: Vec<f64> = (0..30).map(|k| 0.1 + 0.2 * k as f64).collect();
                let densities = centres.iter().map(|x| rate * (-rate * x).exp()).collect();
                Pdf { centres, densities }
            };
            CaseHistograms {
                case_id: format!("hist-{mu_p}"),
                mu_p,
                sigma_n_pa: 100.0,
                shear_rate_per_s: 5.7e-3,
                total_by_mean: pdf(1.0),
                normal_by_mean: pdf(1.1),
                tangential_by_mean: pdf(1.3),
                total_by_weight: pdf(0.1),
                normal_by_weight: pdf(0.12),
                tangential_by_weight: pdf(0.5 / (mu_p + 0.1)),
            }
        })
        .collect()
}

struct Synthetic {
    rows: Vec<ObservedCase>,
    fits: CampaignFits,
    histograms: Vec<CaseHistograms>,
    profiles: Vec<CaseProfile>,
    side_view: SideView,
    tau: ShearStressSeries,
    fidelity: Fidelity,
}

fn synthetic() -> Synthetic {
    let profiles = vec![CaseProfile {
        case_id: "mu3-i2".into(),
        mu_p: 0.4,
        wall_speed_m_s: 0.1,
        z_m: (0..10).map(|k| 2e-3 + 3e-3 * k as f64).collect(),
        u_x_m_s: (0..10)
            .map(|k| -0.05 + 0.1 * (2e-3 + 3e-3 * k as f64) / 31e-3)
            .collect(),
    }];
    let spheres = (0..60)
        .map(|k| SideViewSphere {
            x_m: 1e-3 * (1.2 + 2.4 * (k % 24) as f64),
            z_m: 1e-3 * (1.2 + 2.4 * (k / 24) as f64),
            radius_m: 1.1e-3,
            velocity_x_m_s: 0.1 * ((k / 24) as f64 - 1.0) / 2.0,
            wall: k < 24,
        })
        .collect();
    let side_view = SideView {
        case_id: "mu3-i2".into(),
        mu_p: 0.4,
        wall_speed_m_s: 0.1,
        lx_m: 58.3e-3,
        spheres,
    };
    let tau = ShearStressSeries {
        case_id: "mu3-i2".into(),
        mu_p: 0.4,
        shear_rate_per_s: 0.56,
        time_s: (0..200).map(|k| 0.05 * k as f64).collect(),
        tau_pa: (0..200)
            .map(|k| 40.0 * (1.0 - (-(k as f64) / 30.0).exp()) + (k % 7) as f64 - 3.0)
            .collect(),
        onset_time_s: Some(4.0),
    };
    let fidelity = Fidelity {
        manifest: "manifests/synthetic.toml".into(),
        kappa: 1.0e4,
        n_mobile: 2000,
        n_wall: 640,
        box_x_m: 58.3e-3,
        box_y_m: 30e-3,
        cell_height_m: Some(31e-3),
        mean_diameter_m: D_M,
        dt_fraction: 0.2,
        dt_reference: "Rayleigh time".into(),
        inertial_numbers: Some((0.01, 0.3, 6)),
        strain_discarded: 2.0,
        strain_sampled: (5.0, 5.0),
        restitution_measured: Some(0.247),
        n_cases: 24,
        total_cpu_s: Some(5400.0),
        notes: vec!["synthetic campaign generated from the paper's equations".into()],
    };
    Synthetic {
        rows: synthetic_rows(),
        fits: synthetic_fits(),
        histograms: synthetic_histograms(),
        profiles,
        side_view,
        tau,
        fidelity,
    }
}

fn inputs(s: &Synthetic) -> ReportInputs<'_> {
    ReportInputs {
        campaign: "synthetic",
        figures: FigureInputs {
            rows: &s.rows,
            fits: &s.fits,
            histograms: &s.histograms,
            profiles: &s.profiles,
            side_view: Some(&s.side_view),
            tau_series: Some(&s.tau),
        },
        fidelity: &s.fidelity,
    }
}

fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("granrheo-report-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

#[test]
fn report_from_synthetic_rows_writes_every_figure_and_index() {
    let s = synthetic();
    let dir = temp_dir("all");
    let summary = write_report(&dir, &inputs(&s)).unwrap();
    assert_eq!(summary.figures.len(), 10);
    for (k, path) in summary.figures.iter().enumerate() {
        let name = path.file_name().unwrap().to_str().unwrap();
        assert!(
            name.starts_with(&format!("fig{:02}_", k + 1)) && name.ends_with(".svg"),
            "{name}"
        );
        let svg = std::fs::read_to_string(path).unwrap();
        check_well_formed(&svg).unwrap_or_else(|e| panic!("{name}: {e}"));
        let csv = std::fs::read_to_string(&summary.figure_data[k]).unwrap();
        assert!(csv.lines().count() > 10, "{name}: CSV has too few rows");
    }
    let html = std::fs::read_to_string(&summary.index_html).unwrap();
    check_well_formed(&html).unwrap();
    assert_eq!(html.matches("<svg ").count(), 10, "every figure is inline");
    assert!(!html.contains("<?xml"));
    assert!(html.contains("Rayleigh time") && html.contains("0.2470"));
    assert!(html.contains("<th>inertial numbers I</th><td>0.01–0.3 (6 values; the paper spans"));
    // Caveats from the fidelity block and the rows: 31 mm / 2.25 mm = 13.8 d̄, 4 untrusted cases.
    assert!(
        html.contains("Caveat: the cell is 13.8 d̄ tall"),
        "height caveat missing"
    );
    assert!(
        html.contains("Caveat: 4 of 24 cases were not trusted"),
        "trust caveat missing"
    );
    assert!(!html.contains("Caveat: κ"), "κ = 1e4 meets the threshold");
    let md = std::fs::read_to_string(&summary.report_md).unwrap();
    assert_eq!(md.matches("![fig").count(), 10);
    // No temporary files are left behind.
    let leftovers: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().contains(".tmp-"))
        .collect();
    assert!(leftovers.is_empty());
    // The terminal table flags the deliberately wrong M0 and agrees on μ_c.
    let mu_c_line = summary.table.lines().find(|l| l.contains("mu_c")).unwrap();
    assert!(mu_c_line.ends_with("agrees"), "{mu_c_line}");
    let m0_line = summary.table.lines().find(|l| l.contains(" M0 ")).unwrap();
    assert!(m0_line.ends_with("disagrees"), "{m0_line}");
    assert!(
        summary
            .table
            .contains("skipped groups: phi_of_M, viscosity"),
        "{}",
        summary.table
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn figure_data_carry_the_synthetic_values() {
    let s = synthetic();
    let figs = crate::figures::paper_figures(&inputs(&s).figures);
    // Fig. 2(a): every row's (I, μ_eff) is a point.
    let csv2 = figs[1].csv();
    let fig2a_points = csv2
        .lines()
        .filter(|l| l.starts_with("(a),") && l.contains(",points,"))
        .count();
    assert_eq!(fig2a_points, s.rows.len());
    // Fig. 3(b): μ_s at μ_p = 0.1 is Eq. 3's 0.27 and the paper's dashed curve is drawn.
    let csv3 = figs[2].csv();
    let at_01: Vec<&str> = csv3
        .lines()
        .filter(|l| l.starts_with("(b),") && l.contains(",points,0.1,"))
        .collect();
    assert_eq!(at_01.len(), 1, "{at_01:?}");
    let y: f64 = at_01[0].split(',').nth(6).unwrap().parse().unwrap();
    assert!((y - 0.27).abs() < 1e-12, "{y}");
    assert!(csv3.contains("\"Eq. (3), paper\",curve"));
    // Fig. 5(a): μ_eff − μ_s at M = I/√(0.1 + 3.5 μ_p); first row: μ_p = 1e-5, I = 1e-3.
    let csv5 = figs[4].csv();
    let m = 1e-3 / (0.1f64 + 3.5e-5).sqrt();
    let (mu_s, mu_1, i0) = mu_of_i_params(1e-5);
    let want = models::mu_of_i(1e-3, mu_s, mu_1, i0) - mu_s;
    let found = csv5
        .lines()
        .filter(|l| l.starts_with("(a),") && l.contains(",points,"))
        .any(|l| {
            let f: Vec<&str> = l.split(',').collect();
            let (x, y): (f64, f64) = (f[5].parse().unwrap(), f[6].parse().unwrap());
            (x / m - 1.0).abs() < 1e-12 && (y / want - 1.0).abs() < 1e-9
        });
    assert!(found, "M collapse point missing");
    // Fig. 10: both histogram cases are drawn in all six panels.
    let csv10 = figs[9].csv();
    for tag in ["(a)", "(b)", "(c)", "(d)", "(e)", "(f)"] {
        assert_eq!(
            csv10
                .lines()
                .filter(|l| l.starts_with(tag) && l.contains(",points,"))
                .count(),
            60,
            "{tag}"
        );
    }
}

#[test]
fn fits_toml_parses_back_with_every_required_section() {
    let s = synthetic();
    let text = fits_toml("synthetic", &s.fits, &PaperReference::embedded());
    let doc: toml::Table = toml::from_str(&text).unwrap();
    for group in REQUIRED_GROUPS {
        let g = doc
            .get(group.name())
            .and_then(|g| g.as_table())
            .unwrap_or_else(|| panic!("{group} missing"));
        assert!(g.contains_key("status"), "{group}");
    }
    assert_eq!(doc["viscosity"]["status"].as_str(), Some("skipped"));
    assert!(doc["viscosity"]["reason"]
        .as_str()
        .unwrap()
        .contains("no phi_m"));
    assert_eq!(doc["phi_of_M"]["status"].as_str(), Some("skipped"));
    assert_eq!(doc["mu_of_I"]["status"].as_str(), Some("fitted"));
    let mu_c = &doc["mu_s_of_mu_p"]["shared mu_0"]["params"]["mu_c"];
    assert_eq!(mu_c["paper"].as_float(), Some(0.13));
    assert_eq!(mu_c["verdict"].as_str(), Some("agrees"));
    assert!(mu_c["diff_sigma"].as_float().unwrap().abs() < 1e-9);
    let m0 = &doc["mu_of_M"]["best_M"]["params"]["M0"];
    // σ = √(0.02² + 0.005²), d = 0.15/σ ≈ 7.28.
    let d = m0["diff_sigma"].as_float().unwrap();
    assert!(
        (d - 0.15 / (0.02f64.powi(2) + 0.005f64.powi(2)).sqrt()).abs() < 1e-9,
        "{d}"
    );
    assert_eq!(m0["verdict"].as_str(), Some("disagrees"));
    let xi = &doc["theta"]["xi mu_p=0.4"]["params"]["xi"];
    assert_eq!(xi["paper"].as_float(), Some(2.0));
    assert_eq!(doc["mu_of_I"]["mu_p=0.1"]["n_points"].as_integer(), Some(6));
}

#[test]
fn verdicts_follow_the_stated_tolerance() {
    let paper = PaperReference::embedded();
    let mk = |v: f64, se: f64, status: FitStatus| {
        let mut f = fit("mu_s_of_mu_p", "x", vec![p("mu_c", v, se)]);
        f.status = status;
        compare(&f, &paper).remove(0)
    };
    let ok = || FitStatus::Converged("ok".into());
    // σ = √(0.005² + 0.005²) = 0.00707: 0.14 is 1.41σ, 0.15 is 2.83σ, 0.16 is 4.24σ.
    assert_eq!(mk(0.14, 0.005, ok()).verdict, Verdict::Agrees);
    assert_eq!(mk(0.15, 0.005, ok()).verdict, Verdict::Tension);
    assert_eq!(mk(0.16, 0.005, ok()).verdict, Verdict::Disagrees);
    assert!(
        (mk(0.15, 0.005, ok()).diff_sigma.unwrap() - 0.02 / 0.005f64.hypot(0.005)).abs() < 1e-12
    );
    // Without our se a value confirms nothing: held at the paper's value, or not determined.
    let with_paper = |v: f64| {
        let mut f = fit("mu_s_of_mu_p", "x", vec![p("mu_c", v, f64::NAN)]);
        f.params[0].paper = Some(0.13);
        compare(&f, &paper).remove(0)
    };
    assert_eq!(with_paper(0.13).verdict, Verdict::Held);
    assert_eq!(with_paper(0.134).verdict, Verdict::NoEstimate);
    // With a tiny se, the paper's rounding dominates: 0.134 ± 0.0001 is 0.8σ.
    let d = mk(0.134, 1e-4, ok()).diff_sigma.unwrap();
    assert!(
        (d - 0.004 / (1e-8f64 + 0.005 * 0.005).sqrt()).abs() < 1e-12,
        "{d}"
    );
    // A measure (no se, no paper value) is not looked up in the reference.
    assert_eq!(mk(0.134, f64::NAN, ok()).verdict, Verdict::NoPaperValue);
    assert_eq!(
        mk(
            0.14,
            0.001,
            FitStatus::NotConverged("max iterations".into())
        )
        .verdict,
        Verdict::NoEstimate
    );
    let mut other = fit("mu_of_I", "mu_p=0.1", vec![p("mu_s", 0.3, 0.01)]);
    other.status = ok();
    assert_eq!(compare(&other, &paper)[0].verdict, Verdict::NoPaperValue);
}

#[test]
fn identical_inputs_give_byte_identical_reports() {
    let s = synthetic();
    let (a, b) = (temp_dir("det-a"), temp_dir("det-b"));
    let sa = write_report(&a, &inputs(&s)).unwrap();
    let sb = write_report(&b, &inputs(&s)).unwrap();
    assert_eq!(sa.table, sb.table);
    let mut names: Vec<String> = std::fs::read_dir(&a)
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    names.sort();
    assert_eq!(names.len(), 23);
    for n in names {
        assert_eq!(
            std::fs::read(a.join(&n)).unwrap(),
            std::fs::read(b.join(&n)).unwrap(),
            "{n} differs"
        );
    }
    let _ = std::fs::remove_dir_all(&a);
    let _ = std::fs::remove_dir_all(&b);
}

#[test]
fn empty_campaign_still_writes_a_report_saying_no_data() {
    let fidelity = Fidelity::default();
    let fits = CampaignFits::default();
    let inputs = ReportInputs {
        campaign: "empty",
        figures: FigureInputs {
            rows: &[],
            fits: &fits,
            histograms: &[],
            profiles: &[],
            side_view: None,
            tau_series: None,
        },
        fidelity: &fidelity,
    };
    let dir = temp_dir("empty");
    let summary = write_report(&dir, &inputs).unwrap();
    assert_eq!(summary.figures.len(), 10);
    for path in &summary.figures {
        let svg = std::fs::read_to_string(path).unwrap();
        check_well_formed(&svg).unwrap();
        assert!(svg.contains("no data"), "{path:?}");
    }
    let doc: toml::Table =
        toml::from_str(&std::fs::read_to_string(&summary.fits_toml).unwrap()).unwrap();
    for group in REQUIRED_GROUPS {
        assert_eq!(
            doc[group.name()]["status"].as_str(),
            Some("skipped"),
            "{group}"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// The figures read the fit stage's real output: `campaign_fits` on the synthetic campaign.
#[test]
fn report_draws_the_fit_stage_output() {
    use granrheo_analysis::campaign::{campaign_fits, CampaignFitSettings};
    let mut s = synthetic();
    s.fits = campaign_fits(&s.rows, &CampaignFitSettings::default());
    let figs = crate::figures::paper_figures(&inputs(&s).figures);
    let has_curve = |fig: usize, tag: &str, series: &str| {
        figs[fig]
            .csv()
            .lines()
            .any(|l| l.starts_with(tag) && l.contains(series) && l.contains(",curve,"))
    };
    // Per-μ_p Eq. 1 curves (unlabelled, one per μ_p) and the Eq. 3 / Eq. 8a fits.
    let eq1_curve_points = figs[1]
        .csv()
        .lines()
        .filter(|l| l.starts_with("(a),") && l.contains(",,curve,"))
        .count();
    assert_eq!(eq1_curve_points, 4 * 120, "one Eq. 1 curve per μ_p");
    assert!(has_curve(2, "(b)", "Eq. (3), ours"));
    assert!(has_curve(4, "(a)", "Eq. (8a), ours"));
    assert!(has_curve(6, "(b)", "power law, ours"));
    // M uses our β when the best-collapse fit converged.
    let best = s
        .fits
        .find(Group::FrictionalNumber, "best_collapse")
        .unwrap();
    assert!(
        matches!(best.status, FitStatus::Converged(_)),
        "{:?}",
        best.status
    );
    assert!(
        figs[4].notes[0].contains("our best-collapse fit"),
        "{}",
        figs[4].notes[0]
    );
    let dir = temp_dir("fit-stage");
    let summary = write_report(&dir, &inputs(&s)).unwrap();
    let doc: toml::Table =
        toml::from_str(&std::fs::read_to_string(&summary.fits_toml).unwrap()).unwrap();
    for group in REQUIRED_GROUPS {
        assert!(doc.contains_key(group.name()), "{group}");
    }
    // μ_c of the refit Eq. 3 recovers the paper's 0.13 the campaign was generated with.
    let mu_c = doc["mu_s_of_mu_p"]
        .as_table()
        .unwrap()
        .values()
        .filter_map(|v| v.get("params").and_then(|p| p.get("mu_c")))
        .next()
        .unwrap();
    assert!(
        (mu_c["value"].as_float().unwrap() - 0.13).abs() < 0.01,
        "{mu_c}"
    );
    // The headline finds every constant among the fit stage's real labels (μ_p 1e-5 and 0.4
    // are in the campaign, so both ξ rows exist too), and leads the page.
    let paper = PaperReference::embedded();
    let rows = headline_rows(&s.fits, &paper);
    for r in &rows {
        assert!(
            r.comparison.is_some(),
            "{} ({} / {:?} / {}) not found in the fit output",
            r.constant.symbol,
            r.constant.group,
            r.constant.fit,
            r.constant.param
        );
    }
    let mu_c_row = rows.iter().find(|r| r.constant.param == "mu_c").unwrap();
    assert_eq!(mu_c_row.verdict(), Verdict::Agrees);
    let html = std::fs::read_to_string(&summary.index_html).unwrap();
    check_well_formed(&html).unwrap();
    let headline = html.find("id=\"headline\"").expect("headline section");
    let first_group_table = html.find("<h3>").expect("per-equation sections");
    assert!(headline < first_group_table);
    assert!(html[headline..first_group_table].contains("<td class=\"agrees\">agrees</td>"));
    let fidelity = html.find("<h2>Fidelity</h2>").unwrap();
    let main = html.find("<h2>Main results (figures 2–5)</h2>").unwrap();
    assert!(headline < fidelity && fidelity < main && main < first_group_table);
    // Long status sentences sit in collapsed details, not in the tables.
    assert!(!html.contains("<td>converged: "));
    assert!(html.contains("<details><summary>Equations fitted and fit notes</summary>"));
    // Every figure once, inline.
    assert_eq!(html.matches("<svg ").count(), 10);
    let md = std::fs::read_to_string(&summary.report_md).unwrap();
    assert!(md.starts_with("# granrheo report"));
    assert!(md.find("## Does the paper's law hold?").unwrap() < md.find("## Fidelity").unwrap());
    assert_eq!(md.matches("![fig").count(), 10);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn shared_equation_texts_are_listed_once_with_their_labels() {
    let fits = vec![
        fit("mu_of_I", "mu_p=0.1", vec![]),
        fit("mu_of_I", "mu_p=0.4", vec![]),
        fit("mu_of_M", "", vec![]),
    ];
    assert_eq!(
        equations(&fits, Group::MuOfI),
        vec![(
            "mu_p=0.1, mu_p=0.4".to_string(),
            "mu_of_I model".to_string()
        )]
    );
    assert_eq!(equations(&fits, Group::MuOfM)[0].0, "all");
}
