//! Run time against error: for a campaign that sweeps numerics (`sweep.kappa`,
//! `sweep.dt_fraction`), every setting's error of μ_eff, φ_s, Z_c and Θ relative to the most
//! expensive setting at the same physical state point (same μ_p, target and replica), in per
//! cent and in units of the combined standard error, against its CPU seconds; which settings
//! are on the Pareto front; and the cheapest setting within an error budget.
//!
//! CPU seconds are the cache's recorded wall times × engine threads (`meta.toml`, `EntryMeta::cpu_s`:
//! the case's shear run plus its share of the packing), so this is computed at export time and written beside the report
//! (`report/cost_vs_error.*`), never into a cached artifact. Pure: the caller gathers the
//! numbers and writes the files.

use std::collections::BTreeMap;
use std::fmt::Write as _;

use crate::figures::svg::{
    Axis, Dash, Figure, LegendPos, MarkerShape, MarkerStyle, Panel, Point, Series, SeriesStyle,
};

/// The observables compared, as (column name, symbol).
pub const OBSERVABLES: [(&str, &str); 4] = [
    ("mu_eff", "μ_eff"),
    ("phi_s", "φ_s"),
    ("z_c", "Z_c"),
    ("theta", "Θ"),
];

/// Error budgets the recommendation is given for (relative, worst observable and point).
pub const BUDGETS: [f64; 3] = [0.01, 0.02, 0.05];

/// A difference from the reference within this many combined standard errors is not resolved
/// by the sweep: it does not count against a budget (the table still shows it).
pub const RESOLVED_SIGMA: f64 = 2.0;

/// One case as the comparison sees it.
#[derive(Clone, Debug, PartialEq)]
pub struct CaseCost {
    /// The numerics setting, e.g. `κ = 1e4, dt = 0.15 t_R`.
    pub setting: String,
    /// The physical state point it samples (cases with equal points are compared).
    pub point: String,
    /// CPU seconds it took (shear plus its share of the packing).
    pub cpu_s: f64,
    /// (mean, se) of each of [`OBSERVABLES`] (NaN where the case has none).
    pub values: [(f64, f64); 4],
}

/// One setting's cost and its worst errors over the state points it shares with the
/// reference.
#[derive(Clone, Debug, PartialEq)]
pub struct SettingCost {
    /// The setting.
    pub setting: String,
    /// Mean CPU seconds per case.
    pub cpu_s: f64,
    /// Largest |relative error| of each observable over the points (NaN: never comparable).
    pub worst_rel: [f64; 4],
    /// Largest |error| / combined se of each observable over the points.
    pub worst_sigma: [f64; 4],
    /// State points compared.
    pub points: usize,
    /// Per state point, each observable's (|relative error|, |error| / combined se).
    pub per_point: Vec<[(f64, f64); 4]>,
    /// The most expensive setting at every point it appears in (errors are 0 by definition).
    pub reference: bool,
    /// No other setting is both cheaper and at most as wrong (worst observable).
    pub on_front: bool,
}

impl SettingCost {
    /// The worst relative error over every observable (NaN when none is comparable).
    pub fn worst(&self) -> f64 {
        finite_max(self.worst_rel.iter().copied())
    }

    /// Whether every observable at every point is within `budget` of the reference, or its
    /// difference is not resolved (≤ [`RESOLVED_SIGMA`] combined se). A missing comparison
    /// (no value) does not count.
    pub fn meets(&self, budget: f64) -> bool {
        self.per_point
            .iter()
            .flatten()
            .all(|&(rel, sigma)| !rel.is_finite() || rel <= budget || sigma <= RESOLVED_SIGMA)
    }

    /// The largest relative error that the sweep resolves (> [`RESOLVED_SIGMA`] se), if any.
    pub fn worst_resolved(&self) -> Option<f64> {
        self.per_point
            .iter()
            .flatten()
            .filter(|(rel, sigma)| rel.is_finite() && *sigma > RESOLVED_SIGMA)
            .map(|&(rel, _)| rel)
            .reduce(f64::max)
    }
}

/// The largest finite value (NaN when there is none).
fn finite_max(values: impl Iterator<Item = f64>) -> f64 {
    values.filter(|v| v.is_finite()).fold(f64::NAN, f64::max)
}

