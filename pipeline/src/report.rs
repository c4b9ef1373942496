//! The campaign report: `results/<campaign>/report/` with the ten paper figures (SVG, plus the
//! CSV of the data behind each), `index.html` (self-contained, figures inline), `report.md`, and
//! `fits.toml` (every equation group, paper vs ours, with verdicts).
//!
//! Verdict rule (stated in every output): the paper's value carries the rounding uncertainty of
//! how it is printed, h = half a unit in its last printed digit (0.13 → 0.005); with our standard
//! error se, σ = √(se² + h²) and d = (ours − paper)/σ. |d| ≤ 2 agrees, 2 < |d| ≤ 3 is tension,
//! |d| > 3 disagrees. A fit that did not converge, a parameter without se (held fixed, or not
//! determined), or one without a paper value gets no verdict.
//!
//! All files are written atomically (temporary name in the same directory, then rename).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use granrheo_analysis::fits::{CampaignFits, EquationFit, FitStatus, Group};

use crate::figures::{paper_figures, FigureInputs, FigureOutput};
use crate::reference::{quoted_half_unit, PaperReference};

mod headline;
pub use headline::{headline_rows, verdict_sentence, HeadlineConstant, HeadlineRow, HEADLINE};

/// The equation groups fits.toml always has (the section names of paper.toml; `theta` holds
/// the granular-temperature fits).
pub const REQUIRED_GROUPS: [Group; 9] = Group::FITTED;

/// What a reader needs to know to judge the numbers.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Fidelity {
    /// Manifest name or path.
    pub manifest: String,
    /// Stiffness number κ = (E/((1−ν²)σ_n))^(2/3) (the smallest over the campaign).
    pub kappa: f64,
    /// Mobile spheres per cell.
    pub n_mobile: usize,
    /// Glued wall spheres per cell.
    pub n_wall: usize,
    /// Periodic length in x, m.
    pub box_x_m: f64,
    /// Periodic length in y, m.
    pub box_y_m: f64,
    /// Mean gap H between the walls, m, if known.
    pub cell_height_m: Option<f64>,
    /// Mean mobile diameter d̄, m.
    pub mean_diameter_m: f64,
    /// Time step as a fraction of `dt_reference`.
    pub dt_fraction: f64,
    /// The time scale the time step is a fraction of (e.g. "Rayleigh time").
    pub dt_reference: String,
    /// Target inertial numbers: smallest, largest and how many (`None` for wall-speed sweeps).
    pub inertial_numbers: Option<(f64, f64, usize)>,
    /// Strain discarded before sampling.
    pub strain_discarded: f64,
    /// Strain sampled: the smallest and largest over the cases (they differ when
    /// `protocol.strain_sample` gives one value per state point).
    pub strain_sampled: (f64, f64),
    /// Restitution coefficient measured from a binary collision at the production dt, if run.
    pub restitution_measured: Option<f64>,
    /// Number of cases.
    pub n_cases: usize,
    /// Total CPU time of the simulations, s. `None` writes [`CPU_TIME_SLOT`] instead: the report
    /// stage leaves the measured time out of its cached files (so they are reproducible) and
    /// [`fill_cpu_time`] puts it in when the report is exported.
    pub total_cpu_s: Option<f64>,
    /// Further lines (e.g. "normal force unclamped").
    pub notes: Vec<String>,
}

/// Everything the report reads.
#[derive(Clone, Copy, Debug)]
pub struct ReportInputs<'a> {
    /// Campaign name (the report directory's parent name).
    pub campaign: &'a str,
    /// What the figures draw (rows, fits, histograms, profiles, side view, τ series).
    pub figures: FigureInputs<'a>,
    /// Fidelity block.
    pub fidelity: &'a Fidelity,
}

/// What `write_report` wrote.
#[derive(Clone, Debug, PartialEq)]
pub struct ReportSummary {
    /// The report directory.
    pub dir: PathBuf,
    /// index.html.
    pub index_html: PathBuf,
    /// report.md.
    pub report_md: PathBuf,
    /// fits.toml.
    pub fits_toml: PathBuf,
    /// The figure SVGs, fig01… fig10.
    pub figures: Vec<PathBuf>,
    /// The CSV beside each figure.
    pub figure_data: Vec<PathBuf>,
    /// A short paper-vs-ours table for the terminal.
    pub table: String,
}

/// Verdict of one parameter against the paper.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Verdict {
    /// |d| ≤ 2.
    Agrees,
    /// 2 < |d| ≤ 3.
    Tension,
    /// |d| > 3.
    Disagrees,
    /// The paper gives no value for this parameter.
    NoPaperValue,
    /// No usable estimate (fit skipped, not converged, or non-finite).
    NoEstimate,
    /// The parameter was held at the paper's value, not fitted.
    Held,
}

