//! Figures 2–6: μ_eff(I) and φ_s(I) per μ_p (Eq. 1, φ_s(I)), μ_s(μ_p) and φ_m(μ_p) (Eqs. 3–4),
//! the collapse with the frictional number M (Eqs. 6–8), and the effective viscosity (Eq. 9).

use granrheo_analysis::fits::{label, Group, Model};
use granrheo_analysis::models;

use super::svg::{Axis, Dash, Figure, Guide, LegendPos, Panel, Point, Scale};
use super::{
    count_non_positive, curve, extent, fit_dash, legend_line, line, se_sum, Context, FigureOutput,
    OURS_COLOUR, PAPER_COLOUR,
};

/// Fig. 2: (a) μ_eff vs I, (b) φ_s vs I, (c) μ_eff vs φ_s.
pub(crate) fn figure_2(ctx: &Context) -> FigureOutput {
    let mut a = Panel::new(
        "(a)",
        "μ_{eff}(I), Eq. (1) per μ_{p}",
        Axis::log("I"),
        Axis::linear("μ_{eff}"),
    );
    let mut b = Panel::new(
        "(b)",
        "φ_{s}(I) per μ_{p}",
        Axis::log("I"),
        Axis::linear("φ_{s}"),
    );
    let mut c = Panel::new(
        "(c)",
        "μ_{eff}(φ_{s})",
        Axis::linear("φ_{s}"),
        Axis::linear("μ_{eff}"),
    );
    b.legend = LegendPos::LowerLeft;
    c.legend = LegendPos::UpperRight;
    for g in &ctx.groups {
        let i_range = extent(g.rows.iter().map(|r| r.inertial_number.mean), Scale::Log10);
        if let (Some(fit), Some((lo, hi))) = (ctx.mu_s_fit(g.mu_p), i_range) {
            if let Some(f) = fit.curve() {
                let pts = curve(lo, hi, Scale::Log10, 120, f);
                a.series.push(line("", g.style.colour, fit_dash(fit), pts));
            }
        }
        if let (Some(fit), Some((lo, hi))) = (ctx.phi_m_fit(g.mu_p), i_range) {
            if let Some(f) = fit.curve() {
                let pts = curve(lo, hi, Scale::Log10, 120, f);
                b.series.push(line("", g.style.colour, fit_dash(fit), pts));
            }
        }
    }
    a.series.extend(ctx.all_markers(|_, r| {
        Some(Point::with_se(
            r.inertial_number.mean,
            r.mu_eff.mean,
            r.inertial_number.se,
            r.mu_eff.se,
        ))
    }));
    if a.series.iter().any(|s| !s.is_markers()) {
        a.series
            .push(legend_line("Eq. (1) fit", OURS_COLOUR, Dash::Solid));
    }
    b.series.extend(ctx.all_markers(|_, r| {
        Some(Point::with_se(
            r.inertial_number.mean,
            r.phi_s.mean,
            r.inertial_number.se,
            r.phi_s.se,
        ))
    }));
    if b.series.iter().any(|s| !s.is_markers()) {
        b.series.push(legend_line(
            "φ_{m}/(1 + β_{φ}I^{α}) fit",
            OURS_COLOUR,
            Dash::Solid,
        ));
    }
    c.series.extend(ctx.all_markers(|_, r| {
        Some(Point::with_se(
            r.phi_s.mean,
            r.mu_eff.mean,
            r.phi_s.se,
            r.mu_eff.se,
        ))
    }));
    let mut notes = vec!["I from the nominal shear rate U_w/H.".to_string()];
    if ctx.any_untrusted() {
        notes.push("Open markers: cases whose block means still drift (not trusted).".to_string());
    }
    FigureOutput {
        number: 2,
        stem: "fig02_mu_phi_of_I".into(),
        figure: Figure {
            id: "fig02".into(),
            title: "Fig. 2 — μ_{eff}(I), φ_{s}(I) and μ_{eff}(φ_{s})".into(),
            panels: vec![a, b, c],
            columns: 3,
        },
        look_for: "(a) For each μ_p the points collapse on one Eq. (1) curve; for μ_p ≤ 1e-3 μ_eff rises \
                   from about 0.12 to 0.38 as I goes from 8e-4 to 0.66 and starts rising once I > 1e-3; for \
                   μ_p = 0.4 μ_eff → 0.36 as I → 0, stays flat until I ≈ 0.05 and reaches ≈ 0.6 near I = 1. \
                   (b) Each μ_p collapses on its own φ_s(I) curve, shifted down as μ_p grows. (c) μ_eff(φ_s) \
                   is nearly universal, except μ_p ≤ 0.1 with φ_s < 0.55."
            .into(),
        notes,
    }
}

