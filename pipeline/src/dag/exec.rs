//! Running a DAG: every node that has no verified entry is computed, independent nodes in
//! parallel on `jobs` workers, each under its key's lock.
//!
//! Per node: look the key up (a verified hit is used as is); otherwise take the key's lock
//! without blocking — a key locked by another live process is set aside and retried later,
//! so two processes on one results directory split the work and never compute a key twice;
//! under the lock look again (the other process may have finished it), remove an unusable
//! entry, compute into a temporary directory and commit. Results never depend on `jobs` or
//! on the order workers pick nodes: each node reads only its upstream entries.

use std::collections::BTreeMap;
use std::sync::{Condvar, Mutex};
use std::time::{Duration, Instant};

use super::{Dag, Node, Stage};
use crate::cache::checkpoint::CheckpointDir;
use crate::cache::lock::TryLock;
use crate::cache::{
    CacheStore, Entry, EntryInfo, EntryWriter, InputKey, KeyLock, Lookup, NodeRecord,
};
use crate::error::{BoxedSource, Error};

/// How long a node whose key another process holds is set aside before the next try.
const BUSY_RETRY: Duration = Duration::from_millis(100);

/// What a runner gets besides the node.
pub struct RunContext<'a> {
    /// Verified entries of the node's dependencies, in `node.deps` order.
    pub upstream: &'a [Entry],
    /// Where to write the node's artifact files.
    pub out: &'a EntryWriter,
    /// Reports progress in [0, 1] (per-case bars).
    pub progress: &'a (dyn Fn(f64) + Sync),
    /// Where the node may keep a checkpoint to resume from after a kill (removed once the
    /// node's entry is committed).
    pub checkpoints: &'a CheckpointDir,
    /// A line for the user about this node (e.g. that it resumes from a checkpoint).
    pub note: &'a (dyn Fn(&str) + Sync),
}

/// Computes nodes. Returns a small summary (shown by `status`, kept in `meta.toml`).
pub trait NodeRunner<J>: Sync {
    /// Computes `node` from its upstream entries into `ctx.out`.
    fn run(
        &self,
        node: &Node<J>,
        ctx: &RunContext<'_>,
    ) -> Result<BTreeMap<String, String>, BoxedSource>;
}

/// How a node ended.
#[derive(Debug)]
pub enum NodeOutcome {
    /// Computed by this process.
    Computed {
        /// Wall time, s.
        wall_s: f64,
    },
    /// A verified entry existed.
    Cached,
    /// Another process computed it while we waited for its lock.
    CachedByOther,
    /// It failed (the error names stage, case and key).
    Failed(Error),
    /// Not attempted: an upstream node failed.
    Skipped {
        /// Index of the failed upstream node.
        upstream: usize,
    },
}

/// Hooks for progress display.
pub trait ExecObserver: Sync {
    /// A node starts computing.
    fn started(&self, _index: usize, _stage: Stage, _label: &str) {}
    /// Progress of a computing node in [0, 1].
    fn progress(&self, _index: usize, _fraction: f64) {}
    /// A line about a computing node (a resume from its checkpoint, say).
    fn note(&self, _index: usize, _stage: Stage, _label: &str, _text: &str) {}
    /// A node ended (any outcome).
    fn finished(
        &self,
        _index: usize,
        _stage: Stage,
        _label: &str,
        _key: &str,
        _outcome: &NodeOutcome,
        _entry: Option<&Entry>,
    ) {
    }
    /// A key is locked by another process; we do other work meanwhile.
    fn busy_elsewhere(&self, _index: usize, _pid: u32) {}
    /// Node `index` failed to write to storage (`error`); no new node will start.
    fn halted(&self, _index: usize, _error: &Error) {}
}

/// An observer that shows nothing.
pub struct Silent;
impl ExecObserver for Silent {}