impl Verdict {
    /// The word used in the outputs.
    pub fn as_str(self) -> &'static str {
        match self {
            Verdict::Agrees => "agrees",
            Verdict::Tension => "tension",
            Verdict::Disagrees => "disagrees",
            Verdict::NoPaperValue => "no paper value",
            Verdict::NoEstimate => "no estimate",
            Verdict::Held => "held at paper value",
        }
    }
}

/// One parameter compared with the paper.
#[derive(Clone, Debug, PartialEq)]
pub struct Comparison {
    /// Equation group.
    pub group: String,
    /// Fit label.
    pub label: String,
    /// Parameter name.
    pub param: String,
    /// Our value.
    pub value: f64,
    /// Our standard error (NaN when unavailable).
    pub se: f64,
    /// The paper's value.
    pub paper: Option<f64>,
    /// Rounding uncertainty of the paper's printed value.
    pub paper_rounding: Option<f64>,
    /// (ours − paper)/σ.
    pub diff_sigma: Option<f64>,
    /// Verdict.
    pub verdict: Verdict,
}

/// The stated tolerance, as printed in the outputs.
pub const TOLERANCE_RULE: &str =
    "sigma = sqrt(se^2 + h^2), h = half a unit in the last digit the paper prints; \
d = (ours - paper)/sigma; |d| <= 2 agrees, 2 < |d| <= 3 tension, |d| > 3 disagrees";

/// Compare one fit's parameters with the paper.
pub fn compare(fit: &EquationFit, paper: &PaperReference) -> Vec<Comparison> {
    fit.params
        .iter()
        .map(|p| {
            // A parameter without se and without a paper value is a reported measure (a collapse
            // χ², a fixed exponent): no reference lookup for it.
            let paper_value = match p.paper {
                Some(v) => Some(v),
                None if p.se.is_finite() => paper.paper_value(fit.group, fit.mu_p, &p.name),
                None => None,
            };
            let rounding = paper_value.map(quoted_half_unit);
            let converged = matches!(fit.status, FitStatus::Converged(_));
            // A parameter without a standard error was held fixed (or is ill-determined): it
            // confirms nothing, whatever its value.
            let held = !p.se.is_finite() && paper_value == Some(p.value);
            let (diff_sigma, verdict) = match paper_value {
                _ if !converged || !p.value.is_finite() => (None, Verdict::NoEstimate),
                _ if held => (None, Verdict::Held),
                Some(_) if !p.se.is_finite() => (None, Verdict::NoEstimate),
                None => (None, Verdict::NoPaperValue),
                Some(pv) => {
                    let se = p.se;
                    let h = rounding.unwrap_or(0.0);
                    let sigma = (se * se + h * h).sqrt();
                    if sigma > 0.0 {
                        let d = (p.value - pv) / sigma;
                        let v = if d.abs() <= 2.0 {
                            Verdict::Agrees
                        } else if d.abs() <= 3.0 {
                            Verdict::Tension
                        } else {
                            Verdict::Disagrees
                        };
                        (Some(d), v)
                    } else {
                        (None, Verdict::NoEstimate)
                    }
                }
            };
            Comparison {
                group: fit.group.name().to_string(),
                label: fit.label.clone(),
                param: p.name.clone(),
                value: p.value,
                se: p.se,
                paper: paper_value,
                paper_rounding: rounding,
                diff_sigma,
                verdict,
            }
        })
        .collect()
}

fn status_word(status: &FitStatus) -> (&'static str, &str) {
    match status {
        FitStatus::Converged(s) => ("converged", s),
        FitStatus::NotConverged(s) => ("not_converged", s),
        FitStatus::Skipped(s) => ("skipped", s),
    }
}

/// The equation groups in report order: the required ones, then `input` (the row counts).
fn group_order(fits: &CampaignFits) -> Vec<Group> {
    let mut groups: Vec<Group> = REQUIRED_GROUPS.to_vec();
    for f in &fits.fits {
        if !groups.contains(&f.group) {
            groups.push(f.group);
        }
    }
    groups
}

/// A fit's label as the outputs name it: "all" for a campaign-wide fit (empty label).
fn label_or_all(label: &str) -> String {
    if label.is_empty() {
        "all".to_string()
    } else {
        label.to_string()
    }
}

fn finite(v: f64) -> Option<toml::Value> {
    v.is_finite().then_some(toml::Value::Float(v))
}

