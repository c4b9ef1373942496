//! Figures 9–10: the coordination number Z_c (against φ_s, φ_m − φ_s, I, and Z_cΘ^0.5 against M,
//! with the φ_NR and φ_s/φ_m insets) and the contact-force histograms.

use granrheo_analysis::fits::{label, Group};

use super::svg::{Axis, Dash, Figure, Guide, LegendPos, Panel, Point, Scale, Series, SeriesStyle};
use super::{
    curve, extent, fit_dash, line, param, sci_label, se_sum, Context, FigureOutput, Pdf,
    OURS_COLOUR,
};

/// Fig. 9: Z_c against φ_s (inset φ_NR), φ_m − φ_s (inset φ_s/φ_m), I, and Z_cΘ^0.5 against M.
pub(crate) fn figure_9(ctx: &Context) -> FigureOutput {
    let mut a = Panel::new(
        "(a)",
        "Z_{c}(φ_{s})",
        Axis::linear("φ_{s}"),
        Axis::linear("Z_{c}"),
    );
    let mut b = Panel::new(
        "(b)",
        "Z_{c}(φ_{m} − φ_{s})",
        Axis::log("φ_{m} − φ_{s}"),
        Axis::linear("Z_{c}"),
    );
    let mut c = Panel::new("(c)", "Z_{c}(I)", Axis::log("I"), Axis::linear("Z_{c}"));
    let mut d = Panel::new(
        "(d)",
        "Z_{c}Θ^{0.5} against M",
        Axis::log("M"),
        Axis::log("Z_{c}Θ^{0.5}"),
    );
    a.series.extend(ctx.all_markers(|_, r| {
        Some(Point::with_se(
            r.phi_s.mean,
            r.z_c.mean,
            r.phi_s.se,
            r.z_c.se,
        ))
    }));
    a.legend = LegendPos::UpperLeft;
    let mut inset_a = Panel::new("", "", Axis::linear("φ_{NR}"), Axis::linear("Z_{c}"));
    inset_a.series.extend(ctx.all_markers(|_, r| {
        Some(Point::with_se(
            r.phi_nr.mean,
            r.z_c.mean,
            r.phi_nr.se,
            r.z_c.se,
        ))
    }));
    inset_a.legend = LegendPos::Hidden;

    b.series.extend(ctx.all_markers(|g, r| {
        let (phi_m, se) = g.phi_m?;
        Some(Point::with_se(
            phi_m - r.phi_s.mean,
            r.z_c.mean,
            se_sum(r.phi_s.se, se),
            r.z_c.se,
        ))
    }));
    b.legend = LegendPos::LowerLeft;
    let mut inset_b = Panel::new("", "", Axis::linear("φ_{s}/φ_{m}"), Axis::linear("Z_{c}"));
    inset_b.series.extend(ctx.all_markers(|g, r| {
        let (phi_m, _) = g.phi_m?;
        Some(Point::with_y_se(r.phi_s.mean / phi_m, r.z_c.mean, r.z_c.se))
    }));
    inset_b.legend = LegendPos::Hidden;
    b.inset = Some(Box::new(inset_b));

    c.series.extend(ctx.all_markers(|_, r| {
        Some(Point::with_se(
            r.inertial_number.mean,
            r.z_c.mean,
            r.inertial_number.se,
            r.z_c.se,
        ))
    }));
    c.legend = LegendPos::LowerLeft;
    for p in [&mut a, &mut b, &mut c] {
        for (key, label) in [("z_c_limit_mu_p_1e-5", "Z_{c} ≈ 6 (paper, μ_{p} = 10^{−5})")] {
            if let Some(v) = ctx.paper.number("coordination", key) {
                p.guides.push(Guide {
                    value: v,
                    vertical: false,
                    label: label.into(),
                });
            }
        }
        // `z_c_limit_mu_p_0.4` is a dotted TOML key: table `z_c_limit_mu_p_0`, key `4`.
        let limit_04 = ctx
            .paper
            .table
            .get("coordination")
            .and_then(|t| t.get("z_c_limit_mu_p_0"))
            .and_then(|t| t.get("4"))
            .and_then(|v| v.as_float());
        if let Some(v) = limit_04 {
            p.guides.push(Guide {
                value: v,
                vertical: false,
                label: "Z_{c} ≈ 4 (paper, μ_{p} = 0.4)".into(),
            });
        }
    }

    d.series.extend(ctx.all_markers(|_, r| {
        let (m, m_se) = ctx.frictional_number(r);
        let y = r.z_c.mean * r.theta.mean.max(0.0).sqrt();
        let rel = se_sum(r.z_c.se / r.z_c.mean, 0.5 * r.theta.se / r.theta.mean);
        Some(Point::with_se(m, y, m_se, y * rel))
    }));
    let transition = ctx
        .paper
        .number("coordination", "zc_theta_vs_M_transition")
        .unwrap_or(0.1);
    d.guides.push(Guide {
        value: transition,
        vertical: true,
        label: "M ≈ 0.1".into(),
    });
    d.legend = LegendPos::UpperLeft;
    let m_range = extent(
        ctx.inputs.rows.iter().map(|r| ctx.frictional_number(r).0),
        Scale::Log10,
    );
    if let Some(fit) = ctx.fit_labelled(Group::Theta, label::ZC_THETA_VS_M) {
        if let (Some(f), Some((lo, hi))) = (fit.curve(), m_range) {
            let pts = curve(lo, hi, Scale::Log10, 120, f);
            d.series.push(line(
                "broken power law, ours",
                OURS_COLOUR,
                fit_dash(fit),
                pts,
            ));
        }
        if let Some(m_t) = param(fit, &["M_t"]) {
            d.guides.push(Guide {
                value: m_t,
                vertical: true,
                label: format!("M_{{t}} = {} (ours)", sci_label(m_t)),
            });
        }
    }
    // The Z_c(φ) collapse measure: one quadratic through every case, against φ_s and φ_NR.
    let mut notes = vec![ctx.m_note()];
    for (label, panel) in [
        (label::ZC_VS_PHI_S, &mut a),
        (label::ZC_VS_PHI_NR, &mut inset_a),
    ] {
        let Some(fit) = ctx.fit_labelled(Group::Theta, label) else {
            continue;
        };
        let xs = panel
            .series
            .iter()
            .flat_map(|s| s.points.iter().map(|p| p.x))
            .collect::<Vec<_>>();
        if let (Some(f), Some((lo, hi))) = (fit.curve(), extent(xs, Scale::Linear)) {
            panel.series.push(line(
                "",
                OURS_COLOUR,
                fit_dash(fit),
                curve(lo, hi, Scale::Linear, 80, f),
            ));
        }
        notes.push(format!(
            "{label}: one quadratic through all cases, reduced χ² = {:.3}",
            fit.reduced_chi2
        ));
    }
    a.inset = Some(Box::new(inset_a));
    ctx.explain_empty(&mut b, false, true);
    FigureOutput {
        number: 9,
        stem: "fig09_coordination".into(),
        figure: Figure {
            id: "fig09".into(),
            title: "Fig. 9 — coordination number Z_{c}".into(),
            panels: vec![a, b, c, d],
            columns: 2,
        },
        look_for: "(a, b) Z_c → 0 at small φ_s (collisional, gas-like) and plateaus as φ_s → φ_m at a level set by μ_p: \
                   ≈ 6 for μ_p = 1e-5, ≈ 4 for μ_p = 0.4. Inset (a): Z_c against φ_NR (spheres with ≥ 3 contacts) \
                   collapses all μ_p. (c) Z_c plateaus at μ_p-dependent levels as I decreases. (d) Z_cΘ^0.5 against \
                   M collapses all data with a transition near M ≈ 0.1."
            .into(),
        notes,
    }
}