/// Fig. 3: (a) μ_eff − μ_s vs I, (b) μ_s vs μ_p with Eq. (3).
pub(crate) fn figure_3(ctx: &Context) -> FigureOutput {
    let mut a = Panel::new(
        "(a)",
        "μ_{eff} − μ_{s}",
        Axis::log("I"),
        Axis::log("μ_{eff} − μ_{s}"),
    );
    let mut b = Panel::new(
        "(b)",
        "μ_{s}(μ_{p}), Eq. (3)",
        Axis::log("μ_{p}"),
        Axis::linear("μ_{s}"),
    );
    let mut excess = Vec::new();
    a.series.extend(ctx.all_markers(|g, r| {
        let (mu_s, mu_s_se) = g.mu_s?;
        Some(Point::with_se(
            r.inertial_number.mean,
            r.mu_eff.mean - mu_s,
            r.inertial_number.se,
            se_sum(r.mu_eff.se, mu_s_se),
        ))
    }));
    for g in &ctx.groups {
        if let Some((mu_s, _)) = g.mu_s {
            excess.extend(g.rows.iter().map(|r| r.mu_eff.mean - mu_s));
        }
    }
    let mut notes = Vec::new();
    let hidden = count_non_positive(excess.iter().copied());
    if hidden > 0 {
        a.notes.push(format!(
            "{hidden} points with μ_{{eff}} ≤ μ_{{s}} not shown (log axis)"
        ));
    }
    let missing: Vec<String> = ctx
        .groups
        .iter()
        .filter(|g| g.mu_s.is_none())
        .map(|g| super::sci_label(g.mu_p))
        .collect();
    if !missing.is_empty() {
        notes.push(format!(
            "No Eq. (1) fit (hence no μ_s) for μ_p = {}.",
            missing.join(", ")
        ));
    }
    mu_s_panel(ctx, &mut b);
    if ctx.any_untrusted() {
        notes.push("Open markers: cases not trusted by the observe stage.".to_string());
    }
    ctx.explain_empty(&mut a, true, false);
    ctx.explain_empty(&mut b, true, false);
    FigureOutput {
        number: 3,
        stem: "fig03_mu_s_of_mu_p".into(),
        figure: Figure {
            id: "fig03".into(),
            title: "Fig. 3 — μ_{eff} − μ_{s} against I, and μ_{s}(μ_{p})".into(),
            panels: vec![a, b],
            columns: 2,
        },
        look_for: "(a) Subtracting μ_s does not collapse the data: small-μ_p systems start rising at smaller I. \
                   (b) μ_s barely changes for μ_p ≤ 1e-3 and rises quickly above; Eq. (3) with μ_c ≈ 0.13, \
                   Δμ ≈ 0.28, μ_0 ≈ 0.1 (R² ≈ 0.998) gives μ_s → 0.41 as μ_p → ∞."
            .into(),
        notes,
    }
}

