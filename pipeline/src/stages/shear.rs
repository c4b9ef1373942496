//! The shear stage: `granrheo_sim::shear` from the cached packing, recorded column by column.
//!
//! Artifacts (only what the run recorded — the record request follows from the manifest):
//! - `timeseries.parquet`: one row per scalar sample, every `Sample` field (`step`, `time_s`,
//!   `strain`, `height_m`, `top_force_{x,y,z}_n`, `bottom_force_{x,y,z}_n`,
//!   `kinetic_translational_j`, `kinetic_rotational_j`, `contacts`, `max_overlap_m`), plus
//!   `bulk_stress_{xx,xy,…,zz}_pa` only when the bulk stress was requested; the run summary
//!   (steps, dt, H₀, rebuilds) and the box as metadata.
//! - `frames.parquet`: one row per snapshot (`snapshot`, `step`, `time_s`, `strain`,
//!   `z_bottom_m`, `z_top_m`, `n_spheres`, `n_contacts`), when any snapshot was taken.
//! - `snapshots.parquet`: one row per sphere per snapshot (`snapshot` + every `SphereState`
//!   field), when particles were recorded.
//! - `contacts.parquet`: one row per touching pair per snapshot (`snapshot`, `tag_i`, `tag_j`,
//!   `f_n_n`, `f_t_{x,y,z}_n`, `delta_m`, `branch_{x,y,z}_m`), when contacts were recorded.
//! - `final_state.parquet` (the packing's columns and metadata, plus the `wall_speed_m_s` the
//!   velocities carry) and `final_springs.parquet` (`tag_i`, `tag_j`, `xi_{x,y,z}_m`): the
//!   last state, only for a case a chained case starts from.
//!
//! A chained case starts from its upstream case's final state instead of the packing. With
//! adaptive sampling the recorder checks the run every `check_every_strain` past the discarded
//! strain (`granrheo_analysis::stopping`) and ends it when the target is met; the time series'
//! metadata says why the run ended (`stop_reason`).

use std::collections::BTreeMap;
use std::time::Instant;

use granrheo_analysis::records::{ContactColumns, SnapshotFrame, SphereColumns, WallSeries};
use granrheo_analysis::stopping::{self, StopReason};
use granrheo_analysis::CaseMeta;
use granrheo_sim::record::{Recorder, Sample, ShearStart, ShearSummary, Snapshot, Spring};
use granrheo_sim::{SimError, SystemCheckpoint};
use serde::{Deserialize, Serialize};

use super::pack::{kind_code, packing_from_table, packing_table, push_sphere_columns};
use crate::cache::checkpoint::{CheckpointDir, CheckpointIndex, Loaded};
use crate::cache::Entry;
use crate::error::Result;
use crate::manifest::{AdaptiveStop, CaseStart, Checkpointing};
use crate::parquet_io::{ColumnValues, Table};

/// Scalar samples.
pub const TIMESERIES_FILE: &str = "timeseries.parquet";
/// One row per snapshot.
pub const FRAMES_FILE: &str = "frames.parquet";
/// The last state of a case a chained case starts from.
pub const FINAL_STATE_FILE: &str = "final_state.parquet";
/// The tangential springs of that state.
pub const FINAL_SPRINGS_FILE: &str = "final_springs.parquet";
/// Spheres of every snapshot.
pub const SNAPSHOTS_FILE: &str = "snapshots.parquet";
/// Contacts of every snapshot.
pub const CONTACTS_FILE: &str = "contacts.parquet";

const STRESS_NAMES: [&str; 9] = ["xx", "xy", "xz", "yx", "yy", "yz", "zx", "zy", "zz"];

/// Fewest snapshots past the discarded strain before an adaptive run may stop: the observe
/// stage's default fewest blocks of a snapshot series, so that φ_s, Z_c and Θ get an error bar.
pub const MIN_STOP_SNAPSHOTS: usize = 4;

/// The adaptive stop of one run: the rule, the case as the analysis sees it, the next check.
struct StopCheck {
    rule: AdaptiveStop,
    strain_discard: f64,
    meta: CaseMeta,
    next_check_strain: f64,
    stopped: bool,
}

