//! Figures 1–10 of the paper, drawn from a campaign's observed rows and fits as deterministic SVG
//! (see [`svg`]), each with the data behind it as CSV.
//!
//! Conventions, as in the paper: one marker shape and colour per μ_p (assigned in ascending μ_p
//! order), error bars of one standard error from the observe stage, our fitted curves solid
//! (dotted when the fit did not converge), the paper's published curves dashed red where
//! paper.toml gives their constants. Cases the observe stage did not trust are drawn with open
//! markers. A panel whose data are missing is drawn with a "no data" note instead of failing.
//!
//! Fits are looked up in [`CampaignFits`] by [`Group`], by μ_p (a field of a per-μ_p fit) and,
//! for campaign-wide fits, by the sub-labels the fit stage writes (`best_M` or `paper_M`,
//! whichever matches the M on the axis; `printed`/`diverging`; `zc_theta_vs_M`, …). Curves are
//! drawn from each fit's own [`Model`](granrheo_analysis::fits::Model) ([`EquationFit::curve`]);
//! μ_s, φ_m and (μ_fl, β) come from [`CampaignFits`]' lookups, the fit stage's own rules.

mod contacts;
mod rheology;
mod setup;
pub mod svg;
mod temperature;

use granrheo_analysis::case::ObservedCase;
use granrheo_analysis::fits::{
    same_mu_p, CampaignFits, EquationFit, FitStatus, FrictionalNumberSource, Group,
};
use granrheo_analysis::paper::PaperValues;

use crate::reference::PaperReference;
use svg::{Dash, MarkerShape, MarkerStyle, Point, Scale, Series, SeriesStyle};

/// What the figures draw: the campaign's rows and fits and the per-case series. The report
/// embeds it; the figures know nothing of the report.
#[derive(Clone, Copy, Debug)]
pub struct FigureInputs<'a> {
    /// One steady-state row per case.
    pub rows: &'a [ObservedCase],
    /// Every fit of the campaign.
    pub fits: &'a CampaignFits,
    /// Contact-force histograms per case (Fig. 10); may be empty.
    pub histograms: &'a [CaseHistograms],
    /// Mean velocity profiles per case (Fig. 1a); may be empty.
    pub profiles: &'a [CaseProfile],
    /// A snapshot slice for the side view (Fig. 1a).
    pub side_view: Option<&'a SideView>,
    /// τ(t) of one case (Fig. 1b).
    pub tau_series: Option<&'a ShearStressSeries>,
}

/// A probability density over bins: bin centres and densities (∫ density dx = 1).
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Pdf {
    /// Bin centres (dimensionless: force over its mean, or over ⟨m_p⟩g).
    pub centres: Vec<f64>,
    /// Probability density at each centre.
    pub densities: Vec<f64>,
}

/// Contact-force histograms of one case (the paper's Fig. 10).
#[derive(Clone, Debug, PartialEq, Default)]
pub struct CaseHistograms {
    /// Case identifier.
    pub case_id: String,
    /// Inter-particle friction μ_p.
    pub mu_p: f64,
    /// Imposed normal stress, Pa.
    pub sigma_n_pa: f64,
    /// Nominal shear rate, 1/s.
    pub shear_rate_per_s: f64,
    /// P(|f|/⟨|f|⟩).
    pub total_by_mean: Pdf,
    /// P(f_n/⟨f_n⟩).
    pub normal_by_mean: Pdf,
    /// P(|f_t|/⟨|f_t|⟩).
    pub tangential_by_mean: Pdf,
    /// P(|f|/⟨m_p⟩g).
    pub total_by_weight: Pdf,
    /// P(f_n/⟨m_p⟩g).
    pub normal_by_weight: Pdf,
    /// P(|f_t|/⟨m_p⟩g).
    pub tangential_by_weight: Pdf,
}

/// The mean streamwise velocity profile ū_x(z) of one case.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct CaseProfile {
    /// Case identifier.
    pub case_id: String,
    /// Inter-particle friction μ_p.
    pub mu_p: f64,
    /// Wall speed U_w, m/s (the walls move at ±U_w/2).
    pub wall_speed_m_s: f64,
    /// Bin centres measured from the bottom wall's reference plane, m.
    pub z_m: Vec<f64>,
    /// ū_x in each bin, m/s.
    pub u_x_m_s: Vec<f64>,
}

