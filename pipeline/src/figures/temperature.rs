//! Figures 7–8: the dimensionless granular temperature Θ = ρT_g/σ_n against I, the
//! (μ_eff/μ_s)Θ^0.5 collapse against M, and the inverse solid fraction against Θ.

use granrheo_analysis::fits::{label, Group};

use super::svg::{Axis, Dash, Figure, Guide, LegendPos, Panel, Point, Scale};
use super::{
    curve, extent, fit_dash, legend_line, line, param, sci_label, se_sum, Context, FigureOutput,
    OURS_COLOUR,
};

/// Θ at which the paper sees the metastable → liquid-like transition (paper.toml).
fn theta_transition(ctx: &Context) -> f64 {
    ctx.paper
        .number("granular_temperature", "liquid_transition_theta")
        .unwrap_or(1e-2)
}

/// Fig. 7: (a) Θ vs I with Θ ∝ I^ξ per μ_p, (b) (μ_eff/μ_s)Θ^0.5 vs M.
pub(crate) fn figure_7(ctx: &Context) -> FigureOutput {
    let mut a = Panel::new(
        "(a)",
        "Θ(I), Θ ∝ I^{ξ} per μ_{p}",
        Axis::log("I"),
        Axis::log("Θ = ρT_{g}/σ_{n}"),
    );
    let mut b = Panel::new(
        "(b)",
        "(μ_{eff}/μ_{s})Θ^{0.5} against M",
        Axis::log("M"),
        Axis::log("(μ_{eff}/μ_{s})Θ^{0.5}"),
    );
    b.legend = LegendPos::UpperLeft;
    let mut drew_fit = false;
    for g in &ctx.groups {
        let range = extent(g.rows.iter().map(|r| r.inertial_number.mean), Scale::Log10);
        if let (Some(fit), Some((lo, hi))) = (ctx.per_mu_p_fit(Group::Theta, g.mu_p), range) {
            if let Some(f) = fit.curve() {
                a.series.push(line(
                    "",
                    g.style.colour,
                    fit_dash(fit),
                    curve(lo, hi, Scale::Log10, 100, f),
                ));
                drew_fit = true;
            }
        }
    }
    a.series.extend(ctx.all_markers(|_, r| {
        Some(Point::with_se(
            r.inertial_number.mean,
            r.theta.mean,
            r.inertial_number.se,
            r.theta.se,
        ))
    }));
    if drew_fit {
        a.series
            .push(legend_line("Θ = c I^{ξ} fit", OURS_COLOUR, Dash::Solid));
    }
    a.guides.push(Guide {
        value: theta_transition(ctx),
        vertical: false,
        label: "Θ = 10^{−2}".into(),
    });
    a.legend = LegendPos::LowerRight;

    let collapse =
        |g: &super::MuPGroup, r: &granrheo_analysis::case::ObservedCase| -> Option<Point> {
            let (mu_s, mu_s_se) = g.mu_s?;
            let (m, m_se) = ctx.frictional_number(r);
            let sqrt_theta = r.theta.mean.max(0.0).sqrt();
            let y = r.mu_eff.mean / mu_s * sqrt_theta;
            // Relative errors add in quadrature: μ_eff, μ_s, and half of Θ's.
            let rel = se_sum(
                se_sum(r.mu_eff.se / r.mu_eff.mean, mu_s_se / mu_s),
                0.5 * r.theta.se / r.theta.mean,
            );
            Some(Point::with_se(m, y, m_se, y * rel))
        };
    b.series.extend(ctx.all_markers(collapse));
    let m_range = extent(
        ctx.inputs.rows.iter().map(|r| ctx.frictional_number(r).0),
        Scale::Log10,
    );
    let collapse_fit = ctx.fit_labelled(Group::Theta, label::MU_RATIO_THETA_VS_M);
    if let (Some(fit), Some((lo, hi))) = (collapse_fit, m_range) {
        if let Some(f) = fit.curve() {
            let k = param(fit, &["k", "exponent"]).unwrap_or(f64::NAN);
            let label = format!("power law, ours (slope {k:.3})");
            b.series.push(line(
                &label,
                OURS_COLOUR,
                fit_dash(fit),
                curve(lo, hi, Scale::Log10, 100, f),
            ));
        }
    }
    let mut notes = vec![ctx.m_note()];
    if ctx.groups.iter().any(|g| g.mu_s.is_none()) {
        notes.push("Panel (b) omits μ_p values without an Eq. (1) fit (no μ_s).".into());
    }
    ctx.explain_empty(&mut b, true, false);
    FigureOutput {
        number: 7,
        stem: "fig07_granular_temperature".into(),
        figure: Figure {
            id: "fig07".into(),
            title: "Fig. 7 — dimensionless granular temperature Θ".into(),
            panels: vec![a, b],
            columns: 2,
        },
        look_for: "(a) Θ ∝ I^ξ within each μ_p, with ξ ≈ 1 at μ_p = 1e-5 and ξ ≈ 2 at μ_p = 0.4; at fixed I a larger μ_p \
                   gives a smaller Θ, and all data converge on one power law for Θ ≳ 1e-2. (b) (μ_eff/μ_s)Θ^0.5 \
                   against M collapses all μ_p onto about one power law."
            .into(),
        notes,
    }
}