/// A recorder that keeps everything the engine hands it, in columns.
pub struct ColumnRecorder<'a> {
    strain_total: f64,
    progress: &'a (dyn Fn(f64) + Sync),
    samples: Vec<Sample>,
    snapshots: Vec<Snapshot>,
    stop: Option<StopCheck>,
    final_state: Option<ShearStart>,
    checkpoints: Option<Checkpointer>,
}

/// A shear checkpoint's state: the engine's, and the adaptive stop's next check.
#[derive(Debug, Serialize, Deserialize)]
pub struct ShearState<S = SystemCheckpoint> {
    /// The engine's state.
    pub system: S,
    /// Strain of the adaptive stop's next check (None without adaptive sampling).
    pub next_check_strain: Option<f64>,
}

/// The samples and snapshots recorded between two checkpoints.
#[derive(Debug, Default, Serialize, Deserialize)]
pub struct RecordChunk<A = Vec<Sample>, B = Vec<Snapshot>> {
    /// Scalar samples.
    pub samples: A,
    /// Snapshots.
    pub snapshots: B,
}

/// A shear checkpoint read back.
pub type LoadedShear = Loaded<ShearState, RecordChunk>;

/// Writes the recorder's checkpoints when they are due (strain or wall clock).
struct Checkpointer {
    dir: CheckpointDir,
    policy: Checkpointing,
    /// Next checkpoint by strain (∞ when not by strain).
    next_strain: f64,
    last_at: Instant,
    /// When this part of the run began, and the compute time of the parts before it (from
    /// the checkpoint it resumed), s.
    part_started: Instant,
    earlier_s: f64,
    index: Option<CheckpointIndex>,
    samples_done: usize,
    snapshots_done: usize,
    /// Why checkpointing stopped (a failed write; the run itself goes on).
    failure: Option<String>,
}

impl Checkpointer {
    fn new(dir: CheckpointDir, policy: Checkpointing) -> Self {
        let mut c = Self {
            dir,
            policy,
            next_strain: f64::INFINITY,
            last_at: Instant::now(),
            part_started: Instant::now(),
            earlier_s: 0.0,
            index: None,
            samples_done: 0,
            snapshots_done: 0,
            failure: None,
        };
        c.schedule_after(0.0);
        c
    }

    /// The strain checkpoints fall on multiples of `every_strain`: the first one past `strain`.
    fn schedule_after(&mut self, strain: f64) {
        self.next_strain = match self.policy.every_strain {
            Some(every) => ((strain / every).floor() + 1.0) * every,
            None => f64::INFINITY,
        };
    }

    fn due(&self, strain: f64) -> bool {
        self.failure.is_none()
            && (strain >= self.next_strain
                || self
                    .policy
                    .every_minutes
                    .is_some_and(|m| self.last_at.elapsed().as_secs_f64() >= 60.0 * m))
    }
}

impl<'a> ColumnRecorder<'a> {
    /// A recorder reporting progress as strain / `strain_total`.
    pub fn new(strain_total: f64, progress: &'a (dyn Fn(f64) + Sync)) -> Self {
        Self {
            strain_total,
            progress,
            samples: Vec::new(),
            snapshots: Vec::new(),
            stop: None,
            final_state: None,
            checkpoints: None,
        }
    }

    /// Adds checkpoints into `dir` on `policy` (see `cache::checkpoint`).
    pub fn with_checkpoints(mut self, dir: CheckpointDir, policy: Checkpointing) -> Self {
        self.checkpoints = Some(Checkpointer::new(dir, policy));
        self
    }

    /// Puts back what the run had recorded at a checkpoint (call before resuming from it).
    pub fn resume_from(&mut self, loaded: LoadedShear) -> SystemCheckpoint {
        for chunk in loaded.records {
            self.samples.extend(chunk.samples);
            self.snapshots.extend(chunk.snapshots);
        }
        if let (Some(stop), Some(next)) = (&mut self.stop, loaded.state.next_check_strain) {
            stop.next_check_strain = next;
        }
        if let Some(c) = &mut self.checkpoints {
            c.schedule_after(loaded.index.strain);
            c.earlier_s = loaded.index.compute_s;
            c.index = Some(loaded.index);
            c.samples_done = self.samples.len();
            c.snapshots_done = self.snapshots.len();
        }
        loaded.state.system
    }

    /// Compute time of the parts of the run before the checkpoint it resumed from, s.
    pub fn earlier_compute_s(&self) -> f64 {
        self.checkpoints.as_ref().map_or(0.0, |c| c.earlier_s)
    }

