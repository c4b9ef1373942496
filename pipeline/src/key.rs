//! Stage keys: blake3 over exactly what a stage reads.
//!
//! Each stage's key is blake3 in `derive_key` mode (one context string per stage, so keys of
//! different stages can never collide) over the canonical bytes ([`crate::canon`]) of:
//! the stage name, the stage's physics revision, the keys of its upstream artifacts, and the
//! inputs the stage reads — nothing else. In particular:
//!
//! | stage   | reads                                                                   |
//! |---------|-------------------------------------------------------------------------|
//! | pack    | the case's [`PackSpec`](granrheo_sim::spec::PackSpec) (material, dissipation, floor, pack μ_p, sizes, cell, σ_n, seed, numerics, wall control, KE tolerance, step limit) |
//! | shear   | pack key, the upstream shear key of a chained case, shear μ_p, target (I or U_w), the contact law with μ_p, σ_n, numerics, wall control (and layer when not the default), protocol (strains, sample interval, snapshot count, record switches; the adaptive stop with its [`STOPPING_REVISION`] and whether the final state is kept, each only when set) |
//! | observe | shear key, case id, analysis settings                                   |
//! | fit     | observe keys (in campaign order), fit settings                          |
//! | report  | fit key, campaign name                                                  |
//!
//! Thread counts never enter a key (results do not depend on them), nor do paths or times.
//! (Keeping a chained case's start, `final_state`, changes what the entry holds, so it is in.) A physics revision is bumped whenever the stage's code would give
//! different results for the same inputs.

use std::fmt;

use crate::canon::{CanonWriter, Canonical};
use crate::manifest::{
    AnalysisSettings, Campaign, Case, CaseStart, FitSettings, SampleInterval, ShearProtocol,
    ShearTarget,
};

/// Physics revision of the pack stage.
pub const PHYSICS_REVISION_PACK: u32 = 2;
/// Physics revision of the shear stage.
pub const PHYSICS_REVISION_SHEAR: u32 = 2;
/// Revision of the adaptive stopping rule (`analysis::stopping`), in the shear key of adaptive
/// cases only: bump it when the rule or the trust criteria it borrows change.
pub const STOPPING_REVISION: u32 = 1;
/// Physics revision of the observe stage.
pub const PHYSICS_REVISION_OBSERVE: u32 = 3;
/// Physics revision of the fit stage. 2: fits.parquet carries each fit's `model` and `mu_p`,
/// and the broken power law its width as a parameter (the numbers are unchanged).
pub const PHYSICS_REVISION_FIT: u32 = 2;
/// Physics revision of the report (figures + report) stage. 2: the report leads with the
/// headline constants, figures sit next to their equations. 4: fits.toml carries each fit's
/// model and μ_p.
pub const PHYSICS_REVISION_REPORT: u32 = 4;

/// A stage of the DAG.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Stage {
    /// Insertion and compression.
    Pack,
    /// Shear run.
    Shear,
    /// Steady-state observables of one case.
    Observe,
    /// Fits of the campaign.
    Fit,
    /// Figures and report.
    Report,
}

impl Stage {
    /// Every stage, upstream first.
    pub const ALL: [Stage; 5] = [
        Stage::Pack,
        Stage::Shear,
        Stage::Observe,
        Stage::Fit,
        Stage::Report,
    ];

    /// Lower-case name (`pack`, `shear`, …).
    pub fn name(self) -> &'static str {
        match self {
            Stage::Pack => "pack",
            Stage::Shear => "shear",
            Stage::Observe => "observe",
            Stage::Fit => "fit",
            Stage::Report => "report",
        }
    }

    /// The stage's physics revision.
    pub fn physics_revision(self) -> u32 {
        match self {
            Stage::Pack => PHYSICS_REVISION_PACK,
            Stage::Shear => PHYSICS_REVISION_SHEAR,
            Stage::Observe => PHYSICS_REVISION_OBSERVE,
            Stage::Fit => PHYSICS_REVISION_FIT,
            Stage::Report => PHYSICS_REVISION_REPORT,
        }
    }

    /// The blake3 `derive_key` context of the stage.
    fn context(self) -> &'static str {
        match self {
            Stage::Pack => "granrheo 2026-12 stage key: pack",
            Stage::Shear => "granrheo 2026-12 stage key: shear",
            Stage::Observe => "granrheo 2026-12 stage key: observe",
            Stage::Fit => "granrheo 2026-12 stage key: fit",
            Stage::Report => "granrheo 2026-12 stage key: report",
        }
    }

    /// Parses a lower-case stage name.
    pub fn from_name(name: &str) -> Option<Stage> {
        Stage::ALL.into_iter().find(|s| s.name() == name)
    }
}