/// One sphere of a side view (projection on the x–z plane).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SideViewSphere {
    /// x, m.
    pub x_m: f64,
    /// z, m.
    pub z_m: f64,
    /// Radius, m.
    pub radius_m: f64,
    /// Streamwise velocity, m/s.
    pub velocity_x_m_s: f64,
    /// Glued wall sphere (drawn grey).
    pub wall: bool,
}

/// A snapshot slice for Fig. 1(a).
#[derive(Clone, Debug, PartialEq, Default)]
pub struct SideView {
    /// Case identifier.
    pub case_id: String,
    /// Inter-particle friction μ_p.
    pub mu_p: f64,
    /// Wall speed U_w, m/s (colour scale spans ±U_w/2).
    pub wall_speed_m_s: f64,
    /// Periodic length in x, m.
    pub lx_m: f64,
    /// Spheres of the slice.
    pub spheres: Vec<SideViewSphere>,
}

/// τ(t) of one case for Fig. 1(b).
#[derive(Clone, Debug, PartialEq, Default)]
pub struct ShearStressSeries {
    /// Case identifier.
    pub case_id: String,
    /// Inter-particle friction μ_p.
    pub mu_p: f64,
    /// Nominal shear rate, 1/s.
    pub shear_rate_per_s: f64,
    /// Sample times, s.
    pub time_s: Vec<f64>,
    /// Wall shear stress at each sample, Pa.
    pub tau_pa: Vec<f64>,
    /// Time at which the steady state starts, s (drawn as a guide), if known.
    pub onset_time_s: Option<f64>,
}

/// One rendered paper figure.
#[derive(Clone, Debug, PartialEq)]
pub struct FigureOutput {
    /// Figure number in the paper (1–10).
    pub number: u8,
    /// File stem, e.g. `fig02_mu_phi_of_I`.
    pub stem: String,
    /// The figure (panels, series).
    pub figure: svg::Figure,
    /// What to look for, from the paper's text.
    pub look_for: String,
    /// Caption notes on how this figure was made from our data.
    pub notes: Vec<String>,
}

impl FigureOutput {
    /// The SVG document.
    pub fn svg(&self) -> String {
        svg::render(&self.figure)
    }

    /// The data behind the figure: one row per drawn point (markers, curves, circles).
    pub fn csv(&self) -> String {
        let mut out = String::from("panel,x_label,y_label,series,kind,x,y,x_se,y_se\n");
        let opt = |v: Option<f64>| v.map(|v| format!("{v}")).unwrap_or_default();
        for panel in self.all_panels() {
            let (xl, yl) = (
                csv_field(&svg::plain(&panel.x.label)),
                csv_field(&svg::plain(&panel.y.label)),
            );
            let tag = csv_field(&panel.tag);
            for s in &panel.series {
                let kind = match s.style {
                    SeriesStyle::Markers(_) => "points",
                    SeriesStyle::Line { .. } => "curve",
                };
                let name = csv_field(&svg::plain(&s.label));
                for p in &s.points {
                    if !(p.x.is_finite() && p.y.is_finite()) {
                        continue;
                    }
                    out.push_str(&format!(
                        "{tag},{xl},{yl},{name},{kind},{},{},{},{}\n",
                        p.x,
                        p.y,
                        opt(p.x_se),
                        opt(p.y_se)
                    ));
                }
            }
            for c in &panel.circles {
                out.push_str(&format!(
                    "{tag},{xl},{yl},sphere (radius as x_se),circle,{},{},{},\n",
                    c.x, c.y, c.r
                ));
            }
        }
        out
    }

    fn all_panels(&self) -> Vec<&svg::Panel> {
        let mut panels = Vec::new();
        for p in &self.figure.panels {
            panels.push(p);
            if let Some(inset) = &p.inset {
                panels.push(inset);
            }
        }
        panels
    }
}