    /// Why checkpointing stopped during the run, if it did.
    pub fn checkpoint_failure(&self) -> Option<&str> {
        self.checkpoints.as_ref()?.failure.as_deref()
    }

    /// Adds the adaptive stop: checks at `strain_discard + k · check_every_strain`, k ≥ 1.
    pub fn with_adaptive_stop(
        mut self,
        rule: AdaptiveStop,
        strain_discard: f64,
        meta: CaseMeta,
    ) -> Self {
        self.stop = Some(StopCheck {
            rule,
            strain_discard,
            meta,
            next_check_strain: strain_discard + rule.check_every_strain,
            stopped: false,
        });
        self
    }

    /// Why the run ended (after it did). An adaptive run at its cap is assessed once more on
    /// all its samples.
    pub fn stop_reason(
        &mut self,
    ) -> std::result::Result<StopReason, granrheo_analysis::AnalysisError> {
        let Some(stop) = &mut self.stop else {
            return Ok(StopReason::FixedStrain);
        };
        if stop.stopped {
            return Ok(StopReason::TargetMet);
        }
        let series = series_of(&self.samples);
        // A series the test cannot assess at the cap is "still drifting", not a lost run: the
        // observe stage reports what is wrong with it.
        let Ok(a) = stopping::assess(&series, &stop.meta) else {
            return Ok(StopReason::DriftingAtCap);
        };
        // Met at the last sample (never asked) is stationary too: cap reached.
        Ok(a.reason_at_cap())
    }

    /// Samples recorded so far.
    pub fn samples(&self) -> &[Sample] {
        &self.samples
    }

    /// Snapshots recorded so far.
    pub fn snapshots(&self) -> &[Snapshot] {
        &self.snapshots
    }
}

impl Recorder for ColumnRecorder<'_> {
    fn on_sample(&mut self, sample: &Sample) {
        self.samples.push(*sample);
    }

    fn on_snapshot(&mut self, snapshot: &Snapshot) {
        self.snapshots.push(snapshot.clone());
    }

    fn on_progress(&mut self, strain: f64) {
        if self.strain_total > 0.0 {
            (self.progress)(strain / self.strain_total);
        }
    }

    fn should_stop(&mut self) -> bool {
        let Some(stop) = &mut self.stop else {
            return false;
        };
        let Some(last) = self.samples.last() else {
            return false;
        };
        if last.strain < stop.next_check_strain {
            return false;
        }
        while stop.next_check_strain <= last.strain {
            stop.next_check_strain += stop.rule.check_every_strain;
        }
        // The snapshot observables (φ_s, Z_c, Θ) need a few steady snapshots too.
        if self
            .snapshots
            .iter()
            .filter(|s| s.strain >= stop.strain_discard)
            .count()
            < MIN_STOP_SNAPSHOTS
        {
            return false;
        }
        // An analysis error (a degenerate series) is "keep running": the observe stage
        // reports it on the whole run.
        let Ok(a) = stopping::assess(&series_of(&self.samples), &stop.meta) else {
            return false;
        };
        stop.stopped = a.target_met(stop.rule.target_mu_rel_se);
        stop.stopped
    }

    fn on_final_state(&mut self, state: &ShearStart) {
        self.final_state = Some(state.clone());
    }

    fn checkpoint_due(&mut self, strain: f64) -> bool {
        self.checkpoints.as_ref().is_some_and(|c| c.due(strain))
    }

    fn on_checkpoint(&mut self, checkpoint: &SystemCheckpoint) {
        let Some(c) = &mut self.checkpoints else {
            return;
        };
        let strain = self.samples.last().map_or(0.0, |s| s.strain);
        let state = ShearState {
            system: checkpoint,
            next_check_strain: self.stop.as_ref().map(|s| s.next_check_strain),
        };
        let chunk = RecordChunk {
            samples: &self.samples[c.samples_done..],
            snapshots: &self.snapshots[c.snapshots_done..],
        };
        let compute_s = c.earlier_s + c.part_started.elapsed().as_secs_f64();
        let at = (checkpoint.step, strain, compute_s);
        match c.dir.write(c.index.as_ref(), at, &state, &chunk) {
            Ok(index) => {
                c.index = Some(index);
                c.samples_done = self.samples.len();
                c.snapshots_done = self.snapshots.len();
                c.last_at = Instant::now();
                c.schedule_after(strain);
            }
            Err(e) => c.failure = Some(e.to_string()),
        }
    }
}

