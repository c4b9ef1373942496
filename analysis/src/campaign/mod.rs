//! The fit stage: every equation of the paper refitted to a campaign's per-case rows.
//!
//! [`campaign_fits`] reads the observe stage's [`ObservedCase`] rows and returns a
//! [`CampaignFits`] whose groups are the section names of `analysis/paper_reference.toml`
//! (`mu_of_I`, `phi_of_I`, `mu_s_of_mu_p`, `phi_m_of_mu_p`, `frictional_number`, `mu_of_M`,
//! `phi_of_M`, `viscosity`, `theta`) plus an `input` group that counts the rows used.
//!
//! Choices (each one is also written into the fit's equation or status text):
//! - Rows with `trusted == false` are excluded, and so is a row for a fit whose inputs are not
//!   finite (μ_p ≤ 0, I ≤ 0, NaN means). The counts are in the `input` group.
//! - I is the nominal U_w/H inertial number unless [`CampaignFitSettings::inertial_number`] says
//!   bulk.
//! - Weights are 1/se² of the fitted quantity when every point has a positive finite se;
//!   otherwise the fit is unweighted (said in its status). Standard errors are
//!   [`LmFit::se_conservative`] for weighted fits (absolute, inflated by √χ²_ν when the model
//!   misfits beyond the quoted errors) and [`LmFit::se_scaled`] for unweighted ones.
//! - R² is the ordinary (unweighted) coefficient of determination, comparable to the paper's (for
//!   a fit done in log space it is the R² of ln y).
//! - Group `theta` gathers the fits of the paper's granular-temperature and coordination sections
//!   (paper.toml `granular_temperature`, `coordination`), whose paper values it attaches.
//! - Output order: `input`, then the groups in the order above, per-μ_p fits by ascending μ_p.
//! - Bounds keep parameters physical: transition scales (I_0, μ_0, M_0, Θ_t) > 0, amplitudes
//!   (Δμ, Δφ, Δμ_m, β_φ, β) ≥ 0, solid fractions in [0, 1], exponents within ±20. A parameter
//!   that ends on a bound is named in the status.
//! - μ_s(μ_p) and φ_m(μ_p) used downstream (Eqs. 3, 4, 8, 9, Θ) are the per-μ_p fits of Eq. 1 and
//!   of φ_s(I) (α free when the μ_p has enough points and that fit converged, else α = 1).
//! - Frictional number: with M_0 free, Eq. 8a depends on μ_fl and β only through
//!   M_0√(μ_fl + βμ_p), so only β/μ_fl is identifiable; μ_fl is held at
//!   [`CampaignFitSettings::mu_fl`] (the paper's 0.1) and β is fitted. The collapse measure is the
//!   reduced χ² of a single Eq. 8a curve through every case (μ_eff − μ_s against M, weights from
//!   se(μ_eff)). By default the per-μ_p μ_s are refitted jointly with that curve
//!   ([`CampaignFitSettings::joint_offsets`]), so their uncertainty enters the errors of β, M_0
//!   and Δμ_m (holding them at the Eq. 1 values, the paper's two-step way, under-states those
//!   errors by ~1.5× on synthetic campaigns); the same holds for φ_m in Eq. 8b.
//! - Viscosity: η* = τ/(γ̇ d̄ √(ρσ_n)) = μ_eff/I (dimensionless; η_eff = τ/γ̇ in Pa·s divided by the
//!   inertial scale d̄√(ρσ_n)), fitted in log space (ln η* is linear in ln A and ζ for both forms),
//!   against φ_s/φ_m with φ_m from the per-μ_p φ_s(I) fit. Both forms are fitted on the cases with
//!   φ_s/φ_m < 1 (where the diverging form is defined); the verdict compares their reduced χ².
//! - Θ fits are in log space (power laws): Θ = c I^ξ per μ_p; (μ_eff/μ_s)Θ^0.5 = c M^k;
//!   Z_cΘ^0.5 against M as a smoothly broken power law with transition M_t;
//!   1/(φ_J + φ_s − φ_m) = y_0(1 + Θ/Θ_t)^k for the metastable-to-liquid transition Θ_t; the
//!   Z_c(φ_NR) collapse is measured by the reduced χ² of one quadratic through all cases,
//!   reported beside the same measure for Z_c(φ_s).

mod common;
mod friction;
mod frictional_number;
mod per_mu_p;
mod theta;
mod viscosity;

use crate::case::{Estimate, ObservedCase};
use crate::fit::LmOptions;
use crate::fits::{label, mu_p_label, same_mu_p, CampaignFits, EquationFit, FitStatus, Group};
pub use crate::paper::PaperValues;

