//! A small deterministic SVG plotting layer: axes (linear or log10) with tick generation,
//! marker series with error bars, line series (solid, dashed, dotted), vertical guide lines,
//! legends, notes, insets, and data-space circles (for the side view of a snapshot).
//!
//! Output is plain text built with fixed-decimal formatting, so identical input gives
//! byte-identical SVG. No fonts are embedded; text uses a generic sans-serif family.
//! Labels accept a tiny markup: `_{…}` for a subscript and `^{…}` for a superscript.

use std::fmt::Write as _;

/// Axis scale.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Scale {
    /// Linear.
    Linear,
    /// Base-10 logarithmic (non-positive values are not drawn).
    Log10,
}

/// One axis of a panel.
#[derive(Clone, Debug, PartialEq)]
pub struct Axis {
    /// Label (markup: `_{sub}`, `^{sup}`).
    pub label: String,
    /// Scale.
    pub scale: Scale,
    /// Fixed range; `None` fits the data (with error bars) plus a small margin.
    pub range: Option<(f64, f64)>,
}

impl Axis {
    /// A linear axis fitted to the data.
    pub fn linear(label: &str) -> Self {
        Self {
            label: label.to_string(),
            scale: Scale::Linear,
            range: None,
        }
    }

    /// A log10 axis fitted to the data.
    pub fn log(label: &str) -> Self {
        Self {
            label: label.to_string(),
            scale: Scale::Log10,
            range: None,
        }
    }

    /// The same axis with a fixed range.
    pub fn with_range(mut self, lo: f64, hi: f64) -> Self {
        self.range = Some((lo, hi));
        self
    }
}

/// A tick on an axis.
#[derive(Clone, Debug, PartialEq)]
pub struct Tick {
    /// Data value.
    pub value: f64,
    /// Label (markup allowed); empty for an unlabelled minor tick.
    pub label: String,
    /// Major (long, labelled) or minor.
    pub major: bool,
}

/// Marker shapes (one per μ_p in the paper's figures).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MarkerShape {
    /// Circle.
    Circle,
    /// Square.
    Square,
    /// Triangle pointing up.
    TriangleUp,
    /// Triangle pointing down.
    TriangleDown,
    /// Diamond.
    Diamond,
    /// Pentagon.
    Pentagon,
    /// Hexagon.
    Hexagon,
    /// Plus sign.
    Plus,
    /// Cross.
    Cross,
    /// Five-pointed star.
    Star,
}

/// How a marker is drawn.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MarkerStyle {
    /// Shape.
    pub shape: MarkerShape,
    /// Stroke (and fill, when filled) colour, an SVG colour string.
    pub colour: &'static str,
    /// Filled or open.
    pub filled: bool,
}

/// Line dash pattern.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Dash {
    /// Solid (our fits).
    Solid,
    /// Dashed (the paper's published curves).
    Dashed,
    /// Dotted (guides, non-converged fits).
    Dotted,
}

/// A data point with optional standard errors.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Point {
    /// x value.
    pub x: f64,
    /// y value.
    pub y: f64,
    /// Standard error in x (error bar half-length), if any.
    pub x_se: Option<f64>,
    /// Standard error in y, if any.
    pub y_se: Option<f64>,
}

impl Point {
    /// A point without error bars.
    pub fn new(x: f64, y: f64) -> Self {
        Self {
            x,
            y,
            x_se: None,
            y_se: None,
        }
    }

    /// A point with a y error bar (non-finite or non-positive se is dropped).
    pub fn with_y_se(x: f64, y: f64, y_se: f64) -> Self {
        Self {
            x,
            y,
            x_se: None,
            y_se: positive(y_se),
        }
    }

    /// A point with x and y error bars.
    pub fn with_se(x: f64, y: f64, x_se: f64, y_se: f64) -> Self {
        Self {
            x,
            y,
            x_se: positive(x_se),
            y_se: positive(y_se),
        }
    }
}

fn positive(v: f64) -> Option<f64> {
    (v.is_finite() && v > 0.0).then_some(v)
}

/// How a series is drawn.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SeriesStyle {
    /// Markers with error bars.
    Markers(MarkerStyle),
    /// A polyline.
    Line {
        /// Colour.
        colour: &'static str,
        /// Dash pattern.
        dash: Dash,
        /// Stroke width, px.
        width: f64,
    },
}

/// A named series of points.
#[derive(Clone, Debug, PartialEq)]
pub struct Series {
    /// Legend label (markup allowed); empty hides it from the legend.
    pub label: String,
    /// Style.
    pub style: SeriesStyle,
    /// Points, drawn in order (lines are broken at points that cannot be drawn).
    pub points: Vec<Point>,
}

impl Series {
    /// True for marker series.
    pub fn is_markers(&self) -> bool {
        matches!(self.style, SeriesStyle::Markers(_))
    }
}

/// A filled circle in data coordinates (radius in x-axis data units; linear axes only).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DataCircle {
    /// Centre x.
    pub x: f64,
    /// Centre y.
    pub y: f64,
    /// Radius in x data units.
    pub r: f64,
    /// Fill colour, `#rrggbb`.
    pub fill: [u8; 3],
}

/// Where the legend goes inside the plot area.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LegendPos {
    /// Upper left.
    UpperLeft,
    /// Upper right.
    UpperRight,
    /// Lower left.
    LowerLeft,
    /// Lower right.
    LowerRight,
    /// No legend.
    Hidden,
}

/// A guide line at a fixed x (or y) value.
#[derive(Clone, Debug, PartialEq)]
pub struct Guide {
    /// Data value.
    pub value: f64,
    /// True: vertical line at x = value; false: horizontal line at y = value.
    pub vertical: bool,
    /// Short label drawn beside the line.
    pub label: String,
}

/// One panel: axes, series, and decorations.
#[derive(Clone, Debug, PartialEq)]
pub struct Panel {
    /// Panel tag, e.g. `(a)`.
    pub tag: String,
    /// Short title beside the tag.
    pub title: String,
    /// Horizontal axis.
    pub x: Axis,
    /// Vertical axis.
    pub y: Axis,
    /// Series, drawn in order (lines first is the caller's choice).
    pub series: Vec<Series>,
    /// Circles in data space (side views).
    pub circles: Vec<DataCircle>,
    /// Guide lines.
    pub guides: Vec<Guide>,
    /// Notes printed at the bottom of the plot area (e.g. "no data: …").
    pub notes: Vec<String>,
    /// Legend position.
    pub legend: LegendPos,
    /// Optional inset panel drawn in a corner of the plot area.
    pub inset: Option<Box<Panel>>,
}