/// The analysis's wall series of the samples recorded so far.
fn series_of(samples: &[Sample]) -> WallSeries {
    let f = |g: &dyn Fn(&Sample) -> f64| samples.iter().map(g).collect::<Vec<f64>>();
    WallSeries {
        time_s: f(&|s| s.time_s),
        strain: f(&|s| s.strain),
        height_m: f(&|s| s.height_m),
        top_force_x_n: f(&|s| s.top_force_n[0]),
        top_force_y_n: f(&|s| s.top_force_n[1]),
        top_force_z_n: f(&|s| s.top_force_n[2]),
        bottom_force_x_n: f(&|s| s.bottom_force_n[0]),
        bottom_force_y_n: f(&|s| s.bottom_force_n[1]),
        bottom_force_z_n: f(&|s| s.bottom_force_n[2]),
        kinetic_translational_j: f(&|s| s.kinetic_translational_j),
        kinetic_rotational_j: f(&|s| s.kinetic_rotational_j),
        contacts: samples.iter().map(|s| s.contacts).collect(),
        bulk_stress_pa: None,
    }
}

/// The final state as its two tables (spheres with the box, springs).
pub fn final_state_tables(state: &ShearStart) -> (Table, Table) {
    let mut spheres = packing_table(&state.packing);
    spheres.set_meta("granrheo.table", "shear final state");
    spheres.set_meta("wall_speed_m_s", format!("{:?}", state.wall_speed_m_s));
    let sp = &state.springs;
    let f = |g: &dyn Fn(&Spring) -> f64| ColumnValues::F64(sp.iter().map(g).collect());
    let mut springs = Table::new();
    springs.push(
        "tag_i",
        ColumnValues::U32(sp.iter().map(|s| s.tag_i).collect()),
    );
    springs.push(
        "tag_j",
        ColumnValues::U32(sp.iter().map(|s| s.tag_j).collect()),
    );
    springs.push("xi_x_m", f(&|s| s.xi_m[0]));
    springs.push("xi_y_m", f(&|s| s.xi_m[1]));
    springs.push("xi_z_m", f(&|s| s.xi_m[2]));
    springs.set_meta("granrheo.table", "shear final springs");
    (spheres, springs)
}

/// A chained case's start from its upstream shear entry.
pub fn start_from_entry(entry: &Entry) -> Result<ShearStart> {
    let t = entry.read_table(FINAL_STATE_FILE)?;
    let packing = packing_from_table(&t)?;
    let wall_speed_m_s = t.meta_f64("wall_speed_m_s")?;
    let sp = entry.read_table(FINAL_SPRINGS_FILE)?;
    let (ti, tj) = (sp.u32s("tag_i")?, sp.u32s("tag_j")?);
    let (x, y, z) = (sp.f64s("xi_x_m")?, sp.f64s("xi_y_m")?, sp.f64s("xi_z_m")?);
    let springs = (0..sp.n_rows())
        .map(|k| Spring {
            tag_i: ti[k],
            tag_j: tj[k],
            xi_m: [x[k], y[k], z[k]],
        })
        .collect();
    Ok(ShearStart {
        packing,
        springs,
        wall_speed_m_s,
    })
}

/// Box and run facts written as metadata of the time series.
#[derive(Clone, Copy, Debug)]
pub struct ShearRunInfo {
    /// Periodic length in x, m.
    pub lx_m: f64,
    /// Periodic length in y, m.
    pub ly_m: f64,
    /// Relative wall speed U_w, m/s.
    pub wall_speed_m_s: f64,
    /// The engine's summary.
    pub summary: ShearSummary,
    /// Why the run ended.
    pub stop_reason: StopReason,
}

