//! The sweep of a validated manifest turned into fully resolved cases.
//!
//! Order: μ_p outer, state point (target I at σ_n, or an explicit (σ_n, U_w) pair) next,
//! then the swept κ and dt fraction of convergence studies, replica innermost. Every (σ_n, replica) shares one packing across the whole μ_p and I
//! sweep: the pack spec depends on neither.

use std::path::Path;

use granrheo_sim::spec::{
    CellSpec, ContactSpec, Material, Numerics, PackSpec, SettleDynamics, SizeDistribution,
    WallContactMass, WallControl,
};

use super::raw::{RawChainOrder, RawSettle, RawWallContactMass};

use super::validate::{fmt_num, kappa_from_youngs, youngs_from_kappa, Checked, Stiffness};
use super::{AnalysisSettings, Campaign, Case, CaseStart, FitSettings, ShearProtocol, ShearTarget};

/// The stable id of a case: `mu<μ_p>_I<I>_r<replica>` or `mu<μ_p>_s<σ_n>_U<U_w>_r<replica>`,
/// numbers in shortest round-trip form (so distinct values give distinct ids).
pub fn case_id(mu_p: f64, sigma_n_pa: f64, target: &ShearTarget, replica: u32) -> String {
    case_id_with(mu_p, sigma_n_pa, target, None, None, replica)
}

/// [`case_id`] with the swept κ (`_k<κ>`) and dt fraction (`_dt<f>`) inserted before the
/// replica, for campaigns that sweep them.
pub fn case_id_with(
    mu_p: f64,
    sigma_n_pa: f64,
    target: &ShearTarget,
    kappa: Option<f64>,
    dt_fraction: Option<f64>,
    replica: u32,
) -> String {
    let mut swept = String::new();
    if let Some(k) = kappa {
        swept.push_str(&format!("_k{}", fmt_num(k)));
    }
    if let Some(dt) = dt_fraction {
        swept.push_str(&format!("_dt{}", fmt_num(dt)));
    }
    match target {
        ShearTarget::InertialNumber(i) => {
            format!("mu{}_I{}{swept}_r{replica}", fmt_num(mu_p), fmt_num(*i))
        }
        ShearTarget::WallSpeed { wall_speed_m_s } => format!(
            "mu{}_s{}_U{}{swept}_r{replica}",
            fmt_num(mu_p),
            fmt_num(sigma_n_pa),
            fmt_num(*wall_speed_m_s)
        ),
    }
}

/// The rate a chain is ordered by: the target I, or U_w for explicit pairs.
fn chain_rate(target: &ShearTarget) -> f64 {
    match *target {
        ShearTarget::InertialNumber(i) => i,
        ShearTarget::WallSpeed { wall_speed_m_s } => wall_speed_m_s,
    }
}

/// Links each chain: the cases of one μ_p on one packing (same σ_n, seed, κ, dt), ordered by
/// rate, each starting from the previous one's final state and discarding `discard`; every
/// case with a successor keeps its final state. Case order is unchanged.
fn link_chains(cases: &mut [Case], order: RawChainOrder, discard: f64) {
    let mut chains: std::collections::BTreeMap<(u64, &str), Vec<usize>> = Default::default();
    for (i, c) in cases.iter().enumerate() {
        chains
            .entry((c.mu_p.to_bits(), c.pack_label.as_str()))
            .or_default()
            .push(i);
    }
    let chains: Vec<Vec<usize>> = chains
        .into_values()
        .map(|mut members| {
            // Validation refuses duplicate state points, so the rates of a chain are distinct.
            members.sort_by(|&a, &b| {
                let (ra, rb) = (chain_rate(&cases[a].target), chain_rate(&cases[b].target));
                match order {
                    RawChainOrder::HighToLow => rb.total_cmp(&ra),
                    RawChainOrder::LowToHigh => ra.total_cmp(&rb),
                }
            });
            members
        })
        .collect();
    for members in chains {
        for link in members.windows(2) {
            let (up, down) = (link[0], link[1]);
            cases[up].protocol.final_state = true;
            cases[down].start = CaseStart::Chain { upstream: up };
            cases[down].protocol.strain_discard = discard;
        }
    }
}

