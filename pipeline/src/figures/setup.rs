//! Figure 1: the simulation setup — (a) a side view of a snapshot coloured by streamwise velocity,
//! with the mean velocity profiles beside it, (b) τ(t) of one case, (c) the cases placed on the
//! DeGiuli et al. (2016) phase diagram (I against μ_p).

use granrheo_analysis::case::FlowRegime;
use granrheo_analysis::regime::RegimeBoundaries;

use super::svg::{
    self, Axis, Dash, DataCircle, Figure, Guide, LegendPos, MarkerShape, MarkerStyle, Panel, Point,
    Scale, Series, SeriesStyle,
};
use super::{sci_label, Context, FigureOutput};

/// Fill colour for a streamwise velocity: blue at −U_w/2, white at rest, red at +U_w/2.
fn velocity_colour(v: f64, wall_speed: f64) -> [u8; 3] {
    let t = if wall_speed > 0.0 && v.is_finite() {
        (2.0 * v / wall_speed).clamp(-1.0, 1.0)
    } else {
        0.0
    };
    let fade = |c: f64| (255.0 - (255.0 - c) * t.abs()).round() as u8;
    if t >= 0.0 {
        [fade(214.0), fade(39.0), fade(40.0)]
    } else {
        [fade(31.0), fade(119.0), fade(180.0)]
    }
}