impl Panel {
    /// An empty panel with axes.
    pub fn new(tag: &str, title: &str, x: Axis, y: Axis) -> Self {
        Self {
            tag: tag.to_string(),
            title: title.to_string(),
            x,
            y,
            series: Vec::new(),
            circles: Vec::new(),
            guides: Vec::new(),
            notes: Vec::new(),
            legend: LegendPos::UpperLeft,
            inset: None,
        }
    }

    /// True when nothing drawable is in the panel.
    pub fn is_empty(&self) -> bool {
        self.circles.is_empty()
            && self.series.iter().all(|s| {
                s.points
                    .iter()
                    .all(|p| !drawable(p.x, self.x.scale) || !drawable(p.y, self.y.scale))
            })
    }
}

/// A figure: panels on a grid.
#[derive(Clone, Debug, PartialEq)]
pub struct Figure {
    /// Identifier used to make SVG ids unique when several figures share one HTML page.
    pub id: String,
    /// Title printed at the top.
    pub title: String,
    /// Panels in reading order.
    pub panels: Vec<Panel>,
    /// Panels per row.
    pub columns: usize,
}

/// Panel size in px.
const PANEL_W: f64 = 400.0;
const PANEL_H: f64 = 310.0;
const MARGIN_L: f64 = 66.0;
const MARGIN_R: f64 = 14.0;
const MARGIN_T: f64 = 28.0;
const MARGIN_B: f64 = 48.0;
const TITLE_H: f64 = 30.0;
/// Width of a (non-inset) panel's plot area, px.
pub const PLOT_W: f64 = PANEL_W - MARGIN_L - MARGIN_R;
/// Height of a (non-inset) panel's plot area, px.
pub const PLOT_H: f64 = PANEL_H - MARGIN_T - MARGIN_B;
const FONT: &str = "DejaVu Sans, Helvetica, Arial, sans-serif";

fn drawable(v: f64, scale: Scale) -> bool {
    v.is_finite() && (scale == Scale::Linear || v > 0.0)
}

/// Fixed-decimal coordinate formatting (two decimals; `-0.00` printed as `0.00`).
pub fn px(v: f64) -> String {
    let s = format!("{v:.2}");
    if s == "-0.00" {
        "0.00".to_string()
    } else {
        s
    }
}

/// Escape text for SVG/XML.
pub fn escape(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            _ => out.push(c),
        }
    }
    out
}

/// Render label markup (`_{…}`, `^{…}`) into escaped SVG text content with tspans, for text of
/// `font_px` pixels (sub- and superscripts are 75 % of it; offsets in px, which every renderer
/// reads the same way).
pub fn markup(text: &str, font_px: f64) -> String {
    // Segments of (text, baseline shift in px (positive = down), small font).
    let mut segments: Vec<(String, f64, bool)> = vec![(String::new(), 0.0, false)];
    let chars: Vec<char> = text.chars().collect();
    let mut i = 0;
    while i < chars.len() {
        let c = chars[i];
        if (c == '_' || c == '^') && chars.get(i + 1) == Some(&'{') {
            let close = chars[i + 2..]
                .iter()
                .position(|&d| d == '}')
                .map(|p| p + i + 2);
            let end = close.unwrap_or(chars.len());
            let inner: String = chars[i + 2..end].iter().collect();
            let shift = if c == '_' {
                0.25 * font_px
            } else {
                -0.4 * font_px
            };
            segments.push((inner, shift, true));
            segments.push((String::new(), 0.0, false));
            i = end + 1;
        } else {
            if let Some(last) = segments.last_mut() {
                last.0.push(c);
            }
            i += 1;
        }
    }
    let mut out = String::new();
    let mut offset = 0.0_f64;
    for (run, target, small) in segments {
        if run.is_empty() {
            continue;
        }
        let dy = target - offset;
        let size = if small {
            format!(" font-size=\"{}\"", px(0.75 * font_px))
        } else {
            String::new()
        };
        if dy == 0.0 && !small {
            out.push_str(&escape(&run));
        } else {
            let _ = write!(
                out,
                "<tspan dy=\"{}\"{size}>{}</tspan>",
                px(dy),
                escape(&run)
            );
        }
        offset = target;
    }
    out
}

/// Plain-text form of label markup (for CSV headers and alt text).
pub fn plain(text: &str) -> String {
    text.replace("_{", "_").replace("^{", "^").replace('}', "")
}

/// Data range of an axis: the fixed range, or the finite (positive, for log) values padded.
pub fn axis_range(axis: &Axis, values: &[f64]) -> (f64, f64) {
    if let Some((lo, hi)) = axis.range {
        if lo < hi && drawable(lo, axis.scale) && drawable(hi, axis.scale) {
            return (lo, hi);
        }
    }
    let mut lo = f64::INFINITY;
    let mut hi = f64::NEG_INFINITY;
    for &v in values {
        if drawable(v, axis.scale) {
            lo = lo.min(v);
            hi = hi.max(v);
        }
    }
    match axis.scale {
        Scale::Linear => {
            if !lo.is_finite() {
                return (0.0, 1.0);
            }
            if lo == hi {
                let half = if lo == 0.0 { 1.0 } else { 0.1 * lo.abs() };
                return (lo - half, hi + half);
            }
            let pad = 0.06 * (hi - lo);
            (lo - pad, hi + pad)
        }
        Scale::Log10 => {
            if !lo.is_finite() {
                return (1e-3, 1.0);
            }
            let (a, b) = (lo.log10(), hi.log10());
            if a == b {
                return (lo / 2.0, hi * 2.0);
            }
            let pad = 0.06 * (b - a);
            (10f64.powf(a - pad), 10f64.powf(b + pad))
        }
    }
}