impl fmt::Display for Stage {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// A stage key: 32 bytes of blake3.
#[derive(Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct StageKey(pub [u8; 32]);

impl StageKey {
    /// 64 lower-case hex digits.
    pub fn hex(&self) -> String {
        let mut s = String::with_capacity(64);
        for b in self.0 {
            s.push(char::from_digit(u32::from(b >> 4), 16).unwrap_or('0'));
            s.push(char::from_digit(u32::from(b & 0xf), 16).unwrap_or('0'));
        }
        s
    }

    /// The first 16 hex digits (as shown in messages and listings).
    pub fn short(&self) -> String {
        self.hex()[..16].to_owned()
    }

    /// Parses 64 hex digits (either case).
    pub fn from_hex(hex: &str) -> Option<StageKey> {
        let bytes = hex.as_bytes();
        if bytes.len() != 64 {
            return None;
        }
        let mut out = [0u8; 32];
        for (i, pair) in bytes.chunks_exact(2).enumerate() {
            let hi = char::from(pair[0]).to_digit(16)?;
            let lo = char::from(pair[1]).to_digit(16)?;
            out[i] = u8::try_from(hi * 16 + lo).ok()?;
        }
        Some(StageKey(out))
    }
}

impl fmt::Display for StageKey {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.hex())
    }
}

impl fmt::Debug for StageKey {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "StageKey({})", self.short())
    }
}

impl Canonical for ShearTarget {
    fn write_canonical(&self, w: &mut CanonWriter) {
        match *self {
            ShearTarget::InertialNumber(i) => {
                w.variant("kind", "inertial_number");
                w.f64("inertial_number", i);
            }
            ShearTarget::WallSpeed { wall_speed_m_s } => {
                w.variant("kind", "wall_speed");
                w.f64("wall_speed_m_s", wall_speed_m_s);
            }
        }
    }
}

impl Canonical for SampleInterval {
    fn write_canonical(&self, w: &mut CanonWriter) {
        match *self {
            SampleInterval::Strain(s) => {
                w.variant("kind", "strain");
                w.f64("strain", s);
            }
            SampleInterval::Steps(n) => {
                w.variant("kind", "steps");
                w.u64("steps", n);
            }
        }
    }
}

impl Canonical for ShearProtocol {
    fn write_canonical(&self, w: &mut CanonWriter) {
        w.f64("strain_discard", self.strain_discard);
        w.f64("strain_sample", self.strain_sample);
        w.value("sample_every", &self.sample_every);
        w.u64("snapshots", u64::from(self.snapshots));
        w.bool("record_contacts", self.record_contacts);
        w.bool("bulk_stress", self.bulk_stress);
        // Written only when set, so that the keys of campaigns without them are unchanged.
        if let Some(a) = &self.adaptive {
            // When an adaptive run stops is the stopping rule's code (analysis::stopping and
            // the observe stage's trust criteria it uses): its revision is in the key.
            w.u64("adaptive.revision", u64::from(STOPPING_REVISION));
            w.f64("adaptive.target_mu_rel_se", a.target_mu_rel_se);
            w.f64("adaptive.check_every_strain", a.check_every_strain);
        }
        if self.final_state {
            w.bool("final_state", true);
        }
    }
}

impl Canonical for AnalysisSettings {
    fn write_canonical(&self, w: &mut CanonWriter) {
        w.opt_f64("steady_onset_strain", self.steady_onset_strain);
        w.f64("wall_band_d", self.wall_band_d);
        w.f64("profile_bin_d", self.profile_bin_d);
        w.u64("min_blocks", u64::from(self.min_blocks));
        w.u64(
            "histogram_bins_linear",
            u64::from(self.histogram_bins_linear),
        );
        w.u64("histogram_bins_log", u64::from(self.histogram_bins_log));
        w.bool("force_histograms", self.force_histograms);
        w.bool("temperature", self.temperature);
        w.bool("coordination", self.coordination);
        w.bool("bulk_stress", self.bulk_stress);
        w.f64("mu_fl", self.mu_fl);
        w.f64("beta", self.beta);
    }
}