/// μ_s per μ_p (from the Eq. 1 fits) with our Eq. (3) fits and the paper's curve.
fn mu_s_panel(ctx: &Context, b: &mut Panel) {
    let mu_p_range = extent(ctx.groups.iter().map(|g| g.mu_p), Scale::Log10)
        .map(|(lo, hi)| (lo / 3.0, hi * 3.0));
    if let Some((lo, hi)) = mu_p_range {
        let styles = [(OURS_COLOUR, 0usize), ("#555555", 1)];
        for (k, fit) in ctx
            .group_fits(Group::MuSOfMuP)
            .into_iter()
            .take(styles.len())
            .enumerate()
        {
            if let Some(f) = fit.curve() {
                let label = if fit.label.is_empty() {
                    "Eq. (3), ours".to_string()
                } else {
                    format!("Eq. (3), ours ({})", fit.label)
                };
                let pts = curve(lo, hi, Scale::Log10, 150, f);
                b.series.push(line(&label, styles[k].0, fit_dash(fit), pts));
            }
        }
        let p = ctx.paper.curves.mu_s_of_mu_p;
        let pts = curve(lo, hi, Scale::Log10, 150, |m| {
            models::mu_s_of_mu_p(m, p.mu_c, p.delta_mu, p.mu_0)
        });
        b.series
            .push(line("Eq. (3), paper", PAPER_COLOUR, Dash::Dashed, pts));
    }
    for g in &ctx.groups {
        if let Some((mu_s, se)) = g.mu_s {
            b.series.push(super::svg::Series {
                label: g.label.clone(),
                style: super::svg::SeriesStyle::Markers(g.style),
                points: vec![Point::with_y_se(g.mu_p, mu_s, se)],
            });
        }
    }
    b.guides.push(Guide {
        value: ctx.paper.curves.mu_s_of_mu_p.mu_c + ctx.paper.curves.mu_s_of_mu_p.delta_mu,
        vertical: false,
        label: "μ_{c} + Δμ (paper)".into(),
    });
}

/// Fig. 4: (a) φ_m − φ_s vs I, (b) φ_m vs μ_p with Eq. (4).
pub(crate) fn figure_4(ctx: &Context) -> FigureOutput {
    let mut a = Panel::new(
        "(a)",
        "φ_{m} − φ_{s}",
        Axis::log("I"),
        Axis::log("φ_{m} − φ_{s}"),
    );
    let mut b = Panel::new(
        "(b)",
        "φ_{m}(μ_{p}), Eq. (4)",
        Axis::log("μ_{p}"),
        Axis::linear("φ_{m}"),
    );
    b.legend = LegendPos::LowerLeft;
    a.series.extend(ctx.all_markers(|g, r| {
        let (phi_m, se) = g.phi_m?;
        Some(Point::with_se(
            r.inertial_number.mean,
            phi_m - r.phi_s.mean,
            r.inertial_number.se,
            se_sum(r.phi_s.se, se),
        ))
    }));
    let deficits = ctx
        .groups
        .iter()
        .filter_map(|g| g.phi_m.map(|(m, _)| (m, g)))
        .flat_map(|(m, g)| g.rows.iter().map(move |r| m - r.phi_s.mean));
    let hidden = count_non_positive(deficits);
    if hidden > 0 {
        a.notes.push(format!(
            "{hidden} points with φ_{{s}} ≥ φ_{{m}} not shown (log axis)"
        ));
    }
    let mu_p_range = extent(ctx.groups.iter().map(|g| g.mu_p), Scale::Log10)
        .map(|(lo, hi)| (lo / 3.0, hi * 3.0));
    if let Some((lo, hi)) = mu_p_range {
        let styles = [OURS_COLOUR, "#555555"];
        for (k, fit) in ctx
            .group_fits(Group::PhiMOfMuP)
            .into_iter()
            .take(styles.len())
            .enumerate()
        {
            if let Some(f) = fit.curve() {
                let label = if fit.label.is_empty() {
                    "Eq. (4), ours".to_string()
                } else {
                    format!("Eq. (4), ours ({})", fit.label)
                };
                let pts = curve(lo, hi, Scale::Log10, 150, f);
                b.series.push(line(&label, styles[k], fit_dash(fit), pts));
            }
        }
        let p = ctx.paper.curves.phi_m_of_mu_p;
        let pts = curve(lo, hi, Scale::Log10, 150, |m| {
            models::phi_m_of_mu_p(m, p.phi_1, p.delta_phi, p.mu_0)
        });
        b.series
            .push(line("Eq. (4), paper", PAPER_COLOUR, Dash::Dashed, pts));
    }
    for g in &ctx.groups {
        if let Some((phi_m, se)) = g.phi_m {
            b.series.push(super::svg::Series {
                label: g.label.clone(),
                style: super::svg::SeriesStyle::Markers(g.style),
                points: vec![Point::with_y_se(g.mu_p, phi_m, se)],
            });
        }
    }
    let p = ctx.paper.curves.phi_m_of_mu_p;
    b.guides.push(Guide {
        value: p.phi_rcp,
        vertical: false,
        label: "φ_{RCP}".into(),
    });
    b.guides.push(Guide {
        value: p.phi_rlp,
        vertical: false,
        label: "φ_{RLP}".into(),
    });
    let mut notes = Vec::new();
    let missing: Vec<String> = ctx
        .groups
        .iter()
        .filter(|g| g.phi_m.is_none())
        .map(|g| super::sci_label(g.mu_p))
        .collect();
    if !missing.is_empty() {
        notes.push(format!(
            "No φ_s(I) fit (hence no φ_m) for μ_p = {}.",
            missing.join(", ")
        ));
    }
    ctx.explain_empty(&mut a, false, true);
    ctx.explain_empty(&mut b, false, true);
    FigureOutput {
        number: 4,
        stem: "fig04_phi_m_of_mu_p".into(),
        figure: Figure {
            id: "fig04".into(),
            title: "Fig. 4 — φ_{m} − φ_{s} against I, and φ_{m}(μ_{p})".into(),
            panels: vec![a, b],
            columns: 2,
        },
        look_for: "(a) Subtracting φ_m does not collapse the data. (b) φ_m falls as μ_p grows, between \
                   φ_RLP ≈ 0.54 and φ_RCP ≈ 0.636; Eq. (4) with φ_1 ≈ 0.625, Δφ ≈ 0.048 and the μ_0 ≈ 0.1 of \
                   Eq. (3) fits it."
            .into(),
        notes,
    }
}