/// Outcomes of one execution, in node order.
#[derive(Debug)]
pub struct ExecReport {
    /// One outcome per node.
    pub outcomes: Vec<NodeOutcome>,
    /// Entries of the nodes that completed (computed or cached), by node index.
    pub entries: Vec<Option<Entry>>,
}

impl ExecReport {
    /// Number of nodes computed by this process.
    pub fn computed(&self) -> usize {
        self.outcomes
            .iter()
            .filter(|o| matches!(o, NodeOutcome::Computed { .. }))
            .count()
    }

    /// Number of nodes that failed or were skipped.
    pub fn failures(&self) -> (usize, usize) {
        let failed = self
            .outcomes
            .iter()
            .filter(|o| matches!(o, NodeOutcome::Failed(_)))
            .count();
        let skipped = self
            .outcomes
            .iter()
            .filter(|o| matches!(o, NodeOutcome::Skipped { .. }))
            .count();
        (failed, skipped)
    }

    /// `Ok` when every node completed, else [`Error::NodesFailed`].
    pub fn ok(&self) -> Result<(), Error> {
        let (failed, skipped) = self.failures();
        if failed + skipped == 0 {
            Ok(())
        } else {
            Err(Error::NodesFailed { failed, skipped })
        }
    }
}

enum Slot {
    Waiting { retry_after: Option<Instant> },
    Running,
    Done,
    Failed,
}

struct Shared {
    slots: Vec<Slot>,
    entries: Vec<Option<Entry>>,
    outcomes: Vec<Option<NodeOutcome>>,
    running: usize,
    /// The node whose storage failure stopped the scheduling of new nodes.
    halted: Option<usize>,
}