/// The per-setting table, cheapest first. Each state point's reference is its most expensive
/// case; a setting's error is its worst over the points.
pub fn cost_vs_error(cases: &[CaseCost]) -> Vec<SettingCost> {
    let mut by_point: BTreeMap<&str, Vec<&CaseCost>> = BTreeMap::new();
    for c in cases {
        by_point.entry(c.point.as_str()).or_default().push(c);
    }
    struct Acc {
        cpu: Vec<f64>,
        per_point: Vec<[(f64, f64); 4]>,
        reference_everywhere: bool,
    }
    let mut acc: BTreeMap<&str, Acc> = BTreeMap::new();
    for group in by_point.values() {
        let reference = group
            .iter()
            .copied()
            .max_by(|a, b| a.cpu_s.total_cmp(&b.cpu_s))
            .expect("a group has a case");
        for c in group {
            let a = acc.entry(c.setting.as_str()).or_insert(Acc {
                cpu: Vec::new(),
                per_point: Vec::new(),
                reference_everywhere: true,
            });
            a.cpu.push(c.cpu_s);
            a.reference_everywhere &= std::ptr::eq(*c, reference);
            let mut here = [(f64::NAN, f64::NAN); 4];
            #[allow(clippy::needless_range_loop)] // k indexes values and here alike
            for k in 0..4 {
                let ((x, sx), (r, sr)) = (c.values[k], reference.values[k]);
                let rel = ((x - r) / r).abs();
                let mut sigma = (x - r).abs() / (sx * sx + sr * sr).sqrt();
                // The reference against itself, without error bars: no difference at all.
                if !sigma.is_finite() && x == r && rel.is_finite() {
                    sigma = 0.0;
                }
                here[k] = (rel, sigma);
            }
            a.per_point.push(here);
        }
    }
    let mut rows: Vec<SettingCost> = acc
        .into_iter()
        .map(|(setting, a)| SettingCost {
            setting: setting.to_owned(),
            cpu_s: a.cpu.iter().sum::<f64>() / a.cpu.len() as f64,
            worst_rel: std::array::from_fn(|k| finite_max(a.per_point.iter().map(|p| p[k].0))),
            worst_sigma: std::array::from_fn(|k| finite_max(a.per_point.iter().map(|p| p[k].1))),
            points: a.per_point.len(),
            per_point: a.per_point,
            reference: a.reference_everywhere,
            on_front: false,
        })
        .collect();
    rows.sort_by(|a, b| a.cpu_s.total_cmp(&b.cpu_s).then(a.setting.cmp(&b.setting)));
    let worst: Vec<f64> = rows.iter().map(SettingCost::worst).collect();
    for i in 0..rows.len() {
        let dominated = (0..rows.len()).any(|j| {
            j != i
                && rows[j].cpu_s <= rows[i].cpu_s
                && worst[j] <= worst[i]
                && (rows[j].cpu_s < rows[i].cpu_s || worst[j] < worst[i])
        });
        rows[i].on_front = worst[i].is_finite() && !dominated;
    }
    rows
}

/// The cheapest setting that [`SettingCost::meets`] `budget`.
pub fn recommend(rows: &[SettingCost], budget: f64) -> Option<&SettingCost> {
    rows.iter()
        .filter(|r| r.meets(budget))
        .min_by(|a, b| a.cpu_s.total_cmp(&b.cpu_s))
}

fn pct(v: f64) -> String {
    if v.is_finite() {
        format!("{:.2} %", 100.0 * v)
    } else {
        "–".into()
    }
}

fn sig(v: f64) -> String {
    if v.is_finite() {
        format!("{v:.1} σ")
    } else {
        "–".into()
    }
}