/// The fits.toml document: one table per equation group (the required ones always present),
/// one sub-table per fit label, parameters under `params`.
pub fn fits_toml(campaign: &str, fits: &CampaignFits, paper: &PaperReference) -> String {
    let mut root = toml::Table::new();
    let mut meta = toml::Table::new();
    meta.insert("campaign".into(), campaign.into());
    meta.insert("tolerance".into(), TOLERANCE_RULE.into());
    meta.insert(
        "n_fits".into(),
        toml::Value::Integer(fits.fits.len() as i64),
    );
    root.insert("meta".into(), toml::Value::Table(meta));
    for group in group_order(fits) {
        let members = fits.in_group(group).collect::<Vec<_>>();
        let mut g = toml::Table::new();
        g.insert("title".into(), group.title().into());
        let (status, reason) = if members.is_empty() {
            (
                "skipped",
                Some("the fit stage produced no fit of this group".to_string()),
            )
        } else if members
            .iter()
            .all(|f| matches!(f.status, FitStatus::Skipped(_)))
        {
            let reasons: Vec<&str> = members.iter().map(|f| status_word(&f.status).1).collect();
            ("skipped", Some(reasons.join("; ")))
        } else if members
            .iter()
            .any(|f| matches!(f.status, FitStatus::Converged(_)))
        {
            ("fitted", None)
        } else {
            ("not_converged", None)
        };
        g.insert("status".into(), status.into());
        if let Some(r) = reason {
            g.insert("reason".into(), r.into());
        }
        g.insert("n_fits".into(), toml::Value::Integer(members.len() as i64));
        for fit in members {
            let mut t = toml::Table::new();
            let (word, detail) = status_word(&fit.status);
            t.insert("equation".into(), fit.equation.clone().into());
            if let Some(m) = fit.model {
                t.insert("model".into(), m.name().into());
            }
            if let Some(mu_p) = fit.mu_p {
                t.insert("mu_p".into(), toml::Value::Float(mu_p));
            }
            t.insert("status".into(), word.into());
            t.insert(
                if word == "skipped" {
                    "reason"
                } else {
                    "detail"
                }
                .into(),
                detail.to_string().into(),
            );
            if let Some(v) = finite(fit.r_squared) {
                t.insert("r_squared".into(), v);
            }
            if let Some(v) = finite(fit.reduced_chi2) {
                t.insert("reduced_chi2".into(), v);
            }
            t.insert("n_points".into(), toml::Value::Integer(fit.n_points as i64));
            let mut params = toml::Table::new();
            for c in compare(fit, paper) {
                let mut p = toml::Table::new();
                if let Some(v) = finite(c.value) {
                    p.insert("value".into(), v);
                }
                if let Some(v) = finite(c.se) {
                    p.insert("se".into(), v);
                }
                if let Some(v) = c.paper {
                    p.insert("paper".into(), toml::Value::Float(v));
                }
                if let Some(v) = c.paper_rounding {
                    p.insert("paper_rounding".into(), toml::Value::Float(v));
                }
                if let Some(v) = c.diff_sigma.and_then(finite) {
                    p.insert("diff_sigma".into(), v);
                }
                p.insert("verdict".into(), c.verdict.as_str().into());
                params.insert(c.param.clone(), toml::Value::Table(p));
            }
            if !params.is_empty() {
                t.insert("params".into(), toml::Value::Table(params));
            }
            g.insert(label_or_all(&fit.label), toml::Value::Table(t));
        }
        root.insert(group.name().to_string(), toml::Value::Table(g));
    }
    let mut out = String::from("# granrheo fits: paper vs ours for every equation group.\n");
    let _ = writeln!(out, "# Verdict rule: {TOLERANCE_RULE}.");
    out.push_str(
        &toml::to_string(&root).unwrap_or_else(|e| format!("# serialisation failed: {e}\n")),
    );
    out
}

/// Format value ± se with about three significant digits of the se.
fn value_se(value: f64, se: f64) -> String {
    if !value.is_finite() {
        return "n/a".into();
    }
    if se.is_finite() && se > 0.0 {
        let decimals = (2 - se.log10().floor() as i32).clamp(0, 10) as usize;
        format!("{value:.decimals$} ± {se:.decimals$}")
    } else {
        format!("{value:.4} ± n/a")
    }
}

/// A headline row's paper value, ours ± se and d/σ, as shown.
fn headline_cells(r: &HeadlineRow) -> (String, String, String) {
    match &r.comparison {
        Some(c) => (
            paper_number(c.paper),
            value_se(c.value, c.se),
            opt_num(c.diff_sigma, 2),
        ),
        None => ("—".into(), "not fitted".into(), "—".into()),
    }
}

/// A paper value as the paper prints it (shortest round-trip form: 0.13, 3.5).
fn paper_number(v: Option<f64>) -> String {
    match v {
        Some(v) if v.is_finite() => format!("{v}"),
        _ => "—".into(),
    }
}

fn opt_num(v: Option<f64>, decimals: usize) -> String {
    match v {
        Some(v) if v.is_finite() => format!("{v:.decimals$}"),
        _ => "—".into(),
    }
}

/// Comparisons of the campaign-wide fits that have a paper value (the terminal table's rows).
fn terminal_rows(fits: &CampaignFits, paper: &PaperReference) -> Vec<Comparison> {
    fits.fits
        .iter()
        .flat_map(|f| compare(f, paper))
        .filter(|c| c.paper.is_some() && c.verdict != Verdict::Held)
        .collect()
}

