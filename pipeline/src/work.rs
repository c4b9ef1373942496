//! A campaign's work in particle-steps (spheres × steps of every pack and shear node), known
//! from the manifest before anything runs, and a wall-time estimate from a measured speed.
//!
//! Work is the budget unit because it does not drift with the machine: the same manifest is
//! the same work on every day, while this machine's particle-steps per second vary 2–3×.
//! - Spheres: exact ([`granrheo_sim::pack::sphere_count`] draws the packing's walls).
//! - Shear steps: strain_total / (γ̇ dt) with the size distribution's d̄ and d_min; the engine
//!   uses the packing's own d̄ and smallest sphere, and runs within 1 % of it (tested).
//! - Pack steps: [`granrheo_sim::pack::estimated_steps`], a rough estimate (the settle phase
//!   ends on a kinetic-energy criterion); packings are a few per cent of a campaign's work.

use std::collections::BTreeMap;
use std::time::Instant;

use granrheo_sim::{Packing, SphereKind, SphereState};

use crate::cache::{CacheStore, EntryMeta};
use crate::dag::Dag;
use crate::manifest::{Campaign, Case};
use crate::stages::Job;

/// The engine work of one node.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Work {
    /// Spheres stepped (mobile and wall).
    pub spheres: u64,
    /// Time steps.
    pub steps: u64,
}

impl Work {
    /// spheres × steps.
    pub fn particle_steps(&self) -> u64 {
        self.spheres.saturating_mul(self.steps)
    }
}

/// Shear steps of `case`: ⌈[`Case::estimated_shear_steps`]⌉ (the gap cancels for an
/// inertial-number target).
pub fn shear_steps(case: &Case) -> u64 {
    let steps = case.estimated_shear_steps().ceil();
    if steps.is_finite() && steps >= 0.0 {
        steps as u64
    } else {
        u64::MAX
    }
}

/// The work of every node of `dag` (`None` for observe, fit and report, which step nothing).
/// Each packing's sphere count is drawn once and reused by the shear runs that start from it.
pub fn node_work(campaign: &Campaign, dag: &Dag<Job>) -> Vec<Option<Work>> {
    let mut spheres_of: BTreeMap<usize, u64> = BTreeMap::new();
    let mut out = Vec::with_capacity(dag.nodes.len());
    for (i, node) in dag.nodes.iter().enumerate() {
        let work = match node.job {
            Job::Pack { case } => {
                let spec = &campaign.cases[case].pack;
                let spheres = granrheo_sim::pack::sphere_count(spec) as u64;
                spheres_of.insert(i, spheres);
                Some(Work {
                    spheres,
                    steps: granrheo_sim::pack::estimated_steps(spec).unwrap_or(spec.max_steps),
                })
            }
            Job::Shear { case } => {
                let case = &campaign.cases[case];
                let spheres = node.deps.first().and_then(|p| spheres_of.get(p).copied());
                Some(Work {
                    spheres: spheres
                        .unwrap_or_else(|| granrheo_sim::pack::sphere_count(&case.pack) as u64),
                    steps: shear_steps(case),
                })
            }
            _ => None,
        };
        out.push(work);
    }
    out
}

/// Sum of particle-steps over the nodes selected by `pick`.
pub fn total_particle_steps(work: &[Option<Work>], mut pick: impl FnMut(usize) -> bool) -> u64 {
    work.iter()
        .enumerate()
        .filter(|&(i, _)| pick(i))
        .filter_map(|(_, w)| w.map(|w| w.particle_steps()))
        .fold(0u64, u64::saturating_add)
}

/// Where a measured speed came from.
#[derive(Clone, Debug, PartialEq)]
pub enum SpeedSource {
    /// The recorded wall times of this campaign's cached pack and shear entries.
    Cached {
        /// Entries used.
        entries: usize,
    },
    /// A short shear run of a lattice cell with the campaign's first case's material and dt.
    Calibration {
        /// Spheres in the calibration cell.
        spheres: usize,
        /// Steps timed.
        steps: u64,
    },
}

/// A measured engine speed: particle-steps per second of one engine run.
#[derive(Clone, Debug, PartialEq)]
pub struct Speed {
    /// Particle-steps per second of one run (as the runs shared the machine when measured).
    pub particle_steps_per_s: f64,
    /// Where it came from.
    pub source: SpeedSource,
}

impl Speed {
    /// "from 36 cached entries" / "from a 1 s calibration run (…)".
    pub fn describe(&self) -> String {
        match &self.source {
            SpeedSource::Cached { entries } => format!(
                "{} particle-steps/s per run, from the recorded times of {entries} cached pack/shear entries",
                sci(self.particle_steps_per_s)
            ),
            SpeedSource::Calibration { spheres, steps } => format!(
                "{} particle-steps/s per run, from a calibration run ({spheres} spheres in a sheared lattice, {steps} steps; real packings run within ≈ 30 % of it)",
                sci(self.particle_steps_per_s)
            ),
        }
    }
}

/// A number in three significant digits, scientific above 1e4 (`7.31e9`).
pub fn sci(x: f64) -> String {
    if x.abs() >= 1e4 {
        format!("{x:.2e}")
    } else {
        format!("{x:.0}")
    }
}