/// `cost_vs_error.md`: the table and the recommendation for each of [`BUDGETS`].
pub fn markdown(campaign: &str, rows: &[SettingCost]) -> String {
    let mut m = String::new();
    let _ = writeln!(m, "# Run time against error: {campaign}\n");
    let _ = writeln!(
        m,
        "Each setting's worst error over the state points, relative to the most expensive setting at the same point (per cent, and in units of the combined standard error), against its mean CPU seconds per case (shear run plus its share of the packing, from the cache's recorded wall times × engine threads; they differ between machines and runs). ◆: on the Pareto front.\n"
    );
    let _ = writeln!(
        m,
        "A setting meets a budget when every observable at every point is within it, or differs from the reference by at most {RESOLVED_SIGMA} combined standard errors (a difference this sweep does not resolve). A sweep whose differences all lie within the noise therefore recommends its cheapest setting: sample longer to resolve smaller errors.\n"
    );
    let mut head = "| setting | CPU s per case | points |".to_string();
    let mut rule = "|---|---|---|".to_string();
    for (_, sym) in OBSERVABLES {
        let _ = write!(head, " {sym} |");
        rule.push_str("---|");
    }
    let _ = writeln!(m, "{head}\n{rule}");
    for r in rows {
        let mut line = format!(
            "| {}{}{} | {:.1} | {} |",
            r.setting,
            if r.reference { " (reference)" } else { "" },
            if r.on_front { " ◆" } else { "" },
            r.cpu_s,
            r.points
        );
        for k in 0..4 {
            let _ = write!(
                line,
                " {} ({}) |",
                pct(r.worst_rel[k]),
                sig(r.worst_sigma[k])
            );
        }
        let _ = writeln!(m, "{line}");
    }
    let _ = writeln!(m, "\n## Recommended settings\n");
    for budget in BUDGETS {
        let _ = match recommend(rows, budget) {
            Some(r) => writeln!(
                m,
                "- within {}: **{}** ({:.1} CPU s per case; {})",
                pct(budget),
                r.setting,
                r.cpu_s,
                match r.worst_resolved() {
                    Some(w) => format!("largest resolved error {}", pct(w)),
                    None if r.reference => "the reference".to_owned(),
                    None => format!("no difference resolved, largest seen {}", pct(r.worst())),
                }
            ),
            None => writeln!(m, "- within {}: no setting of this sweep", pct(budget)),
        };
    }
    m
}

/// `cost_vs_error.csv`: one row per setting.
pub fn csv(rows: &[SettingCost]) -> String {
    let mut c = String::from("setting,cpu_s,points,reference,on_front");
    for (name, _) in OBSERVABLES {
        let _ = write!(c, ",{name}_worst_rel,{name}_worst_sigma");
    }
    c.push('\n');
    for r in rows {
        let _ = write!(
            c,
            "\"{}\",{},{},{},{}",
            r.setting.replace('"', "'"),
            r.cpu_s,
            r.points,
            r.reference,
            r.on_front
        );
        for k in 0..4 {
            let _ = write!(c, ",{},{}", r.worst_rel[k], r.worst_sigma[k]);
        }
        c.push('\n');
    }
    c
}