/// The paper-vs-ours tables printed on the terminal: the headline constants with the
/// verdict first, then every compared parameter.
pub fn terminal_table(fits: &CampaignFits, paper: &PaperReference) -> String {
    let mut out = String::new();
    let rows = headline_rows(fits, paper);
    let _ = writeln!(out, "{}\n", verdict_sentence(&rows));
    let _ = writeln!(
        out,
        "{:<20} {:<9} {:>10} {:>24} {:>8}  verdict",
        "constant", "from", "paper", "ours ± se", "d/σ"
    );
    for r in &rows {
        let (paper_v, ours, d) = headline_cells(r);
        let _ = writeln!(
            out,
            "{:<20} {:<9} {:>10} {:>24} {:>8}  {}",
            r.constant.symbol,
            r.constant.equation,
            paper_v,
            ours,
            d,
            r.verdict().as_str()
        );
    }
    let _ = writeln!(out, "\nEvery compared parameter:");
    let _ = writeln!(
        out,
        "{:<18} {:<22} {:<16} {:>10} {:>24} {:>8}  verdict",
        "group", "label", "param", "paper", "ours ± se", "d/σ"
    );
    for c in terminal_rows(fits, paper) {
        let label: String = c.label.chars().take(22).collect();
        let _ = writeln!(
            out,
            "{:<18} {:<22} {:<16} {:>10} {:>24} {:>8}  {}",
            c.group,
            label,
            c.param,
            opt_num(c.paper, 4),
            value_se(c.value, c.se),
            opt_num(c.diff_sigma, 2),
            c.verdict.as_str()
        );
    }
    let skipped: Vec<&str> = REQUIRED_GROUPS
        .into_iter()
        .filter(|g| {
            !fits
                .in_group(*g)
                .any(|f| !matches!(f.status, FitStatus::Skipped(_)))
        })
        .map(Group::name)
        .collect();
    if !skipped.is_empty() {
        let _ = writeln!(out, "skipped groups: {}", skipped.join(", "));
    }
    out
}

/// The equation texts of a group's fits, each once, with the labels that share it (the text
/// carries the fit stage's choices and, for model comparisons, its verdict).
fn equations(fits: &[EquationFit], group: Group) -> Vec<(String, String)> {
    let mut out: Vec<(Vec<String>, String)> = Vec::new();
    for f in fits
        .iter()
        .filter(|f| f.group == group && !f.equation.is_empty())
    {
        let label = label_or_all(&f.label);
        match out.iter_mut().find(|(_, eq)| *eq == f.equation) {
            Some((labels, _)) => labels.push(label),
            None => out.push((vec![label], f.equation.clone())),
        }
    }
    out.into_iter()
        .map(|(labels, eq)| (labels.join(", "), eq))
        .collect()
}

/// What limits the numbers, stated from the fidelity block and the rows: the rigid-limit
/// threshold κ ≳ 1e4, a cell height of ≳ 15 d̄ (our measured height bias, docs/measurements.md
/// §1), untrusted
/// cases, and the restitution against the paper's "around 0.20".
pub fn caveats(inputs: &ReportInputs) -> Vec<String> {
    let f = inputs.fidelity;
    let mut out = Vec::new();
    if f.kappa.is_finite() && f.kappa > 0.0 && f.kappa < 1e4 {
        out.push(format!(
            "Caveat: κ = {:.3e} is below the usual rigid-limit threshold κ ≳ 1e4 (the paper's 100 Pa case has κ ≈ 4.5e5).",
            f.kappa
        ));
    }
    if let Some(h) = f.cell_height_m {
        let ratio = h / f.mean_diameter_m;
        if ratio.is_finite() && ratio < 15.0 {
            out.push(format!(
                "Caveat: the cell is {ratio:.1} d̄ tall; below ≈ 15 d̄ the walls bias μ_eff low (measured with the corrected wall law, docs/measurements.md §1: a ≈ 7 d̄ cell reads 2–5 % below a 21 d̄ cell at I ≤ 0.1, a 13 d̄ cell within ≈ 1 %)."
            ));
        }
    }
    let untrusted = inputs.figures.rows.iter().filter(|r| !r.trusted).count();
    if untrusted > 0 {
        out.push(format!(
            "Caveat: {untrusted} of {} cases were not trusted by the observe stage (block means still drifting); the fits leave them out and the figures draw them with open markers.",
            inputs.figures.rows.len()
        ));
    }
    if let Some(e) = f.restitution_measured {
        out.push(format!(
            "Measured restitution e = {e:.3}; the paper says \"around 0.20\"."
        ));
    }
    out
}