fn csv_field(text: &str) -> String {
    if text.contains([',', '"', '\n']) {
        format!("\"{}\"", text.replace('"', "\"\""))
    } else {
        text.to_string()
    }
}

/// Marker colours (Tableau 10), in μ_p order.
const COLOURS: [&str; 10] = [
    "#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f",
    "#bcbd22", "#17becf",
];
/// Marker shapes, in μ_p order.
const SHAPES: [MarkerShape; 10] = [
    MarkerShape::Circle,
    MarkerShape::Square,
    MarkerShape::TriangleUp,
    MarkerShape::Diamond,
    MarkerShape::TriangleDown,
    MarkerShape::Pentagon,
    MarkerShape::Star,
    MarkerShape::Hexagon,
    MarkerShape::Cross,
    MarkerShape::Plus,
];
/// Colour of the paper's curves (the paper draws them red dashed).
pub(crate) const PAPER_COLOUR: &str = "#d00000";
/// Colour of our campaign-wide fitted curves.
pub(crate) const OURS_COLOUR: &str = "#000000";

/// A number for labels: `10^{k}` for powers of ten, a short decimal between 1e-3 and 1e4,
/// `m×10^{k}` otherwise.
pub fn sci_label(v: f64) -> String {
    if v == 0.0 {
        return "0".to_string();
    }
    if !v.is_finite() {
        return "n/a".to_string();
    }
    let k = v.abs().log10().floor() as i32;
    let m = v / 10f64.powi(k);
    let sign = if v < 0.0 { "\u{2212}" } else { "" };
    if (m.abs() - 1.0).abs() < 1e-9 && !(-3..=3).contains(&k) {
        return format!("{sign}10^{{{}}}", k.to_string().replace('-', "\u{2212}"));
    }
    if (1e-3..1e4).contains(&v.abs()) {
        let s = format!("{:.4}", v.abs());
        let s = s.trim_end_matches('0').trim_end_matches('.');
        return format!("{sign}{s}");
    }
    let ms = format!("{:.2}", m.abs());
    let ms = ms.trim_end_matches('0').trim_end_matches('.');
    format!(
        "{sign}{ms}×10^{{{}}}",
        k.to_string().replace('-', "\u{2212}")
    )
}

/// The cases of one μ_p and what the per-μ_p fits say about them.
pub(crate) struct MuPGroup<'a> {
    /// μ_p.
    pub mu_p: f64,
    /// Marker style of this μ_p.
    pub style: MarkerStyle,
    /// Legend label.
    pub label: String,
    /// The cases.
    pub rows: Vec<&'a ObservedCase>,
    /// μ_s ± se from this μ_p's Eq. 1 fit.
    pub mu_s: Option<(f64, f64)>,
    /// φ_m ± se from this μ_p's φ_s(I) fit.
    pub phi_m: Option<(f64, f64)>,
}

/// Everything the figure functions share.
pub(crate) struct Context<'a> {
    pub inputs: &'a FigureInputs<'a>,
    pub paper: PaperReference,
    pub groups: Vec<MuPGroup<'a>>,
    /// (μ_fl, β) used for M, and where they came from.
    pub m_params: (f64, f64, FrictionalNumberSource),
}

/// True when a fit produced parameters worth drawing.
pub(crate) fn drawable_fit(fit: &EquationFit) -> bool {
    matches!(
        fit.status,
        FitStatus::Converged(_) | FitStatus::NotConverged(_)
    ) && fit.params.iter().all(|p| p.value.is_finite())
}

/// Solid for a converged fit, dotted for one that stopped without converging.
pub(crate) fn fit_dash(fit: &EquationFit) -> Dash {
    if matches!(fit.status, FitStatus::Converged(_)) {
        Dash::Solid
    } else {
        Dash::Dotted
    }
}

/// A parameter's value by any of the given names (case-insensitive).
pub(crate) fn param(fit: &EquationFit, names: &[&str]) -> Option<f64> {
    names.iter().find_map(|n| {
        fit.params
            .iter()
            .find(|p| p.name.eq_ignore_ascii_case(n))
            .map(|p| p.value)
    })
}