/// Linear ticks at 1, 2 or 5 × 10^k spacing, about `target` of them, labelled with just
/// enough decimals for the step.
pub fn linear_ticks(lo: f64, hi: f64, target: usize) -> Vec<Tick> {
    if !(lo.is_finite() && hi.is_finite() && hi > lo) {
        return Vec::new();
    }
    let raw = (hi - lo) / target.max(1) as f64;
    let base = 10f64.powf(raw.log10().floor());
    let count = |step: f64| {
        ((hi / step + 1e-9).floor() - (lo / step - 1e-9).ceil() + 1.0).max(0.0) as usize
    };
    // The 1-2-5 step whose tick count is closest to the target (ties: more ticks).
    let mut step = base;
    for m in [0.5, 1.0, 2.0, 5.0, 10.0] {
        let candidate = m * base;
        let d_new = count(candidate).abs_diff(target);
        let d_old = count(step).abs_diff(target);
        if d_new < d_old {
            step = candidate;
        }
    }
    let decimals = if step >= 1.0 {
        0
    } else {
        (-step.log10().floor()) as usize
    };
    let first = (lo / step - 1e-9).ceil() as i64;
    let last = (hi / step + 1e-9).floor() as i64;
    (first..=last)
        .map(|k| {
            let value = k as f64 * step;
            let mut label = format!("{value:.decimals$}");
            if label.starts_with('-') && label.trim_start_matches(['-', '0', '.']).is_empty() {
                label = label[1..].to_string();
            }
            Tick {
                value,
                label,
                major: true,
            }
        })
        .collect()
}

/// `10^{k}` label markup.
fn decade_label(k: i32) -> String {
    match k {
        0 => "1".to_string(),
        1 => "10".to_string(),
        _ => format!("10^{{{}}}", k.to_string().replace('-', "\u{2212}")),
    }
}

/// Label for m × 10^k: a plain decimal between 0.01 and 1000, else `m×10^{k}`.
fn mantissa_label(m: u32, k: i32) -> String {
    if (-2..=3).contains(&k) {
        let value = m as f64 * 10f64.powi(k);
        let decimals = if k < 0 { (-k) as usize } else { 0 };
        format!("{value:.decimals$}")
    } else {
        format!("{m}×{}", decade_label(k))
    }
}

/// Log10 ticks: labelled decades with unlabelled 2…9 minor ticks when the range spans at least
/// two decade marks (thinned to at most seven labels); explicit labelled 1…9 × 10^k ticks when it
/// spans less (a sub-decade range still gets readable ticks).
pub fn log_ticks(lo: f64, hi: f64) -> Vec<Tick> {
    if !(lo > 0.0 && hi > lo && hi.is_finite()) {
        return Vec::new();
    }
    let tol = 1e-9;
    let k0 = (lo.log10() - tol).floor() as i32;
    let k1 = (hi.log10() + tol).ceil() as i32;
    let inside = |v: f64| v >= lo * (1.0 - tol) && v <= hi * (1.0 + tol);
    let decades: Vec<i32> = (k0..=k1).filter(|&k| inside(10f64.powi(k))).collect();
    let mut ticks = Vec::new();
    if decades.len() >= 2 {
        let every = decades.len().div_ceil(7).max(1);
        for k in k0..=k1 {
            for m in 1..=9u32 {
                let value = m as f64 * 10f64.powi(k);
                if !inside(value) {
                    continue;
                }
                if m == 1 {
                    let labelled = (k - decades[0]).rem_euclid(every as i32) == 0;
                    let label = if labelled {
                        decade_label(k)
                    } else {
                        String::new()
                    };
                    ticks.push(Tick {
                        value,
                        label,
                        major: true,
                    });
                } else {
                    ticks.push(Tick {
                        value,
                        label: String::new(),
                        major: false,
                    });
                }
            }
        }
    } else {
        let candidates: Vec<(u32, i32)> = (k0..=k1)
            .flat_map(|k| (1..=9u32).map(move |m| (m, k)))
            .filter(|&(m, k)| inside(m as f64 * 10f64.powi(k)))
            .collect();
        // Too many for labels: 1, 2, 5 × 10^k labelled, the others as minor ticks.
        let thin = candidates.len() > 9;
        for (m, k) in candidates {
            let labelled = !thin || m == 1 || m == 2 || m == 5;
            ticks.push(Tick {
                value: m as f64 * 10f64.powi(k),
                label: if labelled {
                    mantissa_label(m, k)
                } else {
                    String::new()
                },
                major: labelled,
            });
        }
    }
    ticks
}

/// Maps data values to pixels on one axis.
#[derive(Clone, Copy, Debug)]
struct Mapper {
    scale: Scale,
    lo: f64,
    hi: f64,
    p0: f64,
    p1: f64,
}

impl Mapper {
    fn t(&self, v: f64) -> f64 {
        match self.scale {
            Scale::Linear => (v - self.lo) / (self.hi - self.lo),
            Scale::Log10 => (v.log10() - self.lo.log10()) / (self.hi.log10() - self.lo.log10()),
        }
    }

    fn map(&self, v: f64) -> f64 {
        self.p0 + self.t(v) * (self.p1 - self.p0)
    }

    fn ok(&self, v: f64) -> bool {
        drawable(v, self.scale)
    }
}

/// All values a panel's x and y axes must show (points with error bars, circles, guides).
fn panel_values(panel: &Panel) -> (Vec<f64>, Vec<f64>) {
    let mut xs = Vec::new();
    let mut ys = Vec::new();
    for s in &panel.series {
        for p in &s.points {
            if !(drawable(p.x, panel.x.scale) && drawable(p.y, panel.y.scale)) {
                continue;
            }
            // Lines follow the markers' range; they do not stretch the axes on their own
            // unless the panel has no markers.
            if !s.is_markers() && panel.series.iter().any(Series::is_markers) {
                continue;
            }
            xs.push(p.x);
            ys.push(p.y);
            if let Some(e) = p.x_se {
                xs.push(p.x - e);
                xs.push(p.x + e);
            }
            if let Some(e) = p.y_se {
                ys.push(p.y - e);
                ys.push(p.y + e);
            }
        }
    }
    for c in &panel.circles {
        xs.push(c.x - c.r);
        xs.push(c.x + c.r);
        ys.push(c.y - c.r);
        ys.push(c.y + c.r);
    }
    (xs, ys)
}

fn dash_attr(dash: Dash) -> &'static str {
    match dash {
        Dash::Solid => "",
        Dash::Dashed => " stroke-dasharray=\"7 4\"",
        Dash::Dotted => " stroke-dasharray=\"2 3\"",
    }
}