/// The scalar samples as a table (bulk stress columns only when every sample has them).
pub fn timeseries_table(samples: &[Sample], info: &ShearRunInfo) -> Table {
    let f = |g: &dyn Fn(&Sample) -> f64| ColumnValues::F64(samples.iter().map(g).collect());
    let mut t = Table::new();
    t.push(
        "step",
        ColumnValues::U64(samples.iter().map(|s| s.step).collect()),
    );
    t.push("time_s", f(&|s| s.time_s));
    t.push("strain", f(&|s| s.strain));
    t.push("height_m", f(&|s| s.height_m));
    for (k, axis) in ["x", "y", "z"].iter().enumerate() {
        t.push(&format!("top_force_{axis}_n"), f(&|s| s.top_force_n[k]));
    }
    for (k, axis) in ["x", "y", "z"].iter().enumerate() {
        t.push(
            &format!("bottom_force_{axis}_n"),
            f(&|s| s.bottom_force_n[k]),
        );
    }
    t.push("kinetic_translational_j", f(&|s| s.kinetic_translational_j));
    t.push("kinetic_rotational_j", f(&|s| s.kinetic_rotational_j));
    t.push(
        "contacts",
        ColumnValues::U64(samples.iter().map(|s| s.contacts).collect()),
    );
    t.push("max_overlap_m", f(&|s| s.max_overlap_m));
    if !samples.is_empty() && samples.iter().all(|s| s.bulk_stress_pa.is_some()) {
        for (k, name) in STRESS_NAMES.iter().enumerate() {
            t.push(
                &format!("bulk_stress_{name}_pa"),
                f(&|s| s.bulk_stress_pa.map_or(f64::NAN, |b| b[k])),
            );
        }
    }
    t.set_meta("granrheo.table", "shear timeseries");
    t.set_meta("lx_m", format!("{:?}", info.lx_m));
    t.set_meta("ly_m", format!("{:?}", info.ly_m));
    t.set_meta("wall_speed_m_s", format!("{:?}", info.wall_speed_m_s));
    t.set_meta("steps", info.summary.steps);
    t.set_meta("dt_s", format!("{:?}", info.summary.dt_s));
    t.set_meta(
        "initial_height_m",
        format!("{:?}", info.summary.initial_height_m),
    );
    t.set_meta("neighbour_rebuilds", info.summary.neighbour_rebuilds);
    // Only adaptive runs say it: a fixed-strain run's metadata is what it always was.
    if info.stop_reason != StopReason::FixedStrain {
        t.set_meta("stop_reason", info.stop_reason.name());
    }
    t
}

/// Why the run of a cached time series ended (`fixed_strain` when it does not say).
pub fn stop_reason_of(t: &Table) -> Result<StopReason> {
    let Ok(name) = t.meta("stop_reason") else {
        return Ok(StopReason::FixedStrain);
    };
    StopReason::from_name(name).ok_or_else(|| crate::error::Error::Parquet {
        path: TIMESERIES_FILE.into(),
        message: format!("metadata key `stop_reason` = {name:?} is not a known stop reason"),
    })
}

/// Snapshot tables: (frames, spheres if any, contacts if any).
pub fn snapshot_tables(snapshots: &[Snapshot]) -> (Table, Option<Table>, Option<Table>) {
    let mut frames = Table::new();
    frames.push(
        "snapshot",
        ColumnValues::U32((0..snapshots.len() as u32).collect()),
    );
    frames.push(
        "step",
        ColumnValues::U64(snapshots.iter().map(|s| s.step).collect()),
    );
    frames.push(
        "time_s",
        ColumnValues::F64(snapshots.iter().map(|s| s.time_s).collect()),
    );
    frames.push(
        "strain",
        ColumnValues::F64(snapshots.iter().map(|s| s.strain).collect()),
    );
    frames.push(
        "z_bottom_m",
        ColumnValues::F64(snapshots.iter().map(|s| s.z_bottom_m).collect()),
    );
    frames.push(
        "z_top_m",
        ColumnValues::F64(snapshots.iter().map(|s| s.z_top_m).collect()),
    );
    frames.push(
        "n_spheres",
        ColumnValues::U64(snapshots.iter().map(|s| s.spheres.len() as u64).collect()),
    );
    frames.push(
        "n_contacts",
        ColumnValues::U64(snapshots.iter().map(|s| s.contacts.len() as u64).collect()),
    );
    frames.set_meta("granrheo.table", "shear snapshot frames");

    let spheres = if snapshots.iter().any(|s| !s.spheres.is_empty()) {
        let mut index = Vec::new();
        let mut all = Vec::new();
        for (i, s) in snapshots.iter().enumerate() {
            index.extend(std::iter::repeat_n(i as u32, s.spheres.len()));
            all.extend_from_slice(&s.spheres);
        }
        let mut t = Table::new();
        t.push("snapshot", ColumnValues::U32(index));
        push_sphere_columns(&mut t, &all);
        t.set_meta("granrheo.table", "shear snapshot spheres");
        Some(t)
    } else {
        None
    };

    let contacts = if snapshots.iter().any(|s| !s.contacts.is_empty()) {
        let mut index = Vec::new();
        let mut all = Vec::new();
        for (i, s) in snapshots.iter().enumerate() {
            index.extend(std::iter::repeat_n(i as u32, s.contacts.len()));
            all.extend_from_slice(&s.contacts);
        }
        let f = |g: &dyn Fn(&granrheo_sim::record::ContactState) -> f64| {
            ColumnValues::F64(all.iter().map(g).collect())
        };
        let mut t = Table::new();
        t.push("snapshot", ColumnValues::U32(index));
        t.push(
            "tag_i",
            ColumnValues::U32(all.iter().map(|c| c.tag_i).collect()),
        );
        t.push(
            "tag_j",
            ColumnValues::U32(all.iter().map(|c| c.tag_j).collect()),
        );
        t.push("f_n_n", f(&|c| c.f_n_n));
        t.push("f_t_x_n", f(&|c| c.f_t_n[0]));
        t.push("f_t_y_n", f(&|c| c.f_t_n[1]));
        t.push("f_t_z_n", f(&|c| c.f_t_n[2]));
        t.push("delta_m", f(&|c| c.delta_m));
        t.push("branch_x_m", f(&|c| c.branch_m[0]));
        t.push("branch_y_m", f(&|c| c.branch_m[1]));
        t.push("branch_z_m", f(&|c| c.branch_m[2]));
        t.set_meta("granrheo.table", "shear snapshot contacts");
        Some(t)
    } else {
        None
    };
    (frames, spheres, contacts)
}