impl Canonical for FitSettings {
    fn write_canonical(&self, w: &mut CanonWriter) {
        w.f64("verdict_tolerance_sigma", self.verdict_tolerance_sigma);
        w.u64("max_iterations", u64::from(self.max_iterations));
        w.f64("relative_tolerance", self.relative_tolerance);
    }
}

fn header(stage: Stage) -> CanonWriter {
    let mut w = CanonWriter::new();
    w.str("stage", stage.name());
    w.u64("physics_revision", u64::from(stage.physics_revision()));
    w
}

fn upstream(w: &mut CanonWriter, name: &str, key: &StageKey) {
    w.str(&format!("upstream.{name}"), &key.hex());
}

/// The canonical input text of the pack stage of `case` (what [`pack_key`] hashes).
pub fn pack_inputs(case: &Case) -> CanonWriter {
    let mut w = header(Stage::Pack);
    w.value("pack", &case.pack);
    w
}

/// The canonical input text of the shear stage of `case`; `chain` is the upstream shear key
/// of a chained case (its start), None for a start from the packing.
pub fn shear_inputs(case: &Case, pack: &StageKey, chain: Option<&StageKey>) -> CanonWriter {
    let mut w = header(Stage::Shear);
    upstream(&mut w, "pack", pack);
    if let Some(k) = chain {
        upstream(&mut w, "chain", k);
    }
    let mut contact = case.pack.contact;
    contact.mu_p = case.mu_p;
    w.value("contact", &contact);
    w.f64("sigma_n_pa", case.pack.sigma_n_pa);
    w.value("target", &case.target);
    w.value("numerics", &case.pack.numerics);
    w.value("wall", &case.pack.wall);
    w.value("protocol", &case.protocol);
    w
}

/// The canonical input text of the observe stage of `case`.
pub fn observe_inputs(campaign: &Campaign, case: &Case, shear: &StageKey) -> CanonWriter {
    let mut w = header(Stage::Observe);
    upstream(&mut w, "shear", shear);
    w.str("case_id", &case.id);
    w.value("analysis", &campaign.analysis);
    w
}

/// The canonical input text of the fit stage.
pub fn fit_inputs(campaign: &Campaign, observe: &[StageKey]) -> CanonWriter {
    let mut w = header(Stage::Fit);
    w.u64("upstream.observe.len", observe.len() as u64);
    for (i, key) in observe.iter().enumerate() {
        upstream(&mut w, &format!("observe.{i}"), key);
    }
    w.value("fit", &campaign.fit);
    w
}

/// The canonical input text of the report stage.
pub fn report_inputs(campaign: &Campaign, fit: &StageKey) -> CanonWriter {
    let mut w = header(Stage::Report);
    upstream(&mut w, "fit", fit);
    w.str("campaign_name", &campaign.name);
    w
}

/// The key (hex) of canonical text `text` for the stage named `stage`; None for an unknown
/// stage. What [`hash_inputs`] computes, from the recorded text.
pub fn key_of_canonical(stage: &str, text: &str) -> Option<String> {
    let stage = Stage::ALL.into_iter().find(|s| s.name() == stage)?;
    let mut hasher = blake3::Hasher::new_derive_key(stage.context());
    hasher.update(text.as_bytes());
    Some(StageKey(*hasher.finalize().as_bytes()).hex())
}

/// Hashes a stage's canonical inputs.
///
/// # Panics
/// If the inputs hold a non-finite float. Validated manifests never do (every float is range
/// checked, and NaN and ±∞ fail every range); a hand-built [`Case`] with one is a bug.
pub fn hash_inputs(stage: Stage, inputs: CanonWriter) -> StageKey {
    let bytes = match inputs.finish() {
        Ok(bytes) => bytes,
        Err(e) => panic!("{stage} key: {e} (manifest validation refuses non-finite values)"),
    };
    let mut hasher = blake3::Hasher::new_derive_key(stage.context());
    hasher.update(&bytes);
    StageKey(*hasher.finalize().as_bytes())
}