/// SVG element for a marker centred at (cx, cy) with half-size s.
fn marker(out: &mut String, style: &MarkerStyle, cx: f64, cy: f64, s: f64) {
    let fill = if style.filled { style.colour } else { "white" };
    let common = format!(
        "fill=\"{fill}\" stroke=\"{}\" stroke-width=\"1.2\"",
        style.colour
    );
    let poly = |out: &mut String, pts: &[(f64, f64)]| {
        let list: Vec<String> = pts
            .iter()
            .map(|(x, y)| format!("{},{}", px(cx + x * s), px(cy + y * s)))
            .collect();
        let _ = writeln!(out, "<polygon points=\"{}\" {common}/>", list.join(" "));
    };
    match style.shape {
        MarkerShape::Circle => {
            let _ = writeln!(
                out,
                "<circle cx=\"{}\" cy=\"{}\" r=\"{}\" {common}/>",
                px(cx),
                px(cy),
                px(s)
            );
        }
        MarkerShape::Square => poly(out, &[(-0.9, -0.9), (0.9, -0.9), (0.9, 0.9), (-0.9, 0.9)]),
        MarkerShape::TriangleUp => poly(out, &[(0.0, -1.15), (1.0, 0.75), (-1.0, 0.75)]),
        MarkerShape::TriangleDown => poly(out, &[(0.0, 1.15), (1.0, -0.75), (-1.0, -0.75)]),
        MarkerShape::Diamond => poly(out, &[(0.0, -1.25), (1.0, 0.0), (0.0, 1.25), (-1.0, 0.0)]),
        MarkerShape::Pentagon => poly(
            out,
            &[
                (0.0, -1.1),
                (1.05, -0.34),
                (0.65, 0.89),
                (-0.65, 0.89),
                (-1.05, -0.34),
            ],
        ),
        MarkerShape::Hexagon => poly(
            out,
            &[
                (0.0, -1.1),
                (0.95, -0.55),
                (0.95, 0.55),
                (0.0, 1.1),
                (-0.95, 0.55),
                (-0.95, -0.55),
            ],
        ),
        MarkerShape::Star => poly(
            out,
            &[
                (0.0, -1.3),
                (0.31, -0.42),
                (1.24, -0.40),
                (0.50, 0.16),
                (0.76, 1.05),
                (0.0, 0.52),
                (-0.76, 1.05),
                (-0.50, 0.16),
                (-1.24, -0.40),
                (-0.31, -0.42),
            ],
        ),
        MarkerShape::Plus => {
            let _ = writeln!(
                out,
                "<path d=\"M{} {}H{}M{} {}V{}\" stroke=\"{}\" stroke-width=\"1.6\" fill=\"none\"/>",
                px(cx - s),
                px(cy),
                px(cx + s),
                px(cx),
                px(cy - s),
                px(cy + s),
                style.colour
            );
        }
        MarkerShape::Cross => {
            let d = 0.85 * s;
            let _ = writeln!(
                out,
                "<path d=\"M{} {}L{} {}M{} {}L{} {}\" stroke=\"{}\" stroke-width=\"1.6\" fill=\"none\"/>",
                px(cx - d),
                px(cy - d),
                px(cx + d),
                px(cy + d),
                px(cx - d),
                px(cy + d),
                px(cx + d),
                px(cy - d),
                style.colour
            );
        }
    }
}

/// Box of a panel in figure pixels.
#[derive(Clone, Copy, Debug)]
struct PanelBox {
    x: f64,
    y: f64,
    w: f64,
    h: f64,
}

/// One panel's plot area with its axis mappings: what every part of [`render_panel`] draws in.
#[derive(Clone, Copy)]
struct Plot<'a> {
    panel: &'a Panel,
    b: PanelBox,
    inset: bool,
    /// Font size, px.
    font: f64,
    /// Marker size, px.
    msize: f64,
    /// Plot area: x0 left, x1 right, y0 top, y1 bottom, px.
    x0: f64,
    x1: f64,
    y0: f64,
    y1: f64,
    /// Axis ranges in data units.
    xlo: f64,
    xhi: f64,
    ylo: f64,
    yhi: f64,
    mx: Mapper,
    my: Mapper,
}