/// The figure: each observable's worst relative error (per cent) against CPU seconds, one
/// marker per setting, and the Pareto front of the worst observable as a line.
pub fn figure(campaign: &str, rows: &[SettingCost]) -> Figure {
    const COLOURS: [&str; 4] = ["#1f77b4", "#d62728", "#2ca02c", "#9467bd"];
    const SHAPES: [MarkerShape; 4] = [
        MarkerShape::Circle,
        MarkerShape::Square,
        MarkerShape::TriangleUp,
        MarkerShape::Diamond,
    ];
    // The y range reaches two decades below the smallest error shown, so that the legend in
    // the lower right corner covers no marker.
    let shown: Vec<f64> = rows
        .iter()
        .flat_map(|r| r.worst_rel)
        .map(|v| 100.0 * v)
        .filter(|v| v.is_finite() && *v > 0.0)
        .collect();
    let lo = shown.iter().copied().fold(1.0, f64::min) / 100.0;
    let hi = shown.iter().copied().fold(1.0, f64::max) * 2.0;
    let mut panel = Panel::new(
        "",
        "error against cost",
        Axis::log("CPU s per case"),
        Axis::log("worst |error| (%)").with_range(lo, hi),
    );
    panel.legend = LegendPos::LowerRight;
    // A zero error (the reference) cannot sit on a log axis: it is left out of the markers.
    for (k, (_, sym)) in OBSERVABLES.iter().enumerate() {
        panel.series.push(Series {
            label: (*sym).to_owned(),
            style: SeriesStyle::Markers(MarkerStyle {
                shape: SHAPES[k],
                colour: COLOURS[k],
                filled: true,
            }),
            points: rows
                .iter()
                .map(|r| Point::new(r.cpu_s, 100.0 * r.worst_rel[k]))
                .collect(),
        });
    }
    panel.series.push(Series {
        label: "Pareto front (worst observable)".into(),
        style: SeriesStyle::Line {
            colour: "#444444",
            dash: Dash::Dotted,
            width: 1.2,
        },
        points: rows
            .iter()
            .filter(|r| r.on_front && r.worst() > 0.0)
            .map(|r| Point::new(r.cpu_s, 100.0 * r.worst()))
            .collect(),
    });
    Figure {
        id: "cost".into(),
        title: format!("{campaign}: run time against error"),
        panels: vec![panel],
        columns: 1,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn case(setting: &str, point: &str, cpu_s: f64, mu: f64) -> CaseCost {
        CaseCost {
            setting: setting.into(),
            point: point.into(),
            cpu_s,
            values: [
                (mu, 0.001),
                (0.6, 0.001),
                (f64::NAN, f64::NAN),
                (1e-3, 1e-4),
            ],
        }
    }

    #[test]
    fn errors_are_against_the_most_expensive_case_of_each_point() {
        let cases = [
            case("fine", "a", 100.0, 0.40),
            case("mid", "a", 30.0, 0.404),
            case("coarse", "a", 10.0, 0.42),
            case("fine", "b", 120.0, 0.50),
            case("mid", "b", 25.0, 0.491),
            case("coarse", "b", 9.0, 0.50),
        ];
        let rows = cost_vs_error(&cases);
        let names: Vec<&str> = rows.iter().map(|r| r.setting.as_str()).collect();
        assert_eq!(names, ["coarse", "mid", "fine"], "cheapest first");
        let (coarse, mid, fine) = (&rows[0], &rows[1], &rows[2]);
        assert!(fine.reference && !mid.reference && !coarse.reference);
        assert_eq!(fine.worst_rel[0], 0.0);
        // mid: 1 % at a, 1.8 % at b → worst 1.8 %; se 0.001 each → Δ 0.009 is 6.4 σ at b.
        assert!(
            (mid.worst_rel[0] - 0.018).abs() < 1e-12,
            "{}",
            mid.worst_rel[0]
        );
        assert!((mid.worst_sigma[0] - 0.009 / (2f64.sqrt() * 0.001)).abs() < 1e-9);
        assert!((coarse.worst_rel[0] - 0.05).abs() < 1e-12);
        assert!(coarse.worst_rel[2].is_nan(), "Z_c absent everywhere");
        assert_eq!(coarse.points, 2);
        assert!((mid.cpu_s - 27.5).abs() < 1e-12);
        // Each is cheaper or better than the others: all on the front.
        assert!(rows.iter().all(|r| r.on_front));
        assert_eq!(recommend(&rows, 0.01).unwrap().setting, "fine");
        assert_eq!(recommend(&rows, 0.02).unwrap().setting, "mid");
        assert_eq!(recommend(&rows, 0.05).unwrap().setting, "coarse");
        let md = markdown("c", &rows);
        assert!(md.contains("within 2.00 %: **mid**"), "{md}");
        assert!(csv(&rows).lines().count() == 4);
    }

    #[test]
    fn a_difference_the_sweep_does_not_resolve_does_not_count_against_a_budget() {
        let noisy = |setting: &str, cpu_s: f64, mu: f64| CaseCost {
            values: [(mu, 0.02), (0.6, 0.001), (f64::NAN, f64::NAN), (1e-3, 1e-4)],
            ..case(setting, "a", cpu_s, mu)
        };
        // 5 % off but only 0.7 σ: within every budget.
        let rows = cost_vs_error(&[noisy("fine", 100.0, 0.40), noisy("coarse", 10.0, 0.42)]);
        assert!(rows[0].meets(0.01));
        assert_eq!(recommend(&rows, 0.01).unwrap().setting, "coarse");
        let md = markdown("c", &rows);
        assert!(md.contains("does not resolve"), "{md}");
    }

    #[test]
    fn a_costlier_and_worse_setting_is_off_the_front() {
        let cases = [
            case("fine", "a", 100.0, 0.40),
            case("bad", "a", 50.0, 0.44),
            case("good", "a", 20.0, 0.401),
        ];
        let rows = cost_vs_error(&cases);
        let bad = rows.iter().find(|r| r.setting == "bad").unwrap();
        assert!(!bad.on_front);
        assert!(rows.iter().find(|r| r.setting == "good").unwrap().on_front);
        assert_eq!(recommend(&rows, 0.05).unwrap().setting, "good");
        let fig = figure("c", &rows);
        assert_eq!(fig.panels[0].series.len(), 5);
        assert!(crate::figures::svg::render(&fig).contains("<svg"));
    }
}