/// Summary facts of a shear run for `meta.toml`.
pub fn shear_summary(
    samples: &[Sample],
    snapshots: &[Snapshot],
    summary: &ShearSummary,
) -> BTreeMap<String, String> {
    let mut s = BTreeMap::new();
    s.insert("steps".into(), summary.steps.to_string());
    s.insert("dt_s".into(), format!("{:.3e}", summary.dt_s));
    s.insert("samples".into(), samples.len().to_string());
    s.insert("snapshots".into(), snapshots.len().to_string());
    if let Some(last) = samples.last() {
        s.insert("strain".into(), format!("{:.3}", last.strain));
    }
    let _ = kind_code; // (sphere kinds are written through push_sphere_columns)
    s
}

/// The analysis's wall series from a cached time series.
pub fn wall_series(t: &Table) -> Result<WallSeries> {
    let v = |n: &str| t.f64s(n).map(<[f64]>::to_vec);
    let bulk = if t.column("bulk_stress_xx_pa").is_some() {
        let cols: Vec<&[f64]> = STRESS_NAMES
            .iter()
            .map(|n| t.f64s(&format!("bulk_stress_{n}_pa")))
            .collect::<Result<_>>()?;
        Some(
            (0..t.n_rows())
                .map(|i| std::array::from_fn(|k| cols[k][i]))
                .collect(),
        )
    } else {
        None
    };
    Ok(WallSeries {
        time_s: v("time_s")?,
        strain: v("strain")?,
        height_m: v("height_m")?,
        top_force_x_n: v("top_force_x_n")?,
        top_force_y_n: v("top_force_y_n")?,
        top_force_z_n: v("top_force_z_n")?,
        bottom_force_x_n: v("bottom_force_x_n")?,
        bottom_force_y_n: v("bottom_force_y_n")?,
        bottom_force_z_n: v("bottom_force_z_n")?,
        kinetic_translational_j: v("kinetic_translational_j")?,
        kinetic_rotational_j: v("kinetic_rotational_j")?,
        contacts: t.u64s("contacts")?.to_vec(),
        bulk_stress_pa: bulk,
    })
}

/// Row ranges of each snapshot index in a table sorted by `snapshot`.
fn ranges_by_snapshot(index: &[u32], n_frames: usize) -> Vec<std::ops::Range<usize>> {
    let mut out = vec![0..0; n_frames];
    let mut start = 0;
    while start < index.len() {
        let s = index[start];
        let mut end = start;
        while end < index.len() && index[end] == s {
            end += 1;
        }
        if let Some(r) = out.get_mut(s as usize) {
            *r = start..end;
        }
        start = end;
    }
    out
}