fn fidelity_rows(f: &Fidelity) -> Vec<(&'static str, String)> {
    let mm = |v: f64| format!("{:.2} mm", v * 1e3);
    vec![
        ("manifest", f.manifest.clone()),
        ("stiffness number κ", format!("{:.3e}", f.kappa)),
        ("mobile spheres N", f.n_mobile.to_string()),
        ("wall spheres", f.n_wall.to_string()),
        (
            "box (x × y)",
            format!("{} × {}", mm(f.box_x_m), mm(f.box_y_m)),
        ),
        (
            "cell height H",
            match f.cell_height_m {
                Some(h) if f.mean_diameter_m > 0.0 => {
                    format!("{} ({:.1} d̄)", mm(h), h / f.mean_diameter_m)
                }
                Some(h) => mm(h),
                None => "—".into(),
            },
        ),
        ("mean diameter d̄", mm(f.mean_diameter_m)),
        (
            "time step",
            format!("{} × {}", f.dt_fraction, f.dt_reference),
        ),
        (
            "inertial numbers I",
            match f.inertial_numbers {
                Some((lo, hi, n)) => format!(
                    "{lo}–{hi} ({n} values; the paper spans ≈ 1e-4 to 1: below the smallest, μ_s and φ_m are extrapolated by Eqs. 1–2)"
                ),
                None => "— (wall-speed sweep)".into(),
            },
        ),
        (
            "strain discarded / sampled",
            match f.strain_sampled {
                (lo, hi) if lo == hi => format!("{} / {lo}", f.strain_discarded),
                (lo, hi) => format!("{} / {lo}–{hi} (by state point)", f.strain_discarded),
            },
        ),
        ("measured restitution e", opt_num(f.restitution_measured, 4)),
        ("cases", f.n_cases.to_string()),
        (
            "total CPU time",
            f.total_cpu_s
                .map_or(CPU_TIME_SLOT.into(), |s| format_cpu_time(Some(s))),
        ),
    ]
}

/// The report's self-contained HTML page.
pub const INDEX_FILE: &str = "index.html";
/// The report as Markdown.
pub const REPORT_MD_FILE: &str = "report.md";

/// The fidelity block's CPU-time cell: the measured time is kept out of the report (which is
/// the same bytes on every run) and written beside it at export.
pub const CPU_TIME_SLOT: &str =
    "see timings.toml beside this report (measured, differs between runs)";

/// A CPU time for the fidelity block ("—" when unknown).
pub fn format_cpu_time(cpu_s: Option<f64>) -> String {
    cpu_s.map_or("—".into(), |s| {
        format!("{:.1} s ({:.2} h)", s, s / 3600.0)
    })
}

fn html_escape(s: &str) -> String {
    crate::figures::svg::escape(s)
}

/// Strip the XML declaration so the SVG can be inlined in HTML.
fn inline_svg(svg: &str) -> &str {
    match svg.strip_prefix("<?xml") {
        Some(rest) => rest.find('\n').map_or(svg, |k| &rest[k + 1..]),
        None => svg,
    }
}

/// The paper's main results, shown right after the headline and the fidelity block.
const MAIN_FIGURES: [u8; 4] = [2, 3, 4, 5];

/// The figures drawn at the end of `group`'s section: its own figures that are not main
/// results, each after the last group of `order` that claims it.
fn section_figures<'f>(
    order: &[Group],
    group: Group,
    figures: &'f [FigureOutput],
) -> Vec<&'f FigureOutput> {
    let later = |n: u8| {
        order
            .iter()
            .skip_while(|g| **g != group)
            .skip(1)
            .any(|g| g.paper_figures().contains(&n))
    };
    figures
        .iter()
        .filter(|f| {
            group.paper_figures().contains(&f.number)
                && !MAIN_FIGURES.contains(&f.number)
                && !later(f.number)
        })
        .collect()
}

/// The figures no section claims (the set-up and the force histograms), drawn last.
fn unsectioned_figures<'f>(order: &[Group], figures: &'f [FigureOutput]) -> Vec<&'f FigureOutput> {
    figures
        .iter()
        .filter(|f| {
            !MAIN_FIGURES.contains(&f.number)
                && !order.iter().any(|g| g.paper_figures().contains(&f.number))
        })
        .collect()
}

fn figure_html(h: &mut String, f: &FigureOutput) {
    let _ = writeln!(h, "<figure id=\"{}\">", f.stem);
    let _ = writeln!(h, "{}", inline_svg(&f.svg()));
    let _ = writeln!(
        h,
        "<figcaption><p><strong>What to look for.</strong> {}</p>",
        html_escape(&f.look_for)
    );
    for n in &f.notes {
        let _ = writeln!(
            h,
            "<p class=\"note\">{}</p>",
            html_escape(&crate::figures::svg::plain(n))
        );
    }
    let _ = writeln!(
        h,
        "<p class=\"note\">Full size: <a href=\"{0}.svg\">{0}.svg</a>; data behind it: <a href=\"{0}.csv\">{0}.csv</a></p></figcaption>\n</figure>",
        f.stem
    );
}