/// Fig. 5: (a) μ_eff − μ_s vs M with Eq. (8a), (b) φ_m − φ_s vs M with Eq. (8b).
pub(crate) fn figure_5(ctx: &Context) -> FigureOutput {
    let mut a = Panel::new(
        "(a)",
        "μ_{eff} − μ_{s}, Eq. (8a)",
        Axis::log("M"),
        Axis::log("μ_{eff} − μ_{s}"),
    );
    let mut b = Panel::new(
        "(b)",
        "φ_{m} − φ_{s}, Eq. (8b)",
        Axis::log("M"),
        Axis::log("φ_{m} − φ_{s}"),
    );
    a.series.extend(ctx.all_markers(|g, r| {
        let (mu_s, se) = g.mu_s?;
        let (m, m_se) = ctx.frictional_number(r);
        Some(Point::with_se(
            m,
            r.mu_eff.mean - mu_s,
            m_se,
            se_sum(r.mu_eff.se, se),
        ))
    }));
    b.series.extend(ctx.all_markers(|g, r| {
        let (phi_m, se) = g.phi_m?;
        let (m, m_se) = ctx.frictional_number(r);
        Some(Point::with_se(
            m,
            phi_m - r.phi_s.mean,
            m_se,
            se_sum(r.phi_s.se, se),
        ))
    }));
    let m_range = extent(
        ctx.inputs.rows.iter().map(|r| ctx.frictional_number(r).0),
        Scale::Log10,
    );
    if let Some((lo, hi)) = m_range {
        // Our Eq. 8 fits made with the same M as the axis: `best_M` when M uses our β, else
        // `paper_M`.
        let m_label = if ctx.m_is_ours() {
            label::BEST_M
        } else {
            label::PAPER_M
        };
        let on_axis = |group: Group| {
            ctx.group_fits(group)
                .into_iter()
                .find(|f| f.label == m_label || f.label.is_empty())
        };
        if let Some(fit) = on_axis(Group::MuOfM) {
            if let Some(f) = fit.curve() {
                let pts = curve(lo, hi, Scale::Log10, 150, f);
                a.series
                    .push(line("Eq. (8a), ours", OURS_COLOUR, fit_dash(fit), pts));
            }
        }
        let p = ctx.paper.curves.mu_of_m;
        let pts = curve(lo, hi, Scale::Log10, 150, |m| {
            models::mu_excess_of_m(m, p.delta_mu_m, p.M0)
        });
        a.series
            .push(line("Eq. (8a), paper", PAPER_COLOUR, Dash::Dashed, pts));
        if let Some(fit) = on_axis(Group::PhiOfM) {
            if let Some(f) = fit.curve() {
                let pts = curve(lo, hi, Scale::Log10, 150, f);
                b.series
                    .push(line("Eq. (8b), ours", OURS_COLOUR, fit_dash(fit), pts));
            }
        }
        let p = ctx.paper.curves.phi_of_m;
        let pts = curve(lo, hi, Scale::Log10, 150, |m| {
            models::phi_deficit_of_m(m, p.phi_J, p.beta_phi, p.alpha)
        });
        b.series
            .push(line("Eq. (8b), paper", PAPER_COLOUR, Dash::Dashed, pts));
    }
    let scatter = ctx.paper.curves.mu_of_m.scatter_above_M;
    for panel in [&mut a, &mut b] {
        panel.guides.push(Guide {
            value: scatter,
            vertical: true,
            label: format!("M = {scatter}"),
        });
    }
    ctx.explain_empty(&mut a, true, false);
    ctx.explain_empty(&mut b, false, true);
    FigureOutput {
        number: 5,
        stem: "fig05_frictional_number".into(),
        figure: Figure {
            id: "fig05".into(),
            title: "Fig. 5 — collapse with the frictional number M".into(),
            panels: vec![a, b],
            columns: 2,
        },
        look_for: "With M = I/√(μ_fl + βμ_p) (paper: μ_fl ≈ 0.1, β ≈ 3.5) both μ_eff − μ_s and φ_m − φ_s collapse \
                   far better than against I, following Eq. (8a) (Δμ_m ≈ 0.35, M_0 ≈ 0.45) and Eq. (8b) \
                   (φ_J = 0.634, β_φ ≈ 0.12, α ≈ 0.7); above M ≈ 0.2 the points scatter (gas-like regime)."
            .into(),
        notes: vec![ctx.m_note()],
    }
}

