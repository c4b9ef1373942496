//! NIST StRD nonlinear-regression certified datasets
//! (<https://www.itl.nist.gov/div898/strd/nls/nls_main.shtml>), typed in by hand and verified
//! against the certified residual sum of squares.
//!
//! Tolerances (relative): parameters 1e-7 against the certified 11-digit values, standard errors
//! 1e-6 (NIST's standard deviations scale √C_jj by √(RSS/ν): our `se_scaled`), RSS 1e-9. Measured
//! worst cases: 1.6e-8 (parameters, MGH09 start 1) and 1.4e-8 (standard errors).
//! Datasets: Misra1a and DanWood (lower difficulty), BoxBOD and MGH09 (higher difficulty).
//! Each dataset is fitted from both NIST start points, with central-difference and with analytic
//! Jacobians.

use granrheo_analysis::fit::{
    levenberg_marquardt, JacobianMethod, LeastSquares, LmOptions, Parameter,
};

struct Dataset {
    name: &'static str,
    x: &'static [f64],
    y: &'static [f64],
    model: fn(&[f64], f64) -> f64,
    gradient: fn(&[f64], f64, &mut [f64]),
    starts: [&'static [f64]; 2],
    certified: &'static [f64],
    certified_se: &'static [f64],
    certified_rss: f64,
}

// Misra1a (lower difficulty): y = b1 (1 − exp(−b2 x)), 14 observations.
const MISRA1A_X: [f64; 14] = [
    77.6, 114.9, 141.1, 190.8, 239.9, 289.0, 332.8, 378.4, 434.8, 477.3, 536.8, 593.1, 689.1, 760.0,
];
const MISRA1A_Y: [f64; 14] = [
    10.07, 14.73, 17.94, 23.93, 29.61, 35.18, 40.02, 44.82, 50.76, 55.05, 61.01, 66.40, 75.47,
    81.78,
];
fn exp_rise(b: &[f64], x: f64) -> f64 {
    b[0] * (1.0 - (-b[1] * x).exp())
}
fn exp_rise_gradient(b: &[f64], x: f64, g: &mut [f64]) {
    let e = (-b[1] * x).exp();
    g[0] = 1.0 - e;
    g[1] = b[0] * x * e;
}

// DanWood (lower difficulty): y = b1 x^b2, 6 observations.
const DANWOOD_X: [f64; 6] = [1.309, 1.471, 1.490, 1.565, 1.611, 1.680];
const DANWOOD_Y: [f64; 6] = [2.138, 3.421, 3.597, 4.340, 4.882, 5.660];
fn danwood(b: &[f64], x: f64) -> f64 {
    b[0] * x.powf(b[1])
}
fn danwood_gradient(b: &[f64], x: f64, g: &mut [f64]) {
    let p = x.powf(b[1]);
    g[0] = p;
    g[1] = b[0] * p * x.ln();
}

// BoxBOD (higher difficulty): y = b1 (1 − exp(−b2 x)), 6 observations.
const BOXBOD_X: [f64; 6] = [1.0, 2.0, 3.0, 5.0, 7.0, 10.0];
const BOXBOD_Y: [f64; 6] = [109.0, 149.0, 149.0, 191.0, 213.0, 224.0];

// MGH09 (higher difficulty): y = b1 (x² + x b2)/(x² + x b3 + b4), 11 observations.
const MGH09_X: [f64; 11] = [
    4.0, 2.0, 1.0, 0.5, 0.25, 0.167, 0.125, 0.1, 0.0833, 0.0714, 0.0625,
];
const MGH09_Y: [f64; 11] = [
    0.1957, 0.1947, 0.1735, 0.1600, 0.0844, 0.0627, 0.0456, 0.0342, 0.0323, 0.0235, 0.0246,
];
fn mgh09(b: &[f64], x: f64) -> f64 {
    b[0] * (x * x + x * b[1]) / (x * x + x * b[2] + b[3])
}
fn mgh09_gradient(b: &[f64], x: f64, g: &mut [f64]) {
    let num = x * x + x * b[1];
    let den = x * x + x * b[2] + b[3];
    g[0] = num / den;
    g[1] = b[0] * x / den;
    g[2] = -b[0] * num * x / (den * den);
    g[3] = -b[0] * num / (den * den);
}

fn datasets() -> Vec<Dataset> {
    vec![
        Dataset {
            name: "Misra1a",
            x: &MISRA1A_X,
            y: &MISRA1A_Y,
            model: exp_rise,
            gradient: exp_rise_gradient,
            starts: [&[500.0, 1e-4], &[250.0, 5e-4]],
            certified: &[2.3894212918E+02, 5.5015643181E-04],
            certified_se: &[2.7070075241E+00, 7.2668688436E-06],
            certified_rss: 1.2455138894E-01,
        },
        Dataset {
            name: "DanWood",
            x: &DANWOOD_X,
            y: &DANWOOD_Y,
            model: danwood,
            gradient: danwood_gradient,
            starts: [&[1.0, 5.0], &[0.7, 4.0]],
            certified: &[7.6886226176E-01, 3.8604055871E+00],
            certified_se: &[1.8281973860E-02, 5.1726610913E-02],
            certified_rss: 4.3173084083E-03,
        },
        Dataset {
            name: "BoxBOD",
            x: &BOXBOD_X,
            y: &BOXBOD_Y,
            model: exp_rise,
            gradient: exp_rise_gradient,
            starts: [&[1.0, 1.0], &[100.0, 0.75]],
            certified: &[2.1380940889E+02, 5.4723748542E-01],
            certified_se: &[1.2354515176E+01, 1.0455993237E-01],
            certified_rss: 1.1680088766E+03,
        },
        Dataset {
            name: "MGH09",
            x: &MGH09_X,
            y: &MGH09_Y,
            model: mgh09,
            gradient: mgh09_gradient,
            starts: [&[25.0, 39.0, 41.5, 39.0], &[0.25, 0.39, 0.415, 0.39]],
            certified: &[
                1.9280693458E-01,
                1.9128232873E-01,
                1.2305650693E-01,
                1.3606233068E-01,
            ],
            certified_se: &[
                1.1435312227E-02,
                1.9633220911E-01,
                8.0842031232E-02,
                9.0025542308E-02,
            ],
            certified_rss: 3.0750560385E-04,
        },
    ]
}

fn rel(a: f64, b: f64) -> f64 {
    ((a - b) / b).abs()
}

/// The typed-in data reproduce the certified RSS at the certified parameters (guards typos).
#[test]
fn typed_data_reproduce_certified_rss() {
    for d in datasets() {
        let mut rss = 0.0;
        for (x, y) in d.x.iter().zip(d.y) {
            let e = y - (d.model)(d.certified, *x);
            rss += e * e;
        }
        assert!(
            rel(rss, d.certified_rss) < 1e-9,
            "{}: rss {rss:e} vs {:e}",
            d.name,
            d.certified_rss
        );
    }
}

fn check(d: &Dataset, start: usize, method: JacobianMethod) {
    let model = |p: &[f64], i: usize| (d.model)(p, d.x[i]);
    let grad = |p: &[f64], i: usize, out: &mut [f64]| (d.gradient)(p, d.x[i], out);
    let problem = LeastSquares {
        y: d.y,
        sigma: None,
        model: &model,
        gradient: Some(&grad),
    };
    let params: Vec<Parameter> = d.starts[start]
        .iter()
        .enumerate()
        .map(|(k, &s)| Parameter::free(&format!("b{}", k + 1), s))
        .collect();
    let options = LmOptions {
        jacobian: method,
        ..LmOptions::default()
    };
    let fit = levenberg_marquardt(&problem, &params, &options);
    let tag = format!("{} start {} {:?}", d.name, start + 1, method);
    let se_report = fit.se_scaled();
    let worst_p = (0..d.certified.len())
        .map(|k| rel(fit.params[k], d.certified[k]))
        .fold(0.0, f64::max);
    let worst_se = (0..d.certified.len())
        .map(|k| rel(se_report[k], d.certified_se[k]))
        .fold(0.0, f64::max);
    println!(
        "{tag}: {:?} in {} iterations, rss {:.10e}, worst rel param {worst_p:.1e}, se {worst_se:.1e}",
        fit.outcome, fit.iterations, fit.chi2
    );
    assert!(
        fit.converged(),
        "{tag}: {:?} after {} iterations",
        fit.outcome,
        fit.iterations
    );
    assert!(
        rel(fit.chi2, d.certified_rss) < 1e-9,
        "{tag}: rss {:e}",
        fit.chi2
    );
    let se = fit.se_scaled();
    #[allow(clippy::needless_range_loop)]
    for k in 0..d.certified.len() {
        assert!(
            rel(fit.params[k], d.certified[k]) < 1e-7,
            "{tag}: b{} = {:.10e} vs {:.10e}",
            k + 1,
            fit.params[k],
            d.certified[k]
        );
        assert!(
            rel(se[k], d.certified_se[k]) < 1e-6,
            "{tag}: se b{} = {:.10e} vs {:.10e}",
            k + 1,
            se[k],
            d.certified_se[k]
        );
    }
}

#[test]
fn certified_values_from_both_starts_numeric_jacobian() {
    for d in datasets() {
        for s in 0..2 {
            check(&d, s, JacobianMethod::CentralDifference);
        }
    }
}

#[test]
fn certified_values_from_both_starts_analytic_jacobian() {
    for d in datasets() {
        for s in 0..2 {
            check(&d, s, JacobianMethod::Analytic);
        }
    }
}