/// Builds the campaign from a manifest that passed validation.
pub fn expand(checked: Checked, source: &Path) -> Campaign {
    let raw = &checked.raw;
    let m = &raw.material;
    let numerics = Numerics {
        dt_fraction: checked.dt_fractions[0],
        skin_m: raw.numerics.skin_m,
        threads: usize::try_from(raw.numerics.threads).unwrap_or(1),
        max_overlap_fraction: raw.numerics.max_overlap_fraction,
    };
    let sizes = SizeDistribution {
        d_min_m: raw.sizes.d_min_m,
        d_max_m: raw.sizes.d_max_m,
    };
    let cell = CellSpec {
        lx_m: raw.geometry.lx_m,
        ly_m: raw.geometry.ly_m,
        n_mobile: usize::try_from(raw.geometry.n_mobile).unwrap_or(usize::MAX),
    };
    let wall = WallControl {
        mass_factor: raw.geometry.wall_mass_factor,
        damping_ratio: raw.geometry.wall_damping_ratio,
        contact_mass: match raw.geometry.wall_contact_mass {
            None | Some(RawWallContactMass::Body) => WallContactMass::Body,
            Some(RawWallContactMass::GluedSphere) => WallContactMass::GluedSphere,
        },
        layer: checked.wall_layer,
    };
    let protocol = ShearProtocol {
        strain_discard: raw.protocol.strain_discard,
        strain_sample: checked.strain_samples[0],
        sample_every: checked.sample_every,
        snapshots: raw.protocol.snapshots,
        record_contacts: raw.protocol.record_contacts,
        bulk_stress: raw.protocol.bulk_stress,
        adaptive: checked.adaptive,
        final_state: false,
        checkpoint: checked.checkpoint,
    };

    let mut cases = Vec::new();
    for &mu_p in &raw.sweep.mu_p {
        // −0.0 is 0.0 (validation treats them as duplicates): one case id, one key.
        let mu_p = mu_p + 0.0;
        for (&(sigma_n_pa, target), &strain_sample) in
            checked.targets.iter().zip(&checked.strain_samples)
        {
            let protocol = ShearProtocol {
                strain_sample,
                ..protocol
            };
            for &stiffness in &checked.stiffness {
                let (youngs_pa, kappa) = match stiffness {
                    Stiffness::Youngs(e) => (e, kappa_from_youngs(e, m.poisson, sigma_n_pa)),
                    Stiffness::Kappa(k) => (youngs_from_kappa(k, m.poisson, sigma_n_pa), k),
                };
                let contact = ContactSpec {
                    material: Material {
                        youngs_pa,
                        poisson: m.poisson,
                        density_kg_m3: m.density_kg_m3,
                    },
                    dissipation: checked.dissipation,
                    normal_floor: checked.normal_floor,
                    mu_p: raw.protocol.pack_mu_p,
                };
                for &dt_fraction in &checked.dt_fractions {
                    let numerics = Numerics {
                        dt_fraction,
                        ..numerics
                    };
                    for (replica, &seed) in checked.seeds.iter().enumerate() {
                        // Validation caps replicas at 10 000.
                        let replica = u32::try_from(replica).unwrap_or(u32::MAX);
                        let id = case_id_with(
                            mu_p,
                            sigma_n_pa,
                            &target,
                            checked.stiffness_swept.then_some(kappa),
                            checked.dt_swept.then_some(dt_fraction),
                            replica,
                        );
                        let mut pack_label = format!("s{}_seed{seed}", fmt_num(sigma_n_pa));
                        if checked.stiffness_swept {
                            pack_label.push_str(&format!("_k{}", fmt_num(kappa)));
                        }
                        if checked.dt_swept {
                            pack_label.push_str(&format!("_dt{}", fmt_num(dt_fraction)));
                        }
                        cases.push(Case {
                            id,
                            pack_label,
                            mu_p,
                            target,
                            replica,
                            kappa,
                            pack: PackSpec {
                                contact,
                                sizes,
                                cell,
                                sigma_n_pa,
                                seed,
                                numerics,
                                wall,
                                ke_per_sphere_tolerance: raw.protocol.pack_ke_tolerance,
                                max_steps: raw.protocol.pack_max_steps,
                                settle: match raw.protocol.pack_settle {
                                    None | Some(RawSettle::Inertial) => SettleDynamics::Inertial,
                                    Some(RawSettle::Fire) => SettleDynamics::Fire,
                                },
                                approach_overlap_fraction: raw
                                    .protocol
                                    .pack_approach_overlap
                                    .unwrap_or(granrheo_sim::pack::APPROACH_OVERLAP_FRACTION),
                            },
                            protocol,
                            start: CaseStart::Packing,
                        });
                    }
                }
            }
        }
    }

    if let Some((order, discard)) = checked.chain {
        link_chains(&mut cases, order, discard);
    }

    let a = &raw.analysis;
    let f = &raw.fit;
    Campaign {
        name: raw.campaign.name.clone(),
        description: raw.campaign.description.clone(),
        source: source.to_path_buf(),
        cases,
        analysis: AnalysisSettings {
            steady_onset_strain: a.steady_onset_strain,
            wall_band_d: a.wall_band_d,
            profile_bin_d: a.profile_bin_d,
            min_blocks: a.min_blocks,
            histogram_bins_linear: a.histogram_bins_linear,
            histogram_bins_log: a.histogram_bins_log,
            force_histograms: a.force_histograms,
            temperature: a.temperature,
            coordination: a.coordination,
            bulk_stress: a.bulk_stress,
            mu_fl: a.mu_fl,
            beta: a.beta,
        },
        fit: FitSettings {
            verdict_tolerance_sigma: f.verdict_tolerance_sigma,
            max_iterations: f.max_iterations,
            relative_tolerance: f.relative_tolerance,
        },
        threads: numerics.threads,
    }
}