/// Fig. 6: (a) η_eff = τ/γ̇ vs φ_s, (b) the dimensionless η* = μ_eff/I vs φ_s/φ_m with Eq. (9).
///
/// Panel (b) shows η* = τ/(γ̇ d̄ √(ρσ_n)) = μ_eff/I, the quantity the fit stage fits Eq. (9) to
/// (the paper's prefactor 0.08 has no stated unit; η_eff in Pa·s depends on σ_n and d̄).
pub(crate) fn figure_6(ctx: &Context) -> FigureOutput {
    let mut a = Panel::new(
        "(a)",
        "η_{eff}(φ_{s})",
        Axis::linear("φ_{s}"),
        Axis::log("η_{eff} = τ/γ̇ (Pa·s)"),
    );
    let mut b = Panel::new(
        "(b)",
        "η*(φ_{s}/φ_{m}), Eq. (9)",
        Axis::linear("φ_{s}/φ_{m}"),
        Axis::log("η* = μ_{eff}/I"),
    );
    b.legend = LegendPos::UpperLeft;
    a.series.extend(ctx.all_markers(|_, r| {
        Some(Point::with_se(
            r.phi_s.mean,
            r.eta_eff_pa_s.mean,
            r.phi_s.se,
            r.eta_eff_pa_s.se,
        ))
    }));
    b.series.extend(ctx.all_markers(|g, r| {
        let (phi_m, phi_m_se) = g.phi_m?;
        let ratio = r.phi_s.mean / phi_m;
        let ratio_se = ratio * se_sum(r.phi_s.se / r.phi_s.mean, phi_m_se / phi_m);
        let eta = models::dimensionless_viscosity(r.mu_eff.mean, r.inertial_number.mean);
        let rel = se_sum(
            r.mu_eff.se / r.mu_eff.mean,
            r.inertial_number.se / r.inertial_number.mean,
        );
        Some(Point::with_se(ratio, eta, ratio_se, eta * rel))
    }));
    let ratios: Vec<f64> = ctx
        .groups
        .iter()
        .filter_map(|g| g.phi_m.map(|(m, _)| (m, g)))
        .flat_map(|(m, g)| g.rows.iter().map(move |r| r.phi_s.mean / m))
        .collect();
    let mut notes = vec!["φ_m per μ_p from our φ_s(I) fits.".to_string()];
    if let Some((lo, hi)) = extent(ratios.iter().copied(), Scale::Linear) {
        for fit in ctx.group_fits(Group::Viscosity) {
            let (Some(f), Some(zeta)) = (fit.curve(), fit.param("zeta")) else {
                continue;
            };
            match fit.model {
                Some(Model::ViscosityDiverging) => {
                    let pts = curve(lo, hi.min(0.999), Scale::Linear, 150, f);
                    let label = format!("A(1 − φ_{{s}}/φ_{{m}})^{{−ζ}}, ours (ζ = {zeta:.3})");
                    b.series.push(line(&label, "#555555", fit_dash(fit), pts));
                }
                Some(Model::ViscosityPrinted) => {
                    let pts = curve(lo, hi, Scale::Linear, 150, f);
                    let label = format!("A(1 + φ_{{s}}/φ_{{m}})^{{−ζ}}, ours (ζ = {zeta:.3})");
                    b.series.push(line(&label, OURS_COLOUR, fit_dash(fit), pts));
                }
                _ => {}
            }
        }
        let p = ctx.paper.curves.viscosity;
        let pts = curve(lo, hi, Scale::Linear, 150, |x| {
            models::viscosity_printed(x, p.prefactor, p.zeta)
        });
        // Markers set the axis range; say so when the paper's printed curve falls outside it.
        let marker_min = b
            .series
            .iter()
            .filter(|s| s.is_markers())
            .flat_map(|s| s.points.iter().map(|p| p.y))
            .filter(|y| y.is_finite() && *y > 0.0)
            .fold(f64::INFINITY, f64::min);
        let paper_max = pts.iter().map(|p| p.y).fold(f64::NEG_INFINITY, f64::max);
        if paper_max < marker_min {
            b.notes.push(format!(
                "paper's printed curve (η* ≤ {paper_max:.3}) lies below this range"
            ));
        }
        b.series.push(line(
            "0.08(1 + φ_{s}/φ_{m})^{−1.25}, paper",
            PAPER_COLOUR,
            Dash::Dashed,
            pts,
        ));
    }
    if let Some(v) = ctx.fits().find(Group::Viscosity, label::VERDICT) {
        notes.push(format!("Fit stage's verdict: {}.", v.equation));
    }
    ctx.explain_empty(&mut b, false, true);
    FigureOutput {
        number: 6,
        stem: "fig06_viscosity".into(),
        figure: Figure {
            id: "fig06".into(),
            title: "Fig. 6 — effective viscosity".into(),
            panels: vec![a, b],
            columns: 2,
        },
        look_for: "(a) η_eff grows steeply with φ_s and heads to infinity at a different φ_s for each μ_p. (b) Against \
                   φ_s/φ_m the data collapse on one curve. The paper prints η_eff = 0.08(1 + φ_s/φ_m)^(−1.25), which \
                   cannot diverge; the diverging form (1 − φ_s/φ_m)^(−ζ) is fitted too — see which one follows the points."
            .into(),
        notes,
    }
}