/// Which parts of the snapshots to load.
#[derive(Clone, Copy, Debug, Default)]
pub struct FrameParts {
    /// Load sphere columns.
    pub spheres: bool,
    /// Load contact columns.
    pub contacts: bool,
}

/// The analysis's snapshot frames from a cached shear entry (empty when it has none).
pub fn snapshot_frames(entry: &Entry, parts: FrameParts) -> Result<Vec<SnapshotFrame>> {
    if !entry.has(FRAMES_FILE) {
        return Ok(Vec::new());
    }
    let series_meta = entry.read_table(TIMESERIES_FILE)?;
    let lx_m = series_meta.meta_f64("lx_m")?;
    let ly_m = series_meta.meta_f64("ly_m")?;
    let wall_speed_m_s = series_meta.meta_f64("wall_speed_m_s")?;
    let frames = entry.read_table(FRAMES_FILE)?;
    let n = frames.n_rows();
    let (time, strain) = (frames.f64s("time_s")?, frames.f64s("strain")?);
    let (zb, zt) = (frames.f64s("z_bottom_m")?, frames.f64s("z_top_m")?);
    let mut out: Vec<SnapshotFrame> = (0..n)
        .map(|i| SnapshotFrame {
            time_s: time[i],
            strain: strain[i],
            lx_m,
            ly_m,
            z_bottom_m: zb[i],
            z_top_m: zt[i],
            wall_speed_m_s,
            ..Default::default()
        })
        .collect();
    if parts.spheres && entry.has(SNAPSHOTS_FILE) {
        let t = entry.read_table(SNAPSHOTS_FILE)?;
        let ranges = ranges_by_snapshot(t.u32s("snapshot")?, n);
        let (tag, kind) = (t.u32s("tag")?, t.u8s("kind")?);
        let col = |name: &str| t.f64s(name);
        let (r, x, y, z) = (col("radius_m")?, col("x_m")?, col("y_m")?, col("z_m")?);
        let (vx, vy, vz) = (col("vx_m_s")?, col("vy_m_s")?, col("vz_m_s")?);
        let (wx, wy, wz) = (
            col("omega_x_rad_s")?,
            col("omega_y_rad_s")?,
            col("omega_z_rad_s")?,
        );
        for (frame, range) in out.iter_mut().zip(ranges) {
            frame.spheres = SphereColumns {
                tag: tag[range.clone()].to_vec(),
                kind: kind[range.clone()].to_vec(),
                radius_m: r[range.clone()].to_vec(),
                pos_m: range.clone().map(|i| [x[i], y[i], z[i]]).collect(),
                vel_m_s: range.clone().map(|i| [vx[i], vy[i], vz[i]]).collect(),
                omega_rad_s: range.map(|i| [wx[i], wy[i], wz[i]]).collect(),
            };
        }
    }
    if parts.contacts && entry.has(CONTACTS_FILE) {
        let t = entry.read_table(CONTACTS_FILE)?;
        let ranges = ranges_by_snapshot(t.u32s("snapshot")?, n);
        let (ti, tj) = (t.u32s("tag_i")?, t.u32s("tag_j")?);
        let col = |name: &str| t.f64s(name);
        let (fnn, ftx, fty, ftz) = (
            col("f_n_n")?,
            col("f_t_x_n")?,
            col("f_t_y_n")?,
            col("f_t_z_n")?,
        );
        let (d, bx, by, bz) = (
            col("delta_m")?,
            col("branch_x_m")?,
            col("branch_y_m")?,
            col("branch_z_m")?,
        );
        for (frame, range) in out.iter_mut().zip(ranges) {
            frame.contacts = ContactColumns {
                tag_i: ti[range.clone()].to_vec(),
                tag_j: tj[range.clone()].to_vec(),
                f_n_n: fnn[range.clone()].to_vec(),
                f_t_n: range.clone().map(|i| [ftx[i], fty[i], ftz[i]]).collect(),
                delta_m: d[range.clone()].to_vec(),
                branch_m: range.map(|i| [bx[i], by[i], bz[i]]).collect(),
            };
        }
    }
    Ok(out)
}