impl Plot<'_> {
    /// Ticks and their labels on all four sides.
    fn ticks(&self, out: &mut String) {
        let Plot {
            panel,
            inset,
            font,
            x0,
            x1,
            y0,
            y1,
            xlo,
            xhi,
            ylo,
            yhi,
            mx,
            my,
            ..
        } = *self;
        // Ticks.
        let target_x = if inset { 3 } else { 5 };
        let xticks = match panel.x.scale {
            Scale::Linear => linear_ticks(xlo, xhi, target_x),
            Scale::Log10 => log_ticks(xlo, xhi),
        };
        let yticks = match panel.y.scale {
            Scale::Linear => linear_ticks(ylo, yhi, if inset { 3 } else { 5 }),
            Scale::Log10 => log_ticks(ylo, yhi),
        };
        let _ = writeln!(
            out,
            "<g font-family=\"{FONT}\" font-size=\"{}\" fill=\"black\">",
            px(font * 0.9)
        );
        for t in &xticks {
            let x = mx.map(t.value);
            let len = if t.major { 5.0 } else { 2.5 };
            let _ = writeln!(
                out,
                "<path d=\"M{} {}V{}M{} {}V{}\" stroke=\"black\" stroke-width=\"0.8\"/>",
                px(x),
                px(y1),
                px(y1 - len),
                px(x),
                px(y0),
                px(y0 + len)
            );
            if !t.label.is_empty() {
                let _ = writeln!(
                    out,
                    "<text x=\"{}\" y=\"{}\" text-anchor=\"middle\">{}</text>",
                    px(x),
                    px(y1 + font * 1.25),
                    markup(&t.label, font * 0.9)
                );
            }
        }
        for t in &yticks {
            let y = my.map(t.value);
            let len = if t.major { 5.0 } else { 2.5 };
            let _ = writeln!(
                out,
                "<path d=\"M{} {}H{}M{} {}H{}\" stroke=\"black\" stroke-width=\"0.8\"/>",
                px(x0),
                px(y),
                px(x0 + len),
                px(x1),
                px(y),
                px(x1 - len)
            );
            if !t.label.is_empty() {
                let _ = writeln!(
                    out,
                    "<text x=\"{}\" y=\"{}\" text-anchor=\"end\">{}</text>",
                    px(x0 - 4.0),
                    px(y + font * 0.35),
                    markup(&t.label, font * 0.9)
                );
            }
        }
        let _ = writeln!(out, "</g>");
    }

    /// Axis labels, and the tag and title above a main panel.
    fn labels(&self, out: &mut String) {
        let Plot {
            panel,
            b,
            inset,
            font,
            x0,
            x1,
            y0,
            y1,
            ..
        } = *self;
        // Axis labels.
        let _ = writeln!(
            out,
            "<text x=\"{}\" y=\"{}\" font-family=\"{FONT}\" font-size=\"{}\" text-anchor=\"middle\">{}</text>",
            px(0.5 * (x0 + x1)),
            px(y1 + font * 2.6),
            px(font),
            markup(&panel.x.label, font)
        );
        let ylx = b.x + if inset { 10.0 } else { 16.0 };
        let yly = 0.5 * (y0 + y1);
        let _ = writeln!(
            out,
            "<text x=\"{}\" y=\"{}\" font-family=\"{FONT}\" font-size=\"{}\" text-anchor=\"middle\" transform=\"rotate(-90 {} {})\">{}</text>",
            px(ylx),
            px(yly),
            px(font),
            px(ylx),
            px(yly),
            markup(&panel.y.label, font)
        );
        // Tag and title.
        if !inset {
            let _ = writeln!(
                out,
                "<text x=\"{}\" y=\"{}\" font-family=\"{FONT}\" font-size=\"{}\"><tspan font-weight=\"bold\">{}</tspan> {}</text>",
                px(x0),
                px(y0 - 8.0),
                px(font),
                escape(&panel.tag),
                markup(&panel.title, font)
            );
        }
    }

    /// Circles, guides and series, clipped to the plot area.
    fn data(&self, out: &mut String, id: &str) {
        let Plot {
            panel,
            font,
            msize,
            x0,
            x1,
            y0,
            y1,
            xlo,
            xhi,
            mx,
            my,
            ..
        } = *self;
        // Data, clipped to the plot area.
        let clip = format!("{id}-clip");
        let _ = writeln!(
            out,
            "<clipPath id=\"{clip}\"><rect x=\"{}\" y=\"{}\" width=\"{}\" height=\"{}\"/></clipPath>",
            px(x0),
            px(y0),
            px(x1 - x0),
            px(y1 - y0)
        );
        let _ = writeln!(out, "<g clip-path=\"url(#{clip})\">");
        if !panel.circles.is_empty() && mx.scale == Scale::Linear && my.scale == Scale::Linear {
            let scale_px = (x1 - x0) / (xhi - xlo);
            for c in &panel.circles {
                let _ = writeln!(
                    out,
                    "<circle cx=\"{}\" cy=\"{}\" r=\"{}\" fill=\"#{:02x}{:02x}{:02x}\" stroke=\"#333333\" stroke-width=\"0.3\"/>",
                    px(mx.map(c.x)),
                    px(my.map(c.y)),
                    px(c.r * scale_px),
                    c.fill[0],
                    c.fill[1],
                    c.fill[2]
                );
            }
        }
        // Labels of vertical guides are staggered downwards so that close lines stay readable.
        let mut vertical_labels = 0.0;
        for g in &panel.guides {
            let m = if g.vertical { mx } else { my };
            if !m.ok(g.value) {
                continue;
            }
            let p = m.map(g.value);
            let d = if g.vertical {
                format!("M{} {}V{}", px(p), px(y0), px(y1))
            } else {
                format!("M{} {}H{}", px(x0), px(p), px(x1))
            };
            let _ = writeln!(
                out,
                "<path d=\"{d}\" stroke=\"#777777\" stroke-width=\"1\" stroke-dasharray=\"3 3\" fill=\"none\"/>"
            );
            if !g.label.is_empty() {
                let (tx, ty) = if g.vertical {
                    vertical_labels += 1.0;
                    (p + 3.0, y0 + font * (0.1 + 1.0 * vertical_labels))
                } else {
                    (x0 + 4.0, p - 3.0)
                };
                let _ = writeln!(
                    out,
                    "<text x=\"{}\" y=\"{}\" font-family=\"{FONT}\" font-size=\"{}\" fill=\"#555555\">{}</text>",
                    px(tx),
                    px(ty),
                    px(font * 0.8),
                    markup(&g.label, font * 0.8)
                );
            }
        }
        for s in &panel.series {
            match s.style {
                SeriesStyle::Line {
                    colour,
                    dash,
                    width,
                } => {
                    let mut d = String::new();
                    let mut pen_down = false;
                    for p in &s.points {
                        if mx.ok(p.x) && my.ok(p.y) {
                            let cmd = if pen_down { 'L' } else { 'M' };
                            let _ = write!(d, "{cmd}{} {}", px(mx.map(p.x)), px(my.map(p.y)));
                            pen_down = true;
                        } else {
                            pen_down = false;
                        }
                    }
                    if !d.is_empty() {
                        let _ = writeln!(
                            out,
                            "<path d=\"{d}\" fill=\"none\" stroke=\"{colour}\" stroke-width=\"{}\"{}/>",
                            px(width),
                            dash_attr(dash)
                        );
                    }
                }
                SeriesStyle::Markers(style) => {
                    for p in &s.points {
                        if !(mx.ok(p.x) && my.ok(p.y)) {
                            continue;
                        }
                        let (cx, cy) = (mx.map(p.x), my.map(p.y));
                        let mut bars = String::new();
                        if let Some(e) = p.y_se {
                            let lo = if my.ok(p.y - e) { my.map(p.y - e) } else { y1 };
                            let hi = my.map(p.y + e);
                            let _ = write!(
                                bars,
                                "M{} {}V{}M{} {}H{}M{} {}H{}",
                                px(cx),
                                px(lo),
                                px(hi),
                                px(cx - 2.0),
                                px(lo),
                                px(cx + 2.0),
                                px(cx - 2.0),
                                px(hi),
                                px(cx + 2.0)
                            );
                        }
                        if let Some(e) = p.x_se {
                            let lo = if mx.ok(p.x - e) { mx.map(p.x - e) } else { x0 };
                            let hi = mx.map(p.x + e);
                            let _ = write!(bars, "M{} {}H{}", px(lo), px(cy), px(hi));
                        }
                        if !bars.is_empty() {
                            let _ = writeln!(
                                out,
                                "<path d=\"{bars}\" stroke=\"{}\" stroke-width=\"0.9\" fill=\"none\"/>",
                                style.colour
                            );
                        }
                        marker(out, &style, cx, cy, msize);
                    }
                }
            }
        }
        let _ = writeln!(out, "</g>");
    }

    /// Notes (and "no data" on an empty panel).
    fn notes(&self, out: &mut String) {
        let Plot {
            panel,
            font,
            x0,
            x1,
            y0,
            y1,
            ..
        } = *self;
        // Notes.
        let mut notes: Vec<String> = panel.notes.clone();
        if panel.is_empty() && notes.is_empty() {
            notes.push("no data".to_string());
        }
        for (k, n) in notes.iter().enumerate() {
            let (x, anchor, y) = if panel.is_empty() {
                (
                    0.5 * (x0 + x1),
                    "middle",
                    0.5 * (y0 + y1) + k as f64 * font * 1.3,
                )
            } else {
                (
                    x1 - 4.0,
                    "end",
                    y1 - 5.0 - (notes.len() - 1 - k) as f64 * font * 1.15,
                )
            };
            let _ = writeln!(
                out,
                "<text x=\"{}\" y=\"{}\" font-family=\"{FONT}\" font-size=\"{}\" text-anchor=\"{anchor}\" fill=\"#aa0000\">{}</text>",
                px(x),
                px(y),
                px(font * 0.8),
                markup(n, font * 0.8)
            );
        }
    }

    /// The legend, in the corner that hides the fewest drawn points.
    fn legend(&self, out: &mut String) {
        let Plot {
            panel,
            font,
            msize,
            x0,
            x1,
            y0,
            y1,
            mx,
            my,
            ..
        } = *self;
        // Legend.
        // Marker series with nothing drawable stay out of the legend; point-less line series are
        // legend-only style entries by design.
        let entries: Vec<&Series> = panel
            .series
            .iter()
            .filter(|s| !s.label.is_empty())
            .filter(|s| !s.is_markers() || s.points.iter().any(|p| mx.ok(p.x) && my.ok(p.y)))
            .collect();
        if panel.legend != LegendPos::Hidden && !entries.is_empty() {
            let row = font * 1.15;
            let width = entries
                .iter()
                .map(|s| plain(&s.label).chars().count() as f64 * font * 0.55 + 30.0)
                .fold(0.0, f64::max);
            let height = row * entries.len() as f64 + 6.0;
            let corner = |pos: LegendPos| match pos {
                LegendPos::UpperLeft | LegendPos::Hidden => (x0 + 5.0, y0 + 5.0),
                LegendPos::UpperRight => (x1 - 5.0 - width, y0 + 5.0),
                LegendPos::LowerLeft => (x0 + 5.0, y1 - 5.0 - height),
                LegendPos::LowerRight => (x1 - 5.0 - width, y1 - 5.0 - height),
            };
            // The panel's corner is a preference: a legend never hides data when another corner
            // covers fewer drawn points (markers and curve vertices, a marker's size around each).
            let drawn: Vec<(f64, f64)> = panel
                .series
                .iter()
                .flat_map(|s| s.points.iter())
                .filter(|p| mx.ok(p.x) && my.ok(p.y))
                .map(|p| (mx.map(p.x), my.map(p.y)))
                .collect();
            let covered = |(lx, ly): (f64, f64)| {
                drawn
                    .iter()
                    .filter(|&&(x, y)| {
                        x >= lx - msize
                            && x <= lx + width + msize
                            && y >= ly - msize
                            && y <= ly + height + msize
                    })
                    .count()
            };
            let mut best = panel.legend;
            for pos in [
                LegendPos::UpperLeft,
                LegendPos::UpperRight,
                LegendPos::LowerRight,
                LegendPos::LowerLeft,
            ] {
                if covered(corner(pos)) < covered(corner(best)) {
                    best = pos;
                }
            }
            let (lx, ly) = corner(best);
            let _ = writeln!(
                out,
                "<g font-family=\"{FONT}\" font-size=\"{}\"><rect x=\"{}\" y=\"{}\" width=\"{}\" height=\"{}\" fill=\"white\" fill-opacity=\"0.85\" stroke=\"#bbbbbb\" stroke-width=\"0.6\"/>",
                px(font * 0.85),
                px(lx),
                px(ly),
                px(width),
                px(height)
            );
            for (k, s) in entries.iter().enumerate() {
                let cy = ly + 3.0 + row * (k as f64 + 0.5);
                match s.style {
                    SeriesStyle::Markers(style) => marker(out, &style, lx + 12.0, cy, msize),
                    SeriesStyle::Line {
                        colour,
                        dash,
                        width,
                    } => {
                        let _ = writeln!(
                            out,
                            "<path d=\"M{} {}H{}\" stroke=\"{colour}\" stroke-width=\"{}\"{}/>",
                            px(lx + 3.0),
                            px(cy),
                            px(lx + 21.0),
                            px(width),
                            dash_attr(dash)
                        );
                    }
                }
                let _ = writeln!(
                    out,
                    "<text x=\"{}\" y=\"{}\">{}</text>",
                    px(lx + 26.0),
                    px(cy + font * 0.3),
                    markup(&s.label, font * 0.85)
                );
            }
            let _ = writeln!(out, "</g>");
        }
    }
}