/// One histogram case per μ_p: the one whose loading is closest (in log σ_n + log γ̇) to the
/// paper's Fig. 10 loading (paper.toml `setup.fig10_pressure`, `setup.fig10_shear_rate`); ties go
/// to the smaller case id. Ordered by μ_p.
pub(crate) fn selected_histograms<'a>(ctx: &Context<'a>) -> Vec<&'a super::CaseHistograms> {
    let sigma_ref = ctx.paper.number("setup", "fig10_pressure").unwrap_or(100.0);
    let rate_ref = ctx
        .paper
        .number("setup", "fig10_shear_rate")
        .unwrap_or(5.7e-3);
    super::nearest_case_per_mu_p(
        ctx.inputs.histograms,
        |h| (h.mu_p, &h.case_id),
        |h| (h.sigma_n_pa / sigma_ref).ln().abs() + (h.shear_rate_per_s / rate_ref).ln().abs(),
    )
}

/// One histogram panel: a line with markers per case, coloured by its μ_p.
fn histogram_panel(
    ctx: &Context,
    tag: &str,
    title: &str,
    x_label: &str,
    pick: fn(&super::CaseHistograms) -> &Pdf,
) -> Panel {
    let mut p = Panel::new(tag, title, Axis::linear(x_label), Axis::log("PDF"));
    p.legend = LegendPos::UpperRight;
    let cases = selected_histograms(ctx);
    for h in cases {
        let pdf = pick(h);
        let points: Vec<Point> = pdf
            .centres
            .iter()
            .zip(&pdf.densities)
            .filter(|(_, d)| **d > 0.0)
            .map(|(x, d)| Point::new(*x, *d))
            .collect();
        let style = ctx.style_of(h.mu_p);
        p.series.push(Series {
            label: String::new(),
            style: SeriesStyle::Line {
                colour: style.colour,
                dash: Dash::Solid,
                width: 1.0,
            },
            points: points.clone(),
        });
        p.series.push(Series {
            label: format!("μ_{{p}} = {}", sci_label(h.mu_p)),
            style: SeriesStyle::Markers(style),
            points,
        });
    }
    if ctx.inputs.histograms.is_empty() {
        p.notes
            .push("no data: no contact-force histograms were recorded for this campaign".into());
    }
    // The y range follows the bins away from f → 0 (beyond 2 % of the largest centre): near zero,
    // logarithmic bins resolve densities many decades above the exponential tail the panel is
    // about. Those few bins are clipped at the top.
    let pts: Vec<(f64, f64)> = p
        .series
        .iter()
        .flat_map(|s| s.points.iter().map(|q| (q.x, q.y)))
        .collect();
    let x_max = pts.iter().map(|q| q.0).fold(0.0, f64::max);
    let tail: Vec<f64> = pts
        .iter()
        .filter(|q| q.0 >= 0.02 * x_max)
        .map(|q| q.1)
        .collect();
    let (lo, hi) = tail.iter().fold((f64::INFINITY, 0.0f64), |(lo, hi), &y| {
        (lo.min(y), hi.max(y))
    });
    if lo.is_finite() && hi > lo {
        p.y = p.y.clone().with_range(lo / 1.5, hi * 1.5);
        if pts.iter().any(|q| q.1 > hi * 1.5) {
            p.notes
                .push("bins at f → 0 above the range are clipped".into());
        }
    }
    p
}