/// The node's checkpoint, if one verifies; an unusable one is removed with a note saying why.
fn resume_point(ctx: &crate::dag::RunContext<'_>) -> Option<LoadedShear> {
    match ctx.checkpoints.load::<ShearState, RecordChunk>() {
        Ok(loaded) => loaded,
        Err(why) => {
            (ctx.note)(&format!(
                "its checkpoint is unusable ({why}); computing from the start"
            ));
            let _ = ctx.checkpoints.remove();
            None
        }
    }
}

/// Computes a shear node from its packing, or a chained case from its upstream's final state.
/// A node killed while running resumes from its last checkpoint, to the same bytes.
pub fn run(
    case: &crate::manifest::Case,
    threads: super::EngineThreads,
    ctx: &crate::dag::RunContext<'_>,
) -> std::result::Result<BTreeMap<String, String>, crate::error::BoxedSource> {
    let start = match case.start {
        CaseStart::Packing => ShearStart::from_packing(packing_from_table(
            &super::single_upstream(ctx).read_table(super::pack::PACKING_FILE)?,
        )?),
        // deps = [pack, upstream shear] (stages::campaign_dag).
        CaseStart::Chain { .. } => start_from_entry(&ctx.upstream[1])?,
    };
    let packing = &start.packing;
    let mut spec = case.shear_spec(packing);
    spec.numerics.threads = threads.for_spheres(packing.spheres.len());
    let new_recorder = || {
        let mut r = ColumnRecorder::new(spec.strain_total, ctx.progress)
            .with_checkpoints(ctx.checkpoints.clone(), case.protocol.checkpoint);
        if let Some(rule) = case.protocol.adaptive {
            let meta =
                super::observe::case_meta(case, spec.wall_speed_m_s, packing.lx_m, packing.ly_m);
            r = r.with_adaptive_stop(rule, case.protocol.strain_discard, meta);
        }
        r
    };
    let mut recorder = new_recorder();
    let summary = match resume_point(ctx) {
        Some(loaded) => {
            let (strain, step) = (loaded.index.strain, loaded.index.step);
            let system = recorder.resume_from(loaded);
            match granrheo_sim::resume_shear(&start, &spec, &mut recorder, &system) {
                Err(SimError::InvalidCheckpoint { reason }) => {
                    (ctx.note)(&format!(
                        "its checkpoint does not fit this run ({reason}); computing from the start"
                    ));
                    ctx.checkpoints.remove()?;
                    recorder = new_recorder();
                    granrheo_sim::shear_from(&start, &spec, &mut recorder)?
                }
                other => {
                    (ctx.note)(&format!(
                        "resumed from its checkpoint at strain {strain:.3} (step {step})"
                    ));
                    other?
                }
            }
        }
        None => granrheo_sim::shear_from(&start, &spec, &mut recorder)?,
    };
    ctx.out.add_earlier_compute_s(recorder.earlier_compute_s());
    if let Some(why) = recorder.checkpoint_failure() {
        (ctx.note)(&format!("checkpoints stopped during the run: {why}"));
    }
    let stop_reason = recorder.stop_reason()?;
    let info = ShearRunInfo {
        lx_m: packing.lx_m,
        ly_m: packing.ly_m,
        wall_speed_m_s: spec.wall_speed_m_s,
        summary,
        stop_reason,
    };
    ctx.out
        .write_table(TIMESERIES_FILE, &timeseries_table(&recorder.samples, &info))?;
    if !recorder.snapshots.is_empty() {
        let (frames, spheres, contacts) = snapshot_tables(&recorder.snapshots);
        ctx.out.write_table(FRAMES_FILE, &frames)?;
        if let Some(t) = spheres {
            ctx.out.write_table(SNAPSHOTS_FILE, &t)?;
        }
        if let Some(t) = contacts {
            ctx.out.write_table(CONTACTS_FILE, &t)?;
        }
    }
    if let Some(state) = &recorder.final_state {
        let (spheres, springs) = final_state_tables(state);
        ctx.out.write_table(FINAL_STATE_FILE, &spheres)?;
        ctx.out.write_table(FINAL_SPRINGS_FILE, &springs)?;
    }
    let mut out = shear_summary(&recorder.samples, &recorder.snapshots, &summary);
    // Beside the entry's wall time, which depends on it (no artifact does).
    out.insert("engine_threads".into(), spec.numerics.threads.to_string());
    if stop_reason != StopReason::FixedStrain {
        out.insert("stop_reason".into(), stop_reason.name().into());
    }
    Ok(out)
}