/// The speed of the campaign's cached engine entries (forced ones included): Σ spheres ×
/// recorded steps / Σ recorded wall seconds. `None` when none is cached or none recorded its
/// steps.
pub fn speed_from_cache(
    dag: &Dag<Job>,
    work: &[Option<Work>],
    store: &CacheStore,
) -> Option<Speed> {
    let (mut done, mut seconds, mut entries) = (0.0f64, 0.0f64, 0usize);
    for (i, node) in dag.nodes.iter().enumerate() {
        // A forced node's entry still holds its recorded time; a changed key has no entry.
        let Some(w) = work[i] else {
            continue;
        };
        let dir = store.entry_dir(node.stage.name(), &node.key);
        let Ok(meta) = EntryMeta::read(&dir.join("meta.toml")) else {
            continue;
        };
        let Some(steps) = meta
            .summary
            .get("steps")
            .and_then(|s| s.parse::<f64>().ok())
        else {
            continue;
        };
        if meta.wall_time_s > 0.0 {
            done += w.spheres as f64 * steps;
            seconds += meta.wall_time_s;
            entries += 1;
        }
    }
    (entries > 0 && seconds > 0.0).then(|| Speed {
        particle_steps_per_s: done / seconds,
        source: SpeedSource::Cached { entries },
    })
}

/// Steps the calibration run times.
pub const CALIBRATION_STEPS: u64 = 1500;

/// Times a short shear run of a simple-cubic lattice (10 × 10 × 6 mobile spheres of the
/// distribution's d̄ at 0.2 % overlap between two square wall layers) with the material, dt
/// and friction of `case`, one engine thread. About a second on this machine.
pub fn calibrate(case: &Case) -> Result<Speed, String> {
    let d = case.mean_diameter_m();
    let spacing = 0.998 * d;
    let (nx, nz) = (10usize, 6usize);
    let l = nx as f64 * spacing;
    let mut spheres = Vec::new();
    let mut push = |kind: SphereKind, x: f64, y: f64, z: f64| {
        let tag = spheres.len() as u32;
        spheres.push(SphereState {
            tag,
            kind,
            radius_m: 0.5 * d,
            pos_m: [x, y, z],
            vel_m_s: [0.0; 3],
            omega_rad_s: [0.0; 3],
        });
    };
    let layer = |k: usize| (k as f64 + 0.5) * spacing;
    for i in 0..nx {
        for j in 0..nx {
            push(SphereKind::BottomWall, layer(i), layer(j), 0.0);
        }
    }
    for k in 0..nz {
        for i in 0..nx {
            for j in 0..nx {
                push(
                    SphereKind::Mobile,
                    layer(i),
                    layer(j),
                    (k + 1) as f64 * spacing,
                );
            }
        }
    }
    let z_top = (nz + 1) as f64 * spacing;
    for i in 0..nx {
        for j in 0..nx {
            push(SphereKind::TopWall, layer(i), layer(j), z_top);
        }
    }
    let n = spheres.len();
    let packing = Packing {
        lx_m: l,
        ly_m: l,
        z_bottom_m: 0.0,
        z_top_m: z_top,
        top_wall_vz_m_s: 0.0,
        spheres,
        steps: 0,
        final_kinetic_energy_j: 0.0,
    };
    let mut spec = case.shear_spec(&packing);
    spec.numerics.threads = 1;
    spec.record = granrheo_sim::RecordRequest::default();
    let (mut sys, _) = granrheo_sim::shear_system(&packing, &spec).map_err(|e| e.to_string())?;
    // A few steps first: the first neighbour build is not part of the steady cost.
    sys.advance(50).map_err(|e| e.to_string())?;
    let t0 = Instant::now();
    sys.advance(CALIBRATION_STEPS).map_err(|e| e.to_string())?;
    let seconds = t0.elapsed().as_secs_f64().max(1e-9);
    Ok(Speed {
        particle_steps_per_s: n as f64 * CALIBRATION_STEPS as f64 / seconds,
        source: SpeedSource::Calibration {
            spheres: n,
            steps: CALIBRATION_STEPS,
        },
    })
}

/// An estimated wall time in seconds for `remaining` node works run `jobs` at a time at
/// `speed` per run: the larger of the even split and the longest single node.
pub fn estimated_wall_s(remaining: &[Work], jobs: usize, speed: &Speed) -> f64 {
    let rate = speed.particle_steps_per_s.max(1e-9);
    let total: f64 = remaining.iter().map(|w| w.particle_steps() as f64).sum();
    let longest = remaining
        .iter()
        .map(|w| w.particle_steps() as f64)
        .fold(0.0, f64::max);
    let lanes = jobs.clamp(1, remaining.len().max(1)) as f64;
    (total / lanes).max(longest) / rate
}

/// Seconds as `42 s`, `6 min 03 s` or `2 h 05 min`.
pub fn human_duration(seconds: f64) -> String {
    let s = seconds.max(0.0).round() as u64;
    if s < 60 {
        format!("{s} s")
    } else if s < 3600 {
        format!("{} min {:02} s", s / 60, s % 60)
    } else {
        format!("{} h {:02} min", s / 3600, (s % 3600) / 60)
    }
}