/// Fig. 8: (a) 1/φ_s vs Θ, (b) 1/(φ_J + φ_s − φ_m) vs Θ.
pub(crate) fn figure_8(ctx: &Context) -> FigureOutput {
    let mut a = Panel::new(
        "(a)",
        "1/φ_{s} against Θ",
        Axis::log("Θ"),
        Axis::linear("1/φ_{s}"),
    );
    let mut b = Panel::new(
        "(b)",
        "1/(φ_{J} + φ_{s} − φ_{m}) against Θ",
        Axis::log("Θ"),
        Axis::linear("1/(φ_{J} + φ_{s} − φ_{m})"),
    );
    let phi_j = ctx
        .group_fits(Group::PhiOfM)
        .into_iter()
        .find_map(|f| param(f, &["phi_J"]))
        .unwrap_or(ctx.paper.curves.phi_of_m.phi_J);
    a.series.extend(ctx.all_markers(|_, r| {
        let inv = 1.0 / r.phi_s.mean;
        Some(Point::with_se(
            r.theta.mean,
            inv,
            r.theta.se,
            inv * inv * r.phi_s.se,
        ))
    }));
    b.series.extend(ctx.all_markers(|g, r| {
        let (phi_m, phi_m_se) = g.phi_m?;
        let d = phi_j + r.phi_s.mean - phi_m;
        let inv = 1.0 / d;
        Some(Point::with_se(
            r.theta.mean,
            inv,
            r.theta.se,
            inv * inv * se_sum(r.phi_s.se, phi_m_se),
        ))
    }));
    let t = theta_transition(ctx);
    for p in [&mut a, &mut b] {
        p.guides.push(Guide {
            value: t,
            vertical: true,
            label: "Θ = 10^{−2}".into(),
        });
    }
    // 1/φ_s: one plateau per μ_p (fitted, not reported) and a shared Θ_t: drawn as a guide.
    if let Some(fit) = ctx.fit_labelled(Group::Theta, label::INV_PHI_S_TRANSITION) {
        if let Some(t) = param(fit, &["theta_t"]) {
            a.guides.push(Guide {
                value: t,
                vertical: true,
                label: format!("Θ_{{t}} = {} (ours)", sci_label(t)),
            });
        }
    }
    let theta_range = extent(ctx.inputs.rows.iter().map(|r| r.theta.mean), Scale::Log10);
    if let Some(fit) = ctx.fit_labelled(Group::Theta, label::INV_PHI_TRANSITION) {
        if let (Some(f), Some((lo, hi))) = (fit.curve(), theta_range) {
            b.series.push(line(
                "y_{0}(1 + Θ/Θ_{t})^{k}, ours",
                OURS_COLOUR,
                fit_dash(fit),
                curve(lo, hi, Scale::Log10, 100, f),
            ));
        }
        if let Some(t) = param(fit, &["theta_t"]) {
            b.guides.push(Guide {
                value: t,
                vertical: true,
                label: format!("Θ_{{t}} = {} (ours)", sci_label(t)),
            });
        }
    }
    ctx.explain_empty(&mut b, false, true);
    FigureOutput {
        number: 8,
        stem: "fig08_inverse_solid_fraction".into(),
        figure: Figure {
            id: "fig08".into(),
            title: "Fig. 8 — inverse solid fraction against Θ".into(),
            panels: vec![a, b],
            columns: 2,
        },
        look_for: "(a) 1/φ_s is flat (metastable states, one level per μ_p) for Θ from 1e-6 to about 1e-2 and rises \
                   beyond (liquid-like). (b) Rescaled as 1/(φ_J + φ_s − φ_m) the transition is nearly universal, \
                   at Θ ≈ 1e-2."
            .into(),
        notes: vec![format!("φ_J = {phi_j:.4}; φ_m per μ_p from our φ_s(I) fits.")],
    }
}