/// Fig. 10: force PDFs normalised by their means (a–c) and by ⟨m_p⟩g (d–f).
pub(crate) fn figure_10(ctx: &Context) -> FigureOutput {
    let panels = vec![
        histogram_panel(ctx, "(a)", "total, by mean", "f/⟨f⟩", |h| {
            &h.total_by_mean
        }),
        histogram_panel(ctx, "(b)", "normal, by mean", "f_{n}/⟨f_{n}⟩", |h| {
            &h.normal_by_mean
        }),
        histogram_panel(
            ctx,
            "(c)",
            "tangential, by mean",
            "f_{t}/⟨f_{t}⟩",
            |h| &h.tangential_by_mean,
        ),
        histogram_panel(ctx, "(d)", "total, by weight", "f/⟨m_{p}⟩g", |h| {
            &h.total_by_weight
        }),
        histogram_panel(ctx, "(e)", "normal, by weight", "f_{n}/⟨m_{p}⟩g", |h| {
            &h.normal_by_weight
        }),
        histogram_panel(
            ctx,
            "(f)",
            "tangential, by weight",
            "f_{t}/⟨m_{p}⟩g",
            |h| &h.tangential_by_weight,
        ),
    ];
    let mut notes = Vec::new();
    let chosen = selected_histograms(ctx);
    let conditions: Vec<String> = chosen
        .iter()
        .map(|h| {
            format!(
                "{} (μ_p = {}): σ_n = {:.4} Pa, γ̇ = {:.4e} 1/s",
                h.case_id,
                sci_label(h.mu_p),
                h.sigma_n_pa,
                h.shear_rate_per_s
            )
        })
        .collect();
    if !conditions.is_empty() {
        notes.push(format!(
            "One case per μ_p, the closest to the paper's loading (σ_n = 100 Pa, γ̇ ≈ 5.7e-3 1/s): {}.",
            conditions.join("; ")
        ));
    }
    let rates: Vec<String> = ctx
        .groups
        .iter()
        .flat_map(|g| g.rows.iter())
        .filter(|r| r.force_tail_rate.is_finite())
        .map(|r| format!("{}: {:.3}", r.case_id, r.force_tail_rate))
        .collect();
    if !rates.is_empty() {
        notes.push(format!(
            "Exponential tail rate of P(f/⟨f⟩) per case: {}.",
            rates.join(", ")
        ));
    }
    FigureOutput {
        number: 10,
        stem: "fig10_force_histograms".into(),
        figure: Figure {
            id: "fig10".into(),
            title: "Fig. 10 — contact-force histograms".into(),
            panels,
            columns: 3,
        },
        look_for: "(a–c) The PDFs of f/⟨f⟩, f_n/⟨f_n⟩ and f_t/⟨f_t⟩ hardly depend on μ_p and all decay exponentially; \
                   smaller μ_p gives slightly more forces above 5⟨f⟩. (d–f) Normalised by ⟨m_p⟩g, the f_t histogram \
                   moves right as μ_p grows from 1e-5 to 0.4, while the slopes of the f and f_n histograms first \
                   increase, then decrease."
            .into(),
        notes,
    }
}