/// Key of the pack stage: the pack spec only (not the shear μ_p, not threads).
pub fn pack_key(case: &Case) -> StageKey {
    hash_inputs(Stage::Pack, pack_inputs(case))
}

/// Key of the shear stage: pack key, the upstream shear key of a chained case, μ_p, target,
/// contact law, numerics, protocol.
pub fn shear_key(case: &Case, pack: &StageKey, chain: Option<&StageKey>) -> StageKey {
    hash_inputs(Stage::Shear, shear_inputs(case, pack, chain))
}

/// The shear key of case `i`, its chain's upstream keys first (memoised in `memo`).
fn chained_shear_key(campaign: &Campaign, i: usize, memo: &mut [Option<StageKey>]) -> StageKey {
    if let Some(k) = memo[i] {
        return k;
    }
    let case = &campaign.cases[i];
    let chain = match case.start {
        CaseStart::Packing => None,
        CaseStart::Chain { upstream } => Some(chained_shear_key(campaign, upstream, memo)),
    };
    let k = shear_key(case, &pack_key(case), chain.as_ref());
    memo[i] = Some(k);
    k
}

/// Key of the observe stage: shear key, case id and the analysis settings.
pub fn observe_key(campaign: &Campaign, case: &Case, shear: &StageKey) -> StageKey {
    hash_inputs(Stage::Observe, observe_inputs(campaign, case, shear))
}

/// Key of the fit stage: the observe keys in the order given (campaign case order) and the
/// fit settings.
pub fn fit_key(campaign: &Campaign, observe: &[StageKey]) -> StageKey {
    hash_inputs(Stage::Fit, fit_inputs(campaign, observe))
}

/// Key of the report stage: fit key and campaign name.
pub fn report_key(campaign: &Campaign, fit: &StageKey) -> StageKey {
    hash_inputs(Stage::Report, report_inputs(campaign, fit))
}

/// All keys of a campaign, in case order.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct CampaignKeys {
    /// Per case: (pack, shear, observe).
    pub cases: Vec<CaseKeys>,
    /// Fit key.
    pub fit: StageKey,
    /// Report key.
    pub report: StageKey,
}

/// The per-case keys.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct CaseKeys {
    /// Pack stage key.
    pub pack: StageKey,
    /// Shear stage key.
    pub shear: StageKey,
    /// Observe stage key.
    pub observe: StageKey,
}

/// Computes every key of `campaign`.
pub fn campaign_keys(campaign: &Campaign) -> CampaignKeys {
    let mut memo = vec![None; campaign.cases.len()];
    let cases: Vec<CaseKeys> = campaign
        .cases
        .iter()
        .enumerate()
        .map(|(i, case)| {
            let pack = pack_key(case);
            let shear = chained_shear_key(campaign, i, &mut memo);
            let observe = observe_key(campaign, case, &shear);
            CaseKeys {
                pack,
                shear,
                observe,
            }
        })
        .collect();
    let observe: Vec<StageKey> = cases.iter().map(|c| c.observe).collect();
    let fit = fit_key(campaign, &observe);
    let report = report_key(campaign, &fit);
    CampaignKeys { cases, fit, report }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hex_round_trip() {
        let key = StageKey(core::array::from_fn(|i| (i * 37 % 256) as u8));
        assert_eq!(key.hex().len(), 64);
        assert_eq!(StageKey::from_hex(&key.hex()), Some(key));
        assert_eq!(StageKey::from_hex(&key.hex().to_uppercase()), Some(key));
        assert_eq!(key.short(), key.hex()[..16]);
        assert_eq!(StageKey::from_hex("zz"), None);
        assert_eq!(StageKey::from_hex(&"g".repeat(64)), None);
    }

    #[test]
    fn stages_are_domain_separated() {
        let a = hash_inputs(Stage::Fit, CanonWriter::new());
        let b = hash_inputs(Stage::Report, CanonWriter::new());
        assert_ne!(a, b);
        assert_eq!(a, hash_inputs(Stage::Fit, CanonWriter::new()));
    }
}