/// True when `e` (or an error it wraps) is a failure of the storage itself — a full disk, an
/// exceeded quota, a read-only file system — which every later node would hit again.
pub fn is_storage_failure(e: &Error) -> bool {
    let mut cur: Option<&(dyn std::error::Error + 'static)> = Some(e);
    while let Some(err) = cur {
        if let Some(io) = err.downcast_ref::<std::io::Error>() {
            use std::io::ErrorKind::*;
            // ENOSPC 28, EROFS 30, EDQUOT 122 on Linux.
            if matches!(io.kind(), StorageFull | QuotaExceeded | ReadOnlyFilesystem)
                || matches!(io.raw_os_error(), Some(28 | 30 | 122))
            {
                return true;
            }
        }
        cur = err.source();
    }
    false
}

enum Pick {
    Node(usize),
    Wait(Option<Duration>),
    Finished,
}

fn pick<J>(dag: &Dag<J>, s: &mut Shared) -> Pick {
    let now = Instant::now();
    let mut soonest: Option<Duration> = None;
    let mut any_waiting = false;
    for i in 0..dag.nodes.len() {
        let Slot::Waiting { retry_after } = s.slots[i] else {
            continue;
        };
        if let Some(h) = s.halted {
            s.slots[i] = Slot::Failed;
            s.outcomes[i] = Some(NodeOutcome::Skipped { upstream: h });
            continue;
        }
        // An upstream failure skips this node.
        if let Some(&bad) = dag.nodes[i]
            .deps
            .iter()
            .find(|&&d| matches!(s.slots[d], Slot::Failed))
        {
            s.slots[i] = Slot::Failed;
            s.outcomes[i] = Some(NodeOutcome::Skipped { upstream: bad });
            continue;
        }
        any_waiting = true;
        if !dag.nodes[i]
            .deps
            .iter()
            .all(|&d| matches!(s.slots[d], Slot::Done))
        {
            continue;
        }
        match retry_after {
            Some(t) if t > now => {
                let left = t - now;
                soonest = Some(soonest.map_or(left, |s: Duration| s.min(left)));
            }
            _ => {
                s.slots[i] = Slot::Running;
                s.running += 1;
                return Pick::Node(i);
            }
        }
    }
    if !any_waiting && s.running == 0 {
        Pick::Finished
    } else {
        Pick::Wait(soonest)
    }
}

enum Attempt {
    Done(Box<Entry>, NodeOutcome),
    Busy(u32),
    Failed(Error),
}

fn node_record<J>(dag: &Dag<J>, i: usize) -> NodeRecord {
    let node = &dag.nodes[i];
    NodeRecord {
        stage: node.stage.name().to_string(),
        label: node.label.clone(),
        key: node.key.clone(),
        physics_revision: node.revision,
        upstream: node
            .deps
            .iter()
            .map(|&d| InputKey {
                stage: dag.nodes[d].stage.name().to_string(),
                key: dag.nodes[d].key.clone(),
            })
            .collect(),
        inputs: node.inputs.clone(),
    }
}

#[allow(clippy::too_many_arguments)]
fn attempt<J>(
    dag: &Dag<J>,
    i: usize,
    store: &CacheStore,
    upstream: &[Entry],
    forced: bool,
    runner: &dyn NodeRunner<J>,
    observer: &dyn ExecObserver,
) -> Attempt {
    let node = &dag.nodes[i];
    let stage = node.stage.name();
    let checkpoints = CheckpointDir::new(store.root(), stage, &node.key);
    if !forced {
        if let Lookup::Hit(entry) = store.lookup(stage, &node.key) {
            // A kill between a commit and the checkpoint's removal leaves it spent.
            if checkpoints.path().exists() {
                let _ = checkpoints.remove();
            }
            return Attempt::Done(Box::new(entry), NodeOutcome::Cached);
        }
    }
    let lock_path = store
        .root()
        .join(crate::cache::store::LOCK_DIR)
        .join(format!("{stage}-{}.lock", node.key));
    let _lock: KeyLock = match KeyLock::try_acquire(&lock_path) {
        Ok(TryLock::Acquired(lock)) => lock,
        Ok(TryLock::Busy(pid)) => return Attempt::Busy(pid),
        Err(e) => return Attempt::Failed(e),
    };
    if !forced {
        if let Lookup::Hit(entry) = store.lookup(stage, &node.key) {
            return Attempt::Done(Box::new(entry), NodeOutcome::CachedByOther);
        }
    }
    // Invalidate before rebuilding: an unusable entry never survives next to a fresh one.
    if let Err(e) = store.invalidate(stage, &node.key) {
        return Attempt::Failed(e);
    }
    observer.started(i, node.stage, &node.label);
    let started = Instant::now();
    let writer = match store.begin(stage, &node.key) {
        Ok(w) => w,
        Err(e) => return Attempt::Failed(e),
    };
    let progress = |f: f64| observer.progress(i, f);
    let (node_stage, label) = (node.stage, node.label.as_str());
    let note = |text: &str| observer.note(i, node_stage, label, text);
    // A forced recompute (verify --recompute) computes from the start, never from a
    // checkpoint.
    if forced {
        if let Err(e) = checkpoints.remove() {
            return Attempt::Failed(e);
        }
    }
    let ctx = RunContext {
        upstream,
        out: &writer,
        progress: &progress,
        checkpoints: &checkpoints,
        note: &note,
    };
    let stage_error = |source: BoxedSource| Error::Stage {
        stage: stage.to_string(),
        label: node.label.clone(),
        key: node.key.clone(),
        source,
    };
    // Every entry keeps the canonical text its key hashes (the cache refuses one without it):
    // a node without it is a bug of its DAG, failed here rather than recomputed every run.
    if node.canonical.is_empty() {
        return Attempt::Failed(stage_error(
            "the node has no canonical inputs, so its entry could not be verified".into(),
        ));
    }
    let summary = match runner.run(node, &ctx) {
        Ok(s) => s,
        Err(source) => return Attempt::Failed(stage_error(source)),
    };
    let info = EntryInfo {
        label: node.label.clone(),
        physics_revision: node.revision,
        inputs: node_record(dag, i).upstream,
        summary,
        canonical: Some(node.canonical.clone()),
    };
    match writer.commit(info) {
        Ok(entry) => {
            // The entry is in place: the checkpoint is spent (a leftover is removed by gc).
            let _ = checkpoints.remove();
            Attempt::Done(
                Box::new(entry),
                NodeOutcome::Computed {
                    wall_s: started.elapsed().as_secs_f64(),
                },
            )
        }
        Err(e) => Attempt::Failed(e),
    }
}

/// Runs every node of `dag` that has no verified entry (and every node `forced` marks), on
/// `jobs` parallel workers. Failures do not stop independent work; dependents of a failed
/// node are skipped.
pub fn execute<J: Sync>(
    dag: &Dag<J>,
    store: &CacheStore,
    forced: &[bool],
    jobs: usize,
    runner: &dyn NodeRunner<J>,
    observer: &dyn ExecObserver,
) -> ExecReport {
    let n = dag.nodes.len();
    let shared = Mutex::new(Shared {
        slots: (0..n)
            .map(|_| Slot::Waiting { retry_after: None })
            .collect(),
        entries: vec![None; n],
        outcomes: (0..n).map(|_| None).collect(),
        running: 0,
        halted: None,
    });
    let wake = Condvar::new();
    let worker = || loop {
        let (i, upstream) = {
            let mut s = shared.lock().expect("scheduler lock");
            loop {
                match pick(dag, &mut s) {
                    Pick::Node(i) => {
                        let upstream: Vec<Entry> = dag.nodes[i]
                            .deps
                            .iter()
                            .map(|&d| s.entries[d].clone().expect("done node has an entry"))
                            .collect();
                        break (i, upstream);
                    }
                    Pick::Finished => {
                        wake.notify_all();
                        return;
                    }
                    Pick::Wait(None) => s = wake.wait(s).expect("scheduler lock"),
                    Pick::Wait(Some(d)) => s = wake.wait_timeout(s, d).expect("scheduler lock").0,
                }
            }
        };
        let forced_i = forced.get(i).copied().unwrap_or(false);
        let result = attempt(dag, i, store, &upstream, forced_i, runner, observer);
        let node = &dag.nodes[i];
        let mut s = shared.lock().expect("scheduler lock");
        s.running -= 1;
        match result {
            Attempt::Done(entry, outcome) => {
                if let Err(e) = store.write_node_record(&dag.campaign, &node_record(dag, i)) {
                    observer.finished(
                        i,
                        node.stage,
                        &node.label,
                        &node.key,
                        &NodeOutcome::Failed(e),
                        None,
                    );
                }
                observer.finished(
                    i,
                    node.stage,
                    &node.label,
                    &node.key,
                    &outcome,
                    Some(&entry),
                );
                s.slots[i] = Slot::Done;
                s.entries[i] = Some(*entry);
                s.outcomes[i] = Some(outcome);
            }
            Attempt::Busy(pid) => {
                observer.busy_elsewhere(i, pid);
                s.slots[i] = Slot::Waiting {
                    retry_after: Some(Instant::now() + BUSY_RETRY),
                };
            }
            Attempt::Failed(e) => {
                if s.halted.is_none() && is_storage_failure(&e) {
                    s.halted = Some(i);
                    observer.halted(i, &e);
                }
                let outcome = NodeOutcome::Failed(e);
                observer.finished(i, node.stage, &node.label, &node.key, &outcome, None);
                s.slots[i] = Slot::Failed;
                s.outcomes[i] = Some(outcome);
            }
        }
        wake.notify_all();
    };
    std::thread::scope(|scope| {
        for _ in 0..jobs.max(1) {
            scope.spawn(worker);
        }
    });
    let s = shared.into_inner().expect("scheduler lock");
    let outcomes = s
        .outcomes
        .into_iter()
        .map(|o| o.expect("every node ends"))
        .collect();
    ExecReport {
        outcomes,
        entries: s.entries,
    }
}