use common::{finite, measure, skipped};
use friction::fit_eq3_eq4;
use frictional_number::{fit_frictional_number, fit_of_m, Eq8};
use per_mu_p::{fit_mu_of_i, fit_phi_of_i, EQ1, EQ_PHI_I};
use theta::fit_theta;
use viscosity::fit_viscosity;

/// Which inertial number the fits use.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum InertialNumberSource {
    /// I from the nominal shear rate U_w/H (the paper's).
    Nominal,
    /// I from the bulk velocity-profile slope.
    Bulk,
}

/// Settings of the fit stage.
#[derive(Clone, Debug, PartialEq)]
pub struct CampaignFitSettings {
    /// Which I the fits use.
    pub inertial_number: InertialNumberSource,
    /// Levenberg–Marquardt options.
    pub lm: LmOptions,
    /// Fewest points for a per-μ_p fit of Eq. 1 or φ_s(I) with α = 1 (3 parameters).
    pub min_points_per_mu_p: usize,
    /// Fewest points for a per-μ_p φ_s(I) fit with α free.
    pub min_points_alpha_free: usize,
    /// Fewest μ_p values for Eqs. 3 and 4.
    pub min_mu_p_values: usize,
    /// μ_fl held in the frictional-number collapse (only β/μ_fl is identifiable).
    pub mu_fl: f64,
    /// φ_J held in Eq. 8b and in 1/(φ_J + φ_s − φ_m).
    pub phi_j: f64,
    /// Transition width (in ln M) of the broken power law of Z_cΘ^0.5 against M.
    pub transition_width_ln: f64,
    /// Eq. 8 fits (and the collapse) refit the per-μ_p offsets μ_s and φ_m jointly with the
    /// curve (true: their uncertainty enters the errors of β, M_0, Δμ_m, …) instead of holding
    /// them at the per-μ_p Eq. 1 / φ_s(I) fits (false: the paper's two-step procedure).
    pub joint_offsets: bool,
    /// The paper's values attached to the parameters.
    pub paper: PaperValues,
}

impl Default for CampaignFitSettings {
    fn default() -> Self {
        Self {
            inertial_number: InertialNumberSource::Nominal,
            lm: LmOptions::default(),
            min_points_per_mu_p: 4,
            min_points_alpha_free: 6,
            min_mu_p_values: 4,
            mu_fl: 0.1,
            phi_j: 0.634,
            transition_width_ln: 0.25,
            joint_offsets: true,
            paper: PaperValues::default(),
        }
    }
}

/// One usable case, reduced to what the fits read.
#[derive(Clone, Copy, Debug)]
struct Row {
    mu_p: f64,
    i: Estimate,
    mu: Estimate,
    phi: Estimate,
    theta: Estimate,
    z_c: Estimate,
    phi_nr: Estimate,
}

/// Per-μ_p results that later fits read.
#[derive(Clone, Copy, Debug)]
struct PerMuP {
    mu_p: f64,
    mu_s: Option<(f64, f64)>,
    phi_m: Option<(f64, f64)>,
}

/// The per-μ_p results of `mu_p`, if it has any.
fn of_mu_p(per: &[PerMuP], mu_p: f64) -> Option<&PerMuP> {
    per.iter().find(|q| same_mu_p(q.mu_p, mu_p))
}