/// A parameter's (value, se) by any of the given names.
pub(crate) fn param_se(fit: &EquationFit, names: &[&str]) -> Option<(f64, f64)> {
    names.iter().find_map(|n| {
        fit.params
            .iter()
            .find(|p| p.name.eq_ignore_ascii_case(n))
            .map(|p| (p.value, p.se))
    })
}

impl<'a> Context<'a> {
    pub fn new(inputs: &'a FigureInputs<'a>) -> Self {
        let paper = PaperReference::embedded();
        let mut mu_ps: Vec<f64> = inputs
            .rows
            .iter()
            .map(|r| r.mu_p)
            .filter(|m| m.is_finite())
            .collect();
        mu_ps.sort_by(f64::total_cmp);
        mu_ps.dedup_by(|a, b| same_mu_p(*a, *b));
        let mut ctx = Self {
            inputs,
            paper,
            groups: Vec::new(),
            m_params: inputs.fits.frictional_number_used(&PaperValues::default()),
        };
        let groups = mu_ps
            .iter()
            .enumerate()
            .map(|(k, &mu_p)| {
                let rows: Vec<&ObservedCase> = inputs
                    .rows
                    .iter()
                    .filter(|r| same_mu_p(r.mu_p, mu_p))
                    .collect();
                let mu_s = ctx.mu_s_fit(mu_p).and_then(|f| param_se(f, &["mu_s"]));
                let phi_m = ctx.phi_m_fit(mu_p).and_then(|f| param_se(f, &["phi_m"]));
                MuPGroup {
                    mu_p,
                    style: MarkerStyle {
                        shape: SHAPES[k % SHAPES.len()],
                        colour: COLOURS[k % COLOURS.len()],
                        filled: true,
                    },
                    label: format!("μ_{{p}} = {}", sci_label(mu_p)),
                    rows,
                    mu_s,
                    phi_m,
                }
            })
            .collect();
        ctx.groups = groups;
        ctx
    }