fn render_panel(out: &mut String, id: &str, panel: &Panel, b: PanelBox, inset: bool) {
    let (ml, mr, mt, mb) = if inset {
        (44.0, 6.0, 6.0, 30.0)
    } else {
        (MARGIN_L, MARGIN_R, MARGIN_T, MARGIN_B)
    };
    let font = if inset { 9.0 } else { 11.5 };
    let (x0, x1) = (b.x + ml, b.x + b.w - mr);
    let (y0, y1) = (b.y + mt, b.y + b.h - mb); // y0 top, y1 bottom
    let (xs, ys) = panel_values(panel);
    let (xlo, xhi) = axis_range(&panel.x, &xs);
    let (ylo, yhi) = axis_range(&panel.y, &ys);
    let mx = Mapper {
        scale: panel.x.scale,
        lo: xlo,
        hi: xhi,
        p0: x0,
        p1: x1,
    };
    let my = Mapper {
        scale: panel.y.scale,
        lo: ylo,
        hi: yhi,
        p0: y1,
        p1: y0,
    };

    let plot = Plot {
        panel,
        b,
        inset,
        font,
        msize: if inset { 2.6 } else { 3.6 },
        x0,
        x1,
        y0,
        y1,
        xlo,
        xhi,
        ylo,
        yhi,
        mx,
        my,
    };
    if inset {
        let _ = writeln!(
            out,
            "<rect x=\"{}\" y=\"{}\" width=\"{}\" height=\"{}\" fill=\"white\" stroke=\"#888888\" stroke-width=\"0.8\"/>",
            px(b.x),
            px(b.y),
            px(b.w),
            px(b.h)
        );
    }
    // Frame.
    let _ = writeln!(
        out,
        "<rect x=\"{}\" y=\"{}\" width=\"{}\" height=\"{}\" fill=\"none\" stroke=\"black\" stroke-width=\"1\"/>",
        px(x0),
        px(y0),
        px(x1 - x0),
        px(y1 - y0)
    );
    plot.ticks(out);
    plot.labels(out);
    plot.data(out, id);
    plot.notes(out);
    plot.legend(out);
    if let Some(inner) = &panel.inset {
        let w = 0.44 * (x1 - x0);
        let h = 0.44 * (y1 - y0);
        let ib = PanelBox {
            x: x1 - w - 4.0,
            y: y1 - h - 4.0,
            w,
            h,
        };
        render_panel(out, &format!("{id}-inset"), inner, ib, true);
    }
}