/// Refit every equation of the paper to a campaign's rows (see the module documentation).
pub fn campaign_fits(rows: &[ObservedCase], settings: &CampaignFitSettings) -> CampaignFits {
    let mut out = Vec::new();
    // ---- input selection
    let mut untrusted = 0usize;
    let mut not_finite = 0usize;
    let mut data: Vec<Row> = Vec::new();
    for c in rows {
        if !c.trusted {
            untrusted += 1;
            continue;
        }
        let i = match settings.inertial_number {
            InertialNumberSource::Nominal => c.inertial_number,
            InertialNumberSource::Bulk => c.inertial_number_bulk,
        };
        let ok = c.mu_p.is_finite()
            && c.mu_p > 0.0
            && finite(&i)
            && i.mean > 0.0
            && finite(&c.mu_eff)
            && finite(&c.phi_s);
        if !ok {
            not_finite += 1;
            continue;
        }
        data.push(Row {
            mu_p: c.mu_p,
            i,
            mu: c.mu_eff,
            phi: c.phi_s,
            theta: c.theta,
            z_c: c.z_c,
            phi_nr: c.phi_nr,
        });
    }
    // Deterministic order: μ_p, then I.
    data.sort_by(|a, b| {
        a.mu_p
            .total_cmp(&b.mu_p)
            .then(a.i.mean.total_cmp(&b.i.mean))
    });
    let i_name = match settings.inertial_number {
        InertialNumberSource::Nominal => "nominal I = U_w d/(H sqrt(sigma_n/rho))",
        InertialNumberSource::Bulk => "bulk I from the velocity-profile slope",
    };
    out.push(EquationFit {
        group: Group::Input,
        label: String::new(),
        mu_p: None,
        model: None,
        equation: format!("rows used by the fits ({i_name})"),
        params: vec![
            measure("rows_total", rows.len() as f64),
            measure("rows_used", data.len() as f64),
            measure("rows_excluded_untrusted", untrusted as f64),
            measure("rows_excluded_not_finite", not_finite as f64),
        ],
        r_squared: f64::NAN,
        reduced_chi2: f64::NAN,
        n_points: data.len(),
        status: FitStatus::Converged("selection".to_string()),
    });

    // ---- group by μ_p
    let mut groups: Vec<(f64, Vec<Row>)> = Vec::new();
    for r in &data {
        match groups.last_mut() {
            Some((m, v)) if same_mu_p(*m, r.mu_p) => v.push(*r),
            _ => groups.push((r.mu_p, vec![*r])),
        }
    }
    let paper = &settings.paper;
    let mut per: Vec<PerMuP> = Vec::new();
    let mut mu_of_i_fits = Vec::new();
    let mut phi_of_i_fits = Vec::new();
    for (mu_p, g) in &groups {
        let label = mu_p_label(*mu_p);
        let (mu_s, f1) = fit_mu_of_i(settings, *mu_p, g, &label);
        mu_of_i_fits.push(f1);
        let (phi_m, f2) = fit_phi_of_i(settings, *mu_p, g, &label);
        phi_of_i_fits.extend(f2);
        per.push(PerMuP {
            mu_p: *mu_p,
            mu_s,
            phi_m,
        });
    }
    if groups.is_empty() {
        mu_of_i_fits.push(skipped(
            Group::MuOfI,
            "",
            EQ1,
            0,
            "no usable rows".to_string(),
        ));
        phi_of_i_fits.push(skipped(
            Group::PhiOfI,
            "",
            EQ_PHI_I,
            0,
            "no usable rows".to_string(),
        ));
    }
    out.extend(mu_of_i_fits);
    out.extend(phi_of_i_fits);

    // ---- Eqs. 3 and 4
    out.extend(fit_eq3_eq4(settings, &per));

    // ---- frictional number and Eq. 8
    let mu_s_of = |mu_p: f64| of_mu_p(&per, mu_p).and_then(|q| q.mu_s);
    let phi_m_of = |mu_p: f64| of_mu_p(&per, mu_p).and_then(|q| q.phi_m);
    let excess: Vec<(Row, f64)> = data
        .iter()
        .filter_map(|r| mu_s_of(r.mu_p).map(|(ms, _)| (*r, ms)))
        .collect();
    let deficit: Vec<(Row, f64)> = data
        .iter()
        .filter_map(|r| phi_m_of(r.mu_p).map(|(pm, _)| (*r, pm)))
        .collect();
    let (fn_fits, best_beta) = fit_frictional_number(settings, &excess, &deficit);
    out.extend(fn_fits);
    let mut m_choices = vec![(label::PAPER_M, paper.mu_fl, paper.beta)];
    if let Some(b) = best_beta {
        m_choices.insert(0, (label::BEST_M, settings.mu_fl, b));
    }
    for (label, mu_fl, beta) in &m_choices {
        out.push(fit_of_m(
            settings,
            Eq8::Excess,
            &excess,
            label,
            *mu_fl,
            *beta,
        ));
    }
    for (label, mu_fl, beta) in &m_choices {
        out.push(fit_of_m(
            settings,
            Eq8::Deficit,
            &deficit,
            label,
            *mu_fl,
            *beta,
        ));
    }

    // ---- Eq. 9
    let with_phi_m: Vec<(Row, f64)> = data
        .iter()
        .filter_map(|r| phi_m_of(r.mu_p).map(|(pm, _)| (*r, pm)))
        .collect();
    out.extend(fit_viscosity(settings, &with_phi_m));

    // ---- Θ, Z_c
    let (mu_fl_m, beta_m) = match best_beta {
        Some(b) => (settings.mu_fl, b),
        None => (paper.mu_fl, paper.beta),
    };
    out.extend(fit_theta(settings, &groups, &per, mu_fl_m, beta_m));
    CampaignFits { fits: out }
}