    pub fn fits(&self) -> &'a CampaignFits {
        self.inputs.fits
    }

    /// The drawable fits of a group, in their stored order.
    pub fn group_fits(&self, group: Group) -> Vec<&'a EquationFit> {
        self.fits()
            .in_group(group)
            .filter(|f| drawable_fit(f))
            .collect()
    }

    /// The drawable per-μ_p fit of a group for this μ_p.
    pub fn per_mu_p_fit(&self, group: Group, mu_p: f64) -> Option<&'a EquationFit> {
        self.fits().per_mu_p(group, mu_p).find(|f| drawable_fit(f))
    }

    /// The Eq. 1 fit whose μ_s the fit stage passes downstream for this μ_p.
    pub fn mu_s_fit(&self, mu_p: f64) -> Option<&'a EquationFit> {
        self.fits().mu_s_fit(mu_p)
    }

    /// The φ_s(I) fit whose φ_m the fit stage passes downstream for this μ_p.
    pub fn phi_m_fit(&self, mu_p: f64) -> Option<&'a EquationFit> {
        self.fits().phi_m_fit(mu_p)
    }

    /// The drawable fit of a group with exactly this label.
    pub fn fit_labelled(&self, group: Group, label: &str) -> Option<&'a EquationFit> {
        self.group_fits(group)
            .into_iter()
            .find(|f| f.label == label)
    }

    /// True when M uses our fitted β (fits labelled `best_M` then match the axis), false when it
    /// uses the paper's (fits labelled `paper_M`).
    pub fn m_is_ours(&self) -> bool {
        self.m_params.2 == FrictionalNumberSource::Ours
    }

    /// M = I/√(μ_fl + βμ_p) with the context's (μ_fl, β), and its se from I's.
    pub fn frictional_number(&self, row: &ObservedCase) -> (f64, f64) {
        let g = self.m_params.0 + self.m_params.1 * row.mu_p;
        let s = if g > 0.0 { g.sqrt() } else { f64::NAN };
        (row.inertial_number.mean / s, row.inertial_number.se / s)
    }

    /// Note stating which (μ_fl, β) define M.
    pub fn m_note(&self) -> String {
        format!(
            "M = I/√(μ_{{fl}} + βμ_{{p}}) with μ_{{fl}} = {:.4}, β = {:.4} ({})",
            self.m_params.0,
            self.m_params.1,
            match self.m_params.2 {
                FrictionalNumberSource::Ours => "our best-collapse fit",
                FrictionalNumberSource::Paper =>
                    "the paper's values (our best-collapse fit unavailable)",
            }
        )
    }

    /// Marker series of one μ_p group: trusted cases (labelled) and untrusted ones (open markers).
    pub fn markers(
        &self,
        g: &MuPGroup,
        point: impl Fn(&ObservedCase) -> Option<Point>,
    ) -> Vec<Series> {
        let mut trusted = Vec::new();
        let mut untrusted = Vec::new();
        for row in &g.rows {
            if let Some(p) = point(row) {
                if row.trusted {
                    trusted.push(p);
                } else {
                    untrusted.push(p);
                }
            }
        }
        let mut out = vec![Series {
            label: g.label.clone(),
            style: SeriesStyle::Markers(g.style),
            points: trusted,
        }];
        if !untrusted.is_empty() {
            let open = MarkerStyle {
                filled: false,
                ..g.style
            };
            out.push(Series {
                label: String::new(),
                style: SeriesStyle::Markers(open),
                points: untrusted,
            });
        }
        out
    }

    /// Marker series of every μ_p group.
    pub fn all_markers(
        &self,
        point: impl Fn(&MuPGroup, &ObservedCase) -> Option<Point>,
    ) -> Vec<Series> {
        self.groups
            .iter()
            .flat_map(|g| self.markers(g, |r| point(g, r)))
            .collect()
    }

    /// Say why a panel that needs μ_s (Eq. 1 fits) or φ_m (φ_s(I) fits) is empty.
    pub fn explain_empty(&self, panel: &mut svg::Panel, needs_mu_s: bool, needs_phi_m: bool) {
        let has_points = panel
            .series
            .iter()
            .any(|s| s.is_markers() && !s.points.is_empty());
        if has_points || self.inputs.rows.is_empty() {
            return;
        }
        if needs_mu_s && self.groups.iter().all(|g| g.mu_s.is_none()) {
            panel
                .notes
                .push("no data: no μ_{s} (every Eq. (1) fit was skipped or failed)".into());
        }
        if needs_phi_m && self.groups.iter().all(|g| g.phi_m.is_none()) {
            panel
                .notes
                .push("no data: no φ_{m} (every φ_{s}(I) fit was skipped or failed)".into());
        }
    }

    /// The marker style of this μ_p's group; a dark filled circle for a μ_p of no group.
    pub fn style_of(&self, mu_p: f64) -> MarkerStyle {
        self.groups
            .iter()
            .find(|g| same_mu_p(g.mu_p, mu_p))
            .map(|g| g.style)
            .unwrap_or(MarkerStyle {
                shape: MarkerShape::Circle,
                colour: "#333333",
                filled: true,
            })
    }

    /// True when some case was not trusted (for the open-marker note).
    pub fn any_untrusted(&self) -> bool {
        self.inputs.rows.iter().any(|r| !r.trusted)
    }
}

/// One case per μ_p, ordered by μ_p: of the cases sharing a μ_p (to 1e-9 relative), the one of
/// least `distance` from a reference loading (a non-finite distance counts as infinitely far),
/// ties to the smaller case id. `id` gives a case's (μ_p, case id).
pub(crate) fn nearest_case_per_mu_p<T>(
    cases: &[T],
    id: impl Fn(&T) -> (f64, &str),
    distance: impl Fn(&T) -> f64,
) -> Vec<&T> {
    let far = |c: &T| {
        let d = distance(c);
        if d.is_finite() {
            d
        } else {
            f64::INFINITY
        }
    };
    let mut out: Vec<&T> = cases.iter().collect();
    out.sort_by(|a, b| {
        let ((mu_a, id_a), (mu_b, id_b)) = (id(a), id(b));
        mu_a.total_cmp(&mu_b)
            .then_with(|| far(a).total_cmp(&far(b)))
            .then_with(|| id_a.cmp(id_b))
    });
    out.dedup_by(|later, first| {
        let (mu_l, mu_f) = (id(later).0, id(first).0);
        same_mu_p(mu_l, mu_f)
    });
    out
}