fn figure_md(m: &mut String, f: &FigureOutput) {
    let _ = writeln!(m, "#### {}\n", crate::figures::svg::plain(&f.figure.title));
    let _ = writeln!(m, "![{0}]({0}.svg)\n", f.stem);
    let _ = writeln!(m, "**What to look for.** {}\n", f.look_for);
    for n in &f.notes {
        let _ = writeln!(m, "- {}", crate::figures::svg::plain(n));
    }
    let _ = writeln!(m, "\nData: [{0}.csv]({0}.csv)\n", f.stem);
}

fn figure_link(figures: &[FigureOutput], number: u8) -> Option<String> {
    figures
        .iter()
        .find(|f| f.number == number)
        .map(|f| format!("<a href=\"#{}\">Figure {}</a>", f.stem, f.number))
}

fn headline_html(h: &mut String, inputs: &ReportInputs, paper: &PaperReference) {
    let rows = headline_rows(inputs.figures.fits, paper);
    let _ = writeln!(h, "<section id=\"headline\">");
    let _ = writeln!(
        h,
        "<h2>Does the paper's law hold? Its constants, paper vs ours</h2>"
    );
    let _ = writeln!(
        h,
        "<p class=\"verdict\">{}</p>",
        html_escape(&verdict_sentence(&rows))
    );
    let _ = writeln!(
        h,
        "<table class=\"headline\"><tr><th>constant</th><th>from</th><th>paper</th><th>ours ± se</th><th>d/σ</th><th>verdict</th></tr>"
    );
    for r in &rows {
        let k = r.constant;
        let (paper_v, ours, d) = headline_cells(r);
        let v = r.verdict().as_str();
        let _ = writeln!(
            h,
            "<tr><th>{}</th><td>{}</td><td>{paper_v}</td><td>{}</td><td>{d}</td><td class=\"{v}\">{v}</td></tr>",
            html_escape(k.symbol),
            html_escape(k.equation),
            html_escape(&ours),
        );
    }
    let _ = writeln!(h, "</table>");
    let _ = writeln!(
        h,
        "<p class=\"note\">Verdict rule: {}. The fidelity block below says what limits these numbers.</p>\n</section>",
        html_escape(TOLERANCE_RULE)
    );
}

fn headline_md(m: &mut String, inputs: &ReportInputs, paper: &PaperReference) {
    let rows = headline_rows(inputs.figures.fits, paper);
    let _ = writeln!(
        m,
        "## Does the paper's law hold? Its constants, paper vs ours\n\n**{}**\n",
        verdict_sentence(&rows)
    );
    let _ = writeln!(m, "| constant | from | paper | ours ± se | d/σ | verdict |");
    let _ = writeln!(m, "|---|---|---|---|---|---|");
    for r in &rows {
        let k = r.constant;
        let (paper_v, ours, d) = headline_cells(r);
        let _ = writeln!(
            m,
            "| {} | {} | {paper_v} | {ours} | {d} | {} |",
            k.symbol,
            k.equation,
            r.verdict().as_str()
        );
    }
    let _ = writeln!(m, "\nVerdict rule: {TOLERANCE_RULE}.\n");
}

/// The long status sentence of each fit of a group, each once with the labels sharing it.
fn fit_notes(members: &[&EquationFit]) -> Vec<(String, String)> {
    let mut out: Vec<(Vec<String>, String)> = Vec::new();
    for f in members {
        let (word, detail) = status_word(&f.status);
        if detail.is_empty() {
            continue;
        }
        let text = format!("{word}: {detail}");
        let label = label_or_all(&f.label);
        match out.iter_mut().find(|(_, t)| *t == text) {
            Some((labels, _)) => labels.push(label),
            None => out.push((vec![label], text)),
        }
    }
    out.into_iter()
        .map(|(labels, t)| (labels.join(", "), t))
        .collect()
}

