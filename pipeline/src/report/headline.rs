//! The report's opening answer: the paper's headline constants, ours against theirs, with a
//! one-line verdict. A reader who stops after this table knows whether the paper's law holds
//! and with which constants.

use granrheo_analysis::fits::{label, same_mu_p, CampaignFits, Group};
use FitRef::{AtMuP, Labelled};

use super::{compare, Comparison, Verdict};
use crate::reference::PaperReference;

/// One headline constant: where its fit lives and how it is shown.
pub struct HeadlineConstant {
    /// Symbol as shown (`μ_c`).
    pub symbol: &'static str,
    /// Which equation of the paper it belongs to.
    pub equation: &'static str,
    /// Fit group.
    pub group: Group,
    /// Which fit of the group.
    pub fit: FitRef,
    /// Parameter name.
    pub param: &'static str,
}

const fn constant(
    symbol: &'static str,
    equation: &'static str,
    group: Group,
    fit: FitRef,
    param: &'static str,
) -> HeadlineConstant {
    HeadlineConstant {
        symbol,
        equation,
        group,
        fit,
        param,
    }
}

/// Which fit of a group a headline constant reads.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum FitRef {
    /// The campaign-wide fit with this label.
    Labelled(&'static str),
    /// The per-μ_p fit at this μ_p.
    AtMuP(f64),
}

impl FitRef {
    fn matches(self, f: &granrheo_analysis::fits::EquationFit) -> bool {
        match self {
            FitRef::Labelled(l) => f.mu_p.is_none() && f.label == l,
            FitRef::AtMuP(m) => f.mu_p.is_some_and(|x| same_mu_p(x, m)),
        }
    }
}

/// The headline constants in reading order. Choices: Eq. 3 from its own fit (free μ_0); Eq. 4
/// with μ_0 shared with Eq. 3, as the paper states; Eq. 8a with the paper's M (μ_fl = 0.1,
/// β = 3.5), so that Δμ_m and M_0 compare like with like; ξ at the two μ_p the paper quotes.
pub const HEADLINE: &[HeadlineConstant] = &[
    constant(
        "μ_c",
        "Eq. 3",
        Group::MuSOfMuP,
        Labelled(label::FREE_MU0),
        "mu_c",
    ),
    constant(
        "Δμ",
        "Eq. 3",
        Group::MuSOfMuP,
        Labelled(label::FREE_MU0),
        "delta_mu",
    ),
    constant(
        "μ_0",
        "Eq. 3",
        Group::MuSOfMuP,
        Labelled(label::FREE_MU0),
        "mu_0",
    ),
    constant(
        "φ_1",
        "Eq. 4",
        Group::PhiMOfMuP,
        Labelled(label::SHARED_MU0),
        "phi_1",
    ),
    constant(
        "Δφ",
        "Eq. 4",
        Group::PhiMOfMuP,
        Labelled(label::SHARED_MU0),
        "delta_phi",
    ),
    constant(
        "μ_fl",
        "Eqs. 6–7",
        Group::FrictionalNumber,
        Labelled(label::BEST_COLLAPSE),
        "mu_fl",
    ),
    constant(
        "β",
        "Eqs. 6–7",
        Group::FrictionalNumber,
        Labelled(label::BEST_COLLAPSE),
        "beta",
    ),
    constant(
        "β/μ_fl",
        "Eqs. 6–7",
        Group::FrictionalNumber,
        Labelled(label::BEST_COLLAPSE),
        "beta_over_mu_fl",
    ),
    constant(
        "Δμ_m",
        "Eq. 8a",
        Group::MuOfM,
        Labelled(label::PAPER_M),
        "delta_mu_m",
    ),
    constant(
        "M_0",
        "Eq. 8a",
        Group::MuOfM,
        Labelled(label::PAPER_M),
        "M0",
    ),
    constant(
        "Θ transition",
        "Fig. 8",
        Group::Theta,
        Labelled(label::INV_PHI_S_TRANSITION),
        "theta_t",
    ),
    constant("ξ (μ_p = 1e-5)", "Fig. 7", Group::Theta, AtMuP(1e-5), "xi"),
    constant("ξ (μ_p = 0.4)", "Fig. 7", Group::Theta, AtMuP(0.4), "xi"),
    constant(
        "ζ (diverging form)",
        "Eq. 9",
        Group::Viscosity,
        Labelled(label::DIVERGING),
        "zeta",
    ),
];

/// One row of the headline table: the constant and, when fitted, its comparison.
pub struct HeadlineRow {
    /// What is compared.
    pub constant: &'static HeadlineConstant,
    /// The comparison (`None` when the fit is absent: its group was skipped).
    pub comparison: Option<Comparison>,
}

impl HeadlineRow {
    /// The verdict, `NoEstimate` when there is no fit.
    pub fn verdict(&self) -> Verdict {
        self.comparison
            .as_ref()
            .map_or(Verdict::NoEstimate, |c| c.verdict)
    }
}

/// The headline rows of a campaign's fits.
pub fn headline_rows(fits: &CampaignFits, paper: &PaperReference) -> Vec<HeadlineRow> {
    HEADLINE
        .iter()
        .map(|k| {
            let comparison = fits
                .in_group(k.group)
                .find(|f| k.fit.matches(f))
                .and_then(|f| compare(f, paper).into_iter().find(|c| c.param == k.param));
            HeadlineRow {
                constant: k,
                comparison,
            }
        })
        .collect()
}

/// "9 of 13 compared constants agree with the paper within 2σ, 2 are in tension, 2
/// disagree; 1 held at the paper's value."
pub fn verdict_sentence(rows: &[HeadlineRow]) -> String {
    let count = |v: Verdict| rows.iter().filter(|r| r.verdict() == v).count();
    let (agree, tension, disagree) = (
        count(Verdict::Agrees),
        count(Verdict::Tension),
        count(Verdict::Disagrees),
    );
    let compared = agree + tension + disagree;
    let mut s = format!(
        "{agree} of {compared} compared constants agree with the paper within 2σ, {tension} {} in tension (2–3σ), {disagree} {} (> 3σ)",
        if tension == 1 { "is" } else { "are" },
        if disagree == 1 { "disagrees" } else { "disagree" }
    );
    let held = count(Verdict::Held);
    if held > 0 {
        s.push_str(&format!("; {held} held at the paper's value"));
    }
    let missing = count(Verdict::NoEstimate) + count(Verdict::NoPaperValue);
    if missing > 0 {
        s.push_str(&format!("; {missing} without an estimate or a paper value"));
    }
    s.push('.');
    s
}