/// Points of `f` sampled on [lo, hi], evenly in the axis's scale.
pub(crate) fn curve(
    lo: f64,
    hi: f64,
    scale: Scale,
    n: usize,
    f: impl Fn(f64) -> f64,
) -> Vec<Point> {
    if !(lo.is_finite() && hi.is_finite() && hi > lo) || (scale == Scale::Log10 && lo <= 0.0) {
        return Vec::new();
    }
    (0..n)
        .map(|k| {
            let t = k as f64 / (n - 1).max(1) as f64;
            let x = match scale {
                Scale::Linear => lo + t * (hi - lo),
                Scale::Log10 => 10f64.powf(lo.log10() + t * (hi.log10() - lo.log10())),
            };
            Point::new(x, f(x))
        })
        .collect()
}

/// The finite (and, for log axes, positive) extent of values, widened by a factor (log) or a
/// fraction of the span (linear).
pub(crate) fn extent(values: impl IntoIterator<Item = f64>, scale: Scale) -> Option<(f64, f64)> {
    let mut lo = f64::INFINITY;
    let mut hi = f64::NEG_INFINITY;
    for v in values {
        if v.is_finite() && (scale == Scale::Linear || v > 0.0) {
            lo = lo.min(v);
            hi = hi.max(v);
        }
    }
    if !lo.is_finite() {
        return None;
    }
    Some(match scale {
        Scale::Log10 => (lo / 1.3, hi * 1.3),
        Scale::Linear => {
            let pad = 0.03 * (hi - lo).max(1e-12);
            (lo - pad, hi + pad)
        }
    })
}

/// A line series.
pub(crate) fn line(label: &str, colour: &'static str, dash: Dash, points: Vec<Point>) -> Series {
    Series {
        label: label.to_string(),
        style: SeriesStyle::Line {
            colour,
            dash,
            width: 1.6,
        },
        points,
    }
}

/// A legend-only entry for a line style (no points).
pub(crate) fn legend_line(label: &str, colour: &'static str, dash: Dash) -> Series {
    line(label, colour, dash, Vec::new())
}

/// How many finite values a log axis cannot show.
pub(crate) fn count_non_positive(values: impl IntoIterator<Item = f64>) -> usize {
    values
        .into_iter()
        .filter(|v| v.is_finite() && *v <= 0.0)
        .count()
}

/// Quadrature sum of two standard errors (NaN parts count as zero; all-NaN stays NaN).
pub(crate) fn se_sum(a: f64, b: f64) -> f64 {
    match (a.is_finite(), b.is_finite()) {
        (true, true) => (a * a + b * b).sqrt(),
        (true, false) => a,
        (false, true) => b,
        (false, false) => f64::NAN,
    }
}

/// Every paper figure, in order.
pub fn paper_figures(inputs: &FigureInputs) -> Vec<FigureOutput> {
    let ctx = Context::new(inputs);
    vec![
        setup::figure_1(&ctx),
        rheology::figure_2(&ctx),
        rheology::figure_3(&ctx),
        rheology::figure_4(&ctx),
        rheology::figure_5(&ctx),
        rheology::figure_6(&ctx),
        temperature::figure_7(&ctx),
        temperature::figure_8(&ctx),
        contacts::figure_9(&ctx),
        contacts::figure_10(&ctx),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sci_labels_are_short_and_exact_for_powers_of_ten() {
        assert_eq!(sci_label(1e-5), "10^{\u{2212}5}");
        assert_eq!(sci_label(0.4), "0.4");
        assert_eq!(sci_label(0.1), "0.1");
        assert_eq!(sci_label(1e-3), "0.001");
        assert_eq!(sci_label(2.5e-4), "2.5×10^{\u{2212}4}");
        assert_eq!(sci_label(0.0), "0");
    }

    #[test]
    fn csv_fields_with_commas_are_quoted() {
        assert_eq!(csv_field("a,b"), "\"a,b\"");
        assert_eq!(csv_field("plain"), "plain");
    }
}