fn side_view_panel(ctx: &Context) -> Panel {
    let mut p = Panel::new(
        "(a)",
        "side view, colour = u_{x}",
        Axis::linear("x (mm)"),
        Axis::linear("z (mm)"),
    );
    p.legend = LegendPos::Hidden;
    let Some(view) = ctx.inputs.side_view.filter(|v| !v.spheres.is_empty()) else {
        p.notes
            .push("no data: no snapshot was recorded for a side view".into());
        return p;
    };
    for s in &view.spheres {
        let fill = if s.wall {
            [150, 150, 150]
        } else {
            velocity_colour(s.velocity_x_m_s, view.wall_speed_m_s)
        };
        p.circles.push(DataCircle {
            x: s.x_m * 1e3,
            y: s.z_m * 1e3,
            r: s.radius_m * 1e3,
            fill,
        });
    }
    // Equal aspect: one mm is the same number of pixels on both axes.
    let (mut z_lo, mut z_hi) = (f64::INFINITY, f64::NEG_INFINITY);
    let (mut x_lo, mut x_hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for c in &p.circles {
        z_lo = z_lo.min(c.y - c.r);
        z_hi = z_hi.max(c.y + c.r);
        x_lo = x_lo.min(c.x - c.r);
        x_hi = x_hi.max(c.x + c.r);
    }
    if view.lx_m > 0.0 {
        x_lo = x_lo.min(0.0);
        x_hi = x_hi.max(view.lx_m * 1e3);
    }
    let aspect = svg::PLOT_H / svg::PLOT_W;
    let (xw, zw) = (x_hi - x_lo, z_hi - z_lo);
    if zw > xw * aspect {
        let need = zw / aspect;
        let mid = 0.5 * (x_lo + x_hi);
        p.x = p.x.clone().with_range(mid - 0.5 * need, mid + 0.5 * need);
        p.y = p.y.clone().with_range(z_lo, z_hi);
    } else {
        let need = xw * aspect;
        let mid = 0.5 * (z_lo + z_hi);
        p.x = p.x.clone().with_range(x_lo, x_hi);
        p.y = p.y.clone().with_range(mid - 0.5 * need, mid + 0.5 * need);
    }
    p.notes.push(format!(
        "{}: μ_{{p}} = {}; blue −U_{{w}}/2 … red +U_{{w}}/2, grey: wall",
        view.case_id,
        sci_label(view.mu_p)
    ));
    p
}

fn profile_panel(ctx: &Context) -> Panel {
    let mut p = Panel::new(
        "(a′)",
        "mean velocity profiles",
        Axis::linear("ū_{x}/U_{w}"),
        Axis::linear("z (mm)"),
    );
    p.legend = LegendPos::UpperLeft;
    // One profile per μ_p: the case whose nominal shear rate is closest (in log) to the τ(t)
    // case's (else the paper's Fig. 1(b) rate), ties to the smaller case id.
    let rate_ref = ctx
        .inputs
        .tau_series
        .map(|t| t.shear_rate_per_s)
        .filter(|r| *r > 0.0)
        .or_else(|| ctx.paper.number("setup", "fig1b_shear_rate"))
        .unwrap_or(0.56);
    let rate_of = |case_id: &str| {
        ctx.inputs
            .rows
            .iter()
            .find(|r| r.case_id == case_id)
            .map_or(f64::INFINITY, |r| {
                (r.shear_rate_per_s.mean / rate_ref).ln().abs()
            })
    };
    let profiles = super::nearest_case_per_mu_p(
        ctx.inputs.profiles,
        |p| (p.mu_p, &p.case_id),
        |p| rate_of(&p.case_id),
    );
    for prof in profiles {
        // NaN or non-positive U_w: no normalisation possible.
        if prof.wall_speed_m_s.is_nan() || prof.wall_speed_m_s <= 0.0 {
            continue;
        }
        let style = ctx.style_of(prof.mu_p);
        let pts: Vec<Point> = prof
            .z_m
            .iter()
            .zip(&prof.u_x_m_s)
            .map(|(z, u)| Point::new(u / prof.wall_speed_m_s, z * 1e3))
            .collect();
        p.series.push(Series {
            label: String::new(),
            style: SeriesStyle::Line {
                colour: style.colour,
                dash: Dash::Solid,
                width: 1.0,
            },
            points: pts.clone(),
        });
        p.series.push(Series {
            label: prof.case_id.clone(),
            style: SeriesStyle::Markers(style),
            points: pts,
        });
    }
    if ctx.inputs.profiles.is_empty() {
        p.notes
            .push("no data: no velocity profiles were recorded".into());
    }
    p
}

fn tau_series_panel(ctx: &Context) -> Panel {
    let mut p = Panel::new(
        "(b)",
        "shear stress τ(t)",
        Axis::linear("t (s)"),
        Axis::linear("τ (Pa)"),
    );
    p.legend = LegendPos::LowerRight;
    let Some(series) = ctx.inputs.tau_series.filter(|s| !s.time_s.is_empty()) else {
        p.notes
            .push("no data: no τ(t) series was handed to the report".into());
        return p;
    };
    let pts: Vec<Point> = series
        .time_s
        .iter()
        .zip(&series.tau_pa)
        .map(|(t, tau)| Point::new(*t, *tau))
        .collect();
    p.series.push(Series {
        label: format!(
            "{} (γ̇ = {:.3} 1/s)",
            series.case_id, series.shear_rate_per_s
        ),
        style: SeriesStyle::Line {
            colour: "#1f77b4",
            dash: Dash::Solid,
            width: 1.0,
        },
        points: pts,
    });
    if let Some(onset) = series.onset_time_s {
        p.guides.push(Guide {
            value: onset,
            vertical: true,
            label: "steady state".into(),
        });
    }
    if let Some(row) = ctx.inputs.rows.iter().find(|r| r.case_id == series.case_id) {
        if row.tau_pa.mean.is_finite() {
            p.guides.push(Guide {
                value: row.tau_pa.mean,
                vertical: false,
                label: "mean τ".into(),
            });
        }
    }
    p
}

fn phase_diagram_panel(ctx: &Context) -> (Panel, String) {
    let mut p = Panel::new(
        "(c)",
        "cases on the DeGiuli et al. phase diagram",
        Axis::log("μ_{p}"),
        Axis::log("I"),
    );
    p.legend = LegendPos::UpperLeft;
    let kinds: [(Option<FlowRegime>, &str, MarkerShape, &'static str); 4] = [
        (
            Some(FlowRegime::Frictionless),
            "frictionless",
            MarkerShape::Circle,
            "#1f77b4",
        ),
        (
            Some(FlowRegime::FrictionalSliding),
            "frictional sliding",
            MarkerShape::Square,
            "#ff7f0e",
        ),
        (
            Some(FlowRegime::Rolling),
            "rolling",
            MarkerShape::TriangleUp,
            "#2ca02c",
        ),
        (None, "not classified", MarkerShape::Cross, "#7f7f7f"),
    ];
    let mut counts = Vec::new();
    for (regime, name, shape, colour) in kinds {
        let points: Vec<Point> = ctx
            .inputs
            .rows
            .iter()
            .filter(|r| r.regime == regime)
            .map(|r| Point::with_y_se(r.mu_p, r.inertial_number.mean, r.inertial_number.se))
            .collect();
        if points.is_empty() {
            continue;
        }
        counts.push(format!("{} {name}", points.len()));
        p.series.push(Series {
            label: format!("{name} ({})", points.len()),
            style: SeriesStyle::Markers(MarkerStyle {
                shape,
                colour,
                filled: true,
            }),
            points,
        });
    }
    // Regime boundaries μ_p = A I^a (the observe stage's default criterion, analysis::regime),
    // drawn as I = (μ_p/A)^(1/a) over the plotted μ_p range; the axes leave room for the legend.
    let mu_range = super::extent(ctx.inputs.rows.iter().map(|r| r.mu_p), Scale::Log10);
    let i_range = super::extent(
        ctx.inputs.rows.iter().map(|r| r.inertial_number.mean),
        Scale::Log10,
    );
    if let (Some((mlo, mhi)), Some((ilo, ihi))) = (mu_range, i_range) {
        let (mlo, mhi) = (mlo / 3.0, mhi * 3.0);
        p.x = p.x.clone().with_range(mlo, mhi);
        p.y = p.y.clone().with_range(ilo / 2.0, ihi * 30.0);
        let b = RegimeBoundaries::default();
        for (a_pre, a_exp, label) in [
            (
                b.frictionless_prefactor,
                b.frictionless_exponent,
                "frictionless | sliding",
            ),
            (b.rolling_prefactor, b.rolling_exponent, "sliding | rolling"),
        ] {
            if a_pre > 0.0 && a_exp != 0.0 {
                let pts = super::curve(mlo, mhi, Scale::Log10, 60, |m| {
                    (m / a_pre).powf(1.0 / a_exp)
                });
                p.series
                    .push(super::line(label, "#777777", Dash::Dotted, pts));
            }
        }
    }
    let zero = ctx.inputs.rows.iter().filter(|r| r.mu_p <= 0.0).count();
    if zero > 0 {
        p.notes.push(format!(
            "{zero} cases with μ_{{p}} = 0 not shown (log axis)"
        ));
    }
    (p, counts.join(", "))
}

/// Fig. 1: side view and profiles, τ(t), phase diagram.
pub(crate) fn figure_1(ctx: &Context) -> FigureOutput {
    let (c, counts) = phase_diagram_panel(ctx);
    let paper_rolling = ctx
        .paper
        .number("phase_diagram", "rolling_cases")
        .unwrap_or(f64::NAN);
    let mut notes = vec![format!(
        "Regimes as classified by the observe stage: {}; dotted lines: the default boundaries μ_p = A I^a of analysis::regime (A = 1, 10; a = 1/2), an approximate reading of DeGiuli et al. (2016). The paper has {paper_rolling} cases in the rolling regime.",
        if counts.is_empty() { "none".to_string() } else { counts }
    )];
    if let Some(s) = ctx.inputs.tau_series {
        notes.push(format!("τ(t) of case {} (paper: γ̇ ≈ 0.56 1/s).", s.case_id));
    }
    FigureOutput {
        number: 1,
        stem: "fig01_setup".into(),
        figure: Figure {
            id: "fig01".into(),
            title: "Fig. 1 — simulation setup".into(),
            panels: vec![side_view_panel(ctx), profile_panel(ctx), tau_series_panel(ctx), c],
            columns: 2,
        },
        look_for: "(a) A linear mean velocity profile across the gap between the rough walls. (b) τ fluctuates about a \
                   stable mean once the steady state is reached. (c) Most cases lie in the frictionless and \
                   frictional-sliding regimes; the paper has only four in the rolling regime."
            .into(),
        notes,
    }
}