fn index_html(inputs: &ReportInputs, figures: &[FigureOutput], paper: &PaperReference) -> String {
    let mut h = String::new();
    let campaign = html_escape(inputs.campaign);
    let _ = writeln!(
        h,
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\"/>"
    );
    let _ = writeln!(h, "<title>granrheo report: {campaign}</title>");
    let _ = writeln!(
        h,
        "<style>body{{font-family:sans-serif;max-width:1300px;margin:1em auto;padding:0 1em;color:#222}}\
table{{border-collapse:collapse;margin:0.5em 0 1.5em}}td,th{{border:1px solid #ccc;padding:3px 8px;text-align:left}}\
th{{background:#f3f3f3}}.agrees{{color:#060}}.tension{{color:#a60}}.disagrees{{color:#b00}}\
table.headline td.agrees{{background:#e6f4e6;font-weight:bold}}table.headline td.tension{{background:#fff3d6;font-weight:bold}}\
table.headline td.disagrees{{background:#fbe3e3;font-weight:bold}}.verdict{{font-size:115%}}\
figure{{margin:1em 0 2.5em}}figure svg{{width:100%;max-width:720px;height:auto;border:1px solid #eee}}\
details{{margin:0 0 1.5em}}summary{{cursor:pointer;color:#555}}\
.note{{color:#555;font-size:90%}}</style>\n</head>\n<body>"
    );
    let _ = writeln!(h, "<h1>granrheo report: {campaign}</h1>");
    let _ = writeln!(
        h,
        "<p>Reproduction of <em>friction-dependent rheology of dry granular systems</em>: every equation refitted, \
figures 1–10 redrawn from our own simulations. Our fits are solid lines, the paper's published curves dashed red.</p>"
    );
    headline_html(&mut h, inputs, paper);

    let _ = writeln!(h, "<h2>Fidelity</h2>\n<table>");
    for (k, v) in fidelity_rows(inputs.fidelity) {
        let _ = writeln!(
            h,
            "<tr><th>{}</th><td>{}</td></tr>",
            html_escape(k),
            html_escape(&v)
        );
    }
    let _ = writeln!(h, "</table>");
    for n in inputs.fidelity.notes.iter().chain(&caveats(inputs)) {
        let _ = writeln!(h, "<p class=\"note\">{}</p>", html_escape(n));
    }

    let _ = writeln!(h, "<h2>Main results (figures 2–5)</h2>");
    for f in figures.iter().filter(|f| MAIN_FIGURES.contains(&f.number)) {
        figure_html(&mut h, f);
    }

    let _ = writeln!(h, "<h2>Equation by equation</h2>");
    let order = group_order(inputs.figures.fits);
    for &group in &order {
        let _ = writeln!(
            h,
            "<h3>{} <small>[{}]</small></h3>",
            html_escape(group.title()),
            html_escape(group.name())
        );
        let members = inputs.figures.fits.in_group(group).collect::<Vec<_>>();
        if members.is_empty() {
            let _ = writeln!(
                h,
                "<p class=\"note\">Skipped: the fit stage produced no fit of this group.</p>"
            );
            continue;
        }
        let shown: Vec<String> = group
            .paper_figures()
            .iter()
            .filter(|n| MAIN_FIGURES.contains(n))
            .filter_map(|&n| figure_link(figures, n))
            .collect();
        if !shown.is_empty() {
            let _ = writeln!(
                h,
                "<p class=\"note\">Drawn in {} above.</p>",
                shown.join(", ")
            );
        }
        let _ = writeln!(
            h,
            "<table><tr><th>label</th><th>parameter</th><th>paper</th><th>ours ± se</th><th>d/σ</th><th>verdict</th><th>R²</th><th>χ²_red</th><th>n</th><th>status</th></tr>"
        );
        for fit in &members {
            let (word, _) = status_word(&fit.status);
            let comps = compare(fit, paper);
            if comps.is_empty() {
                let _ = writeln!(
                    h,
                    "<tr><td>{}</td><td colspan=\"8\">—</td><td>{word}</td></tr>",
                    html_escape(&fit.label),
                );
            }
            for c in comps {
                let _ = writeln!(
                    h,
                    "<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td class=\"{}\">{}</td><td>{}</td><td>{}</td><td>{}</td><td>{word}</td></tr>",
                    html_escape(&fit.label),
                    html_escape(&c.param),
                    opt_num(c.paper, 4),
                    value_se(c.value, c.se),
                    opt_num(c.diff_sigma, 2),
                    c.verdict.as_str(),
                    c.verdict.as_str(),
                    opt_num(Some(fit.r_squared), 4),
                    opt_num(Some(fit.reduced_chi2), 3),
                    fit.n_points,
                );
            }
        }
        let _ = writeln!(h, "</table>");
        let _ = writeln!(
            h,
            "<details><summary>Equations fitted and fit notes</summary>\n<ul class=\"note\">"
        );
        for (label, equation) in equations(&inputs.figures.fits.fits, group) {
            let _ = writeln!(
                h,
                "<li><code>{}</code>: {}</li>",
                html_escape(&label),
                html_escape(&equation)
            );
        }
        for (label, note) in fit_notes(&members) {
            let _ = writeln!(
                h,
                "<li><code>{}</code> — {}</li>",
                html_escape(&label),
                html_escape(&note)
            );
        }
        let _ = writeln!(h, "</ul></details>");
        for f in section_figures(&order, group, figures) {
            figure_html(&mut h, f);
        }
    }
    let others = unsectioned_figures(&order, figures);
    if !others.is_empty() {
        let _ = writeln!(h, "<h2>Setup and force distributions</h2>");
        for f in others {
            figure_html(&mut h, f);
        }
    }
    let _ = writeln!(h, "</body>\n</html>");
    h
}