/// Render a figure to a complete SVG document.
pub fn render(fig: &Figure) -> String {
    let cols = fig.columns.max(1).min(fig.panels.len().max(1));
    let rows = fig.panels.len().div_ceil(cols).max(1);
    let width = PANEL_W * cols as f64;
    let height = TITLE_H + PANEL_H * rows as f64;
    let mut out = String::new();
    let _ = writeln!(out, "<?xml version=\"1.0\" encoding=\"UTF-8\"?>");
    let _ = writeln!(
        out,
        "<svg xmlns=\"http://www.w3.org/2000/svg\" xml:space=\"preserve\" width=\"{}\" height=\"{}\" viewBox=\"0 0 {} {}\">",
        px(width),
        px(height),
        px(width),
        px(height)
    );
    let _ = writeln!(out, "<title>{}</title>", escape(&plain(&fig.title)));
    let _ = writeln!(out, "<rect width=\"100%\" height=\"100%\" fill=\"white\"/>");
    let _ = writeln!(
        out,
        "<text x=\"10.00\" y=\"20.00\" font-family=\"{FONT}\" font-size=\"14.00\" font-weight=\"bold\">{}</text>",
        markup(&fig.title, 14.0)
    );
    for (k, panel) in fig.panels.iter().enumerate() {
        let (r, c) = (k / cols, k % cols);
        let b = PanelBox {
            x: PANEL_W * c as f64,
            y: TITLE_H + PANEL_H * r as f64,
            w: PANEL_W,
            h: PANEL_H,
        };
        render_panel(&mut out, &format!("{}-p{k}", fig.id), panel, b, false);
    }
    let _ = writeln!(out, "</svg>");
    out
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// Minimal XML well-formedness check: balanced, properly nested tags, quoted attributes,
    /// no stray `<` or `&` in text. Returns the error position on failure.
    pub(crate) fn check_well_formed(doc: &str) -> Result<usize, String> {
        let bytes = doc.as_bytes();
        let mut stack: Vec<String> = Vec::new();
        let mut i = 0;
        let mut elements = 0;
        while i < bytes.len() {
            match bytes[i] {
                b'<' => {
                    let end = doc[i..].find('>').ok_or(format!("unclosed tag at {i}"))? + i;
                    let tag = &doc[i + 1..end];
                    if tag.starts_with('?') || tag.starts_with('!') {
                        i = end + 1;
                        continue;
                    }
                    if let Some(name) = tag.strip_prefix('/') {
                        let open = stack.pop().ok_or(format!("close without open at {i}"))?;
                        if open != name.trim() {
                            return Err(format!("<{open}> closed by </{name}> at {i}"));
                        }
                    } else {
                        let self_closing = tag.ends_with('/');
                        let body = tag.trim_end_matches('/');
                        let name = body.split_whitespace().next().unwrap_or("");
                        if name.is_empty() || !name.chars().all(|c| c.is_ascii_alphanumeric()) {
                            return Err(format!("bad tag name {name:?} at {i}"));
                        }
                        if !body.matches('"').count().is_multiple_of(2) {
                            return Err(format!("unbalanced quotes in <{name}> at {i}"));
                        }
                        elements += 1;
                        if !self_closing {
                            stack.push(name.to_string());
                        }
                    }
                    i = end + 1;
                }
                b'&' => {
                    let end = doc[i..].find(';').ok_or(format!("bare & at {i}"))? + i;
                    let ent = &doc[i + 1..end];
                    if !matches!(ent, "amp" | "lt" | "gt" | "quot" | "apos") {
                        return Err(format!("unknown entity {ent} at {i}"));
                    }
                    i = end + 1;
                }
                b'>' => return Err(format!("stray > at {i}")),
                _ => i += 1,
            }
        }
        if let Some(open) = stack.pop() {
            return Err(format!("<{open}> never closed"));
        }
        Ok(elements)
    }

    fn sample_figure() -> Figure {
        let mut a = Panel::new("(a)", "μ_{eff}(I)", Axis::log("I"), Axis::linear("μ_{eff}"));
        a.series.push(Series {
            label: "μ_{p} = 0.4 & <test>".into(),
            style: SeriesStyle::Markers(MarkerStyle {
                shape: MarkerShape::Star,
                colour: "#1f77b4",
                filled: true,
            }),
            points: vec![
                Point::with_y_se(1e-3, 0.36, 0.01),
                Point::with_y_se(1e-2, 0.40, 0.02),
                Point::with_y_se(-1.0, 0.40, 0.02),
                Point::with_y_se(0.3, 0.55, f64::NAN),
            ],
        });
        a.series.push(Series {
            label: "fit".into(),
            style: SeriesStyle::Line {
                colour: "black",
                dash: Dash::Dashed,
                width: 1.5,
            },
            points: (0..50)
                .map(|k| Point::new(1e-3 * 1.15f64.powi(k), 0.36 + 0.001 * k as f64))
                .collect(),
        });
        a.guides.push(Guide {
            value: 0.05,
            vertical: true,
            label: "I ≈ 0.05".into(),
        });
        let mut inset = Panel::new("", "", Axis::linear("φ_{NR}"), Axis::linear("Z_{c}"));
        inset.series.push(a.series[0].clone());
        a.inset = Some(Box::new(inset));
        let b = Panel::new("(b)", "empty", Axis::log("x"), Axis::log("y"));
        Figure {
            id: "t".into(),
            title: "Test figure".into(),
            panels: vec![a, b],
            columns: 2,
        }
    }

    #[test]
    fn rendered_svg_is_well_formed() {
        let svg = render(&sample_figure());
        let n = check_well_formed(&svg).unwrap();
        assert!(n > 50, "only {n} elements");
        assert!(svg.contains("&amp; &lt;test&gt;"));
        assert!(svg.contains(">no data<"), "empty panel must say so");
        assert!(svg.contains("stroke-dasharray=\"7 4\""));
    }

    #[test]
    fn checker_rejects_broken_documents() {
        assert!(check_well_formed("<svg><g></svg>").is_err());
        assert!(check_well_formed("<svg><text>a & b</text></svg>").is_err());
        assert!(check_well_formed("<svg><rect x=\"1/></svg>").is_err());
        assert!(check_well_formed("<svg>").is_err());
        assert_eq!(check_well_formed("<svg><rect/></svg>"), Ok(2));
    }

    #[test]
    fn identical_input_gives_identical_bytes() {
        assert_eq!(render(&sample_figure()), render(&sample_figure()));
    }

    #[test]
    fn log_ticks_over_decades_are_labelled_decades_with_minor_ticks() {
        let t = log_ticks(8e-4, 0.7);
        let majors: Vec<f64> = t.iter().filter(|t| t.major).map(|t| t.value).collect();
        assert_eq!(majors.len(), 3);
        for (m, want) in majors.iter().zip([1e-3, 1e-2, 1e-1]) {
            assert!((m / want - 1.0).abs() < 1e-12);
        }
        let labels: Vec<&str> = t
            .iter()
            .filter(|t| !t.label.is_empty())
            .map(|t| t.label.as_str())
            .collect();
        assert_eq!(
            labels,
            ["10^{\u{2212}3}", "10^{\u{2212}2}", "10^{\u{2212}1}"]
        );
        // 8e-4, 9e-4, 2e-3..9e-3, 2e-2..9e-2, 2e-1..7e-1 as minor ticks.
        assert_eq!(t.iter().filter(|t| !t.major).count(), 2 + 8 + 8 + 6);
    }

    #[test]
    fn log_ticks_thin_labels_over_many_decades() {
        let t = log_ticks(1e-12, 1.0);
        let labelled = t.iter().filter(|t| !t.label.is_empty()).count();
        assert!((4..=7).contains(&labelled), "{labelled} labels");
        assert_eq!(t.iter().filter(|t| t.major).count(), 13);
    }

    #[test]
    fn sub_decade_log_range_gets_explicit_ticks() {
        let t = log_ticks(0.18, 0.65);
        let labels: Vec<&str> = t.iter().map(|t| t.label.as_str()).collect();
        assert_eq!(labels, ["0.2", "0.3", "0.4", "0.5", "0.6"]);
        // 4…9, 10…60: too many to label; 1-2-5 labelled, the rest minor.
        let t = log_ticks(3.5, 60.0);
        let labels: Vec<&str> = t
            .iter()
            .filter(|t| t.major)
            .map(|t| t.label.as_str())
            .collect();
        assert_eq!(labels, ["5", "10", "20", "50"]);
        assert_eq!(
            t.iter().filter(|t| !t.major && t.label.is_empty()).count(),
            8
        );
        let t = log_ticks(0.026, 0.32);
        let labels: Vec<&str> = t
            .iter()
            .filter(|t| t.major)
            .map(|t| t.label.as_str())
            .collect();
        assert_eq!(labels, ["0.05", "0.1", "0.2"]);
        assert_eq!(t.len(), 10);
        let t = log_ticks(2.1e-6, 8.5e-6);
        assert_eq!(t.len(), 6);
        assert_eq!(t[0].label, "3×10^{\u{2212}6}");
    }

    #[test]
    fn linear_ticks_use_nice_steps() {
        let t = linear_ticks(0.115, 0.62, 5);
        let labels: Vec<&str> = t.iter().map(|t| t.label.as_str()).collect();
        assert_eq!(labels, ["0.2", "0.3", "0.4", "0.5", "0.6"]);
        let t = linear_ticks(-0.013, 0.011, 4);
        let labels: Vec<&str> = t.iter().map(|t| t.label.as_str()).collect();
        assert_eq!(labels, ["-0.010", "-0.005", "0.000", "0.005", "0.010"]);
        let t = linear_ticks(0.0, 6.3, 5);
        assert_eq!(t.last().unwrap().label, "6");
        assert!(linear_ticks(1.0, 1.0, 5).is_empty());
    }

    #[test]
    fn axis_range_ignores_non_positive_values_on_log_axes() {
        let (lo, hi) = axis_range(&Axis::log("x"), &[-1.0, 0.0, 1e-3, 1e-1, f64::NAN]);
        assert!(lo < 1e-3 && lo > 5e-4, "{lo}");
        assert!(hi > 1e-1 && hi < 2e-1, "{hi}");
        assert_eq!(
            axis_range(&Axis::linear("x").with_range(0.5, 0.7), &[0.0, 9.0]),
            (0.5, 0.7)
        );
    }

    #[test]
    fn markup_makes_balanced_tspans() {
        let m = markup("μ_{eff} − μ_{s}", 10.0);
        assert_eq!(m.matches("<tspan").count(), m.matches("</tspan>").count());
        assert!(m.contains(">eff</tspan>"));
        assert_eq!(plain("Z_{c}Θ^{0.5}"), "Z_cΘ^0.5");
        assert_eq!(px(-0.001), "0.00");
    }
}