fn report_md(inputs: &ReportInputs, figures: &[FigureOutput], paper: &PaperReference) -> String {
    let mut m = String::new();
    let _ = writeln!(m, "# granrheo report: {}\n", inputs.campaign);
    let _ = writeln!(
        m,
        "Our fits are solid lines, the paper's published curves dashed red.\n"
    );
    headline_md(&mut m, inputs, paper);
    let _ = writeln!(m, "## Fidelity\n\n| quantity | value |\n|---|---|");
    for (k, v) in fidelity_rows(inputs.fidelity) {
        let _ = writeln!(m, "| {k} | {v} |");
    }
    for n in inputs.fidelity.notes.iter().chain(&caveats(inputs)) {
        let _ = writeln!(m, "\n{n}");
    }
    let _ = writeln!(m, "\n## Main results (figures 2–5)\n");
    for f in figures.iter().filter(|f| MAIN_FIGURES.contains(&f.number)) {
        figure_md(&mut m, f);
    }
    let _ = writeln!(m, "## Equation by equation\n");
    let order = group_order(inputs.figures.fits);
    for &group in &order {
        let _ = writeln!(m, "### {} (`{group}`)\n", group.title());
        let members = inputs.figures.fits.in_group(group).collect::<Vec<_>>();
        if members.is_empty() {
            let _ = writeln!(m, "Skipped: the fit stage produced no fit of this group.\n");
            continue;
        }
        let _ = writeln!(
            m,
            "| label | parameter | paper | ours ± se | d/σ | verdict | R² | χ²_red | n | status |"
        );
        let _ = writeln!(m, "|---|---|---|---|---|---|---|---|---|---|");
        for fit in &members {
            let (word, _) = status_word(&fit.status);
            let comps = compare(fit, paper);
            if comps.is_empty() {
                let _ = writeln!(
                    m,
                    "| {} | — | — | — | — | — | — | — | {} | {word} |",
                    fit.label, fit.n_points
                );
            }
            for c in comps {
                let _ = writeln!(
                    m,
                    "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {word} |",
                    fit.label,
                    c.param,
                    opt_num(c.paper, 4),
                    value_se(c.value, c.se),
                    opt_num(c.diff_sigma, 2),
                    c.verdict.as_str(),
                    opt_num(Some(fit.r_squared), 4),
                    opt_num(Some(fit.reduced_chi2), 3),
                    fit.n_points
                );
            }
        }
        m.push('\n');
        for (label, equation) in equations(&inputs.figures.fits.fits, group) {
            let _ = writeln!(m, "- `{label}`: {equation}");
        }
        for (label, note) in fit_notes(&members) {
            let _ = writeln!(m, "- `{label}` — {note}");
        }
        m.push('\n');
        for f in section_figures(&order, group, figures) {
            figure_md(&mut m, f);
        }
    }
    let others = unsectioned_figures(&order, figures);
    if !others.is_empty() {
        let _ = writeln!(m, "## Setup and force distributions\n");
        for f in others {
            figure_md(&mut m, f);
        }
    }
    m
}

/// Write `bytes` to `dir/name` atomically (the cache's writer: temporary sibling, fsync,
/// rename, no leftover on failure).
fn write_atomic(dir: &Path, name: &str, bytes: &[u8]) -> std::io::Result<PathBuf> {
    let target = dir.join(name);
    crate::cache::store::write_atomic(&target, bytes).map_err(std::io::Error::other)?;
    Ok(target)
}

/// Write the report into `dir` (created if missing): fig01…fig10 SVG + CSV, index.html,
/// report.md, fits.toml. Returns the paths and the terminal table.
pub fn write_report(dir: &Path, inputs: &ReportInputs) -> std::io::Result<ReportSummary> {
    std::fs::create_dir_all(dir)?;
    let paper = PaperReference::embedded();
    let figures = paper_figures(&inputs.figures);
    let mut svgs = Vec::new();
    let mut csvs = Vec::new();
    for f in &figures {
        svgs.push(write_atomic(
            dir,
            &format!("{}.svg", f.stem),
            f.svg().as_bytes(),
        )?);
        csvs.push(write_atomic(
            dir,
            &format!("{}.csv", f.stem),
            f.csv().as_bytes(),
        )?);
    }
    let fits_toml_path = write_atomic(
        dir,
        "fits.toml",
        fits_toml(inputs.campaign, inputs.figures.fits, &paper).as_bytes(),
    )?;
    let report_md_path = write_atomic(
        dir,
        REPORT_MD_FILE,
        report_md(inputs, &figures, &paper).as_bytes(),
    )?;
    let index_path = write_atomic(
        dir,
        INDEX_FILE,
        index_html(inputs, &figures, &paper).as_bytes(),
    )?;
    Ok(ReportSummary {
        dir: dir.to_path_buf(),
        index_html: index_path,
        report_md: report_md_path,
        fits_toml: fits_toml_path,
        figures: svgs,
        figure_data: csvs,
        table: terminal_table(inputs.figures.fits, &paper),
    })
}

#[cfg(test)]
mod tests;
