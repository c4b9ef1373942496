//! The DAG and its cache with a small deterministic runner (no engine): cache hits on rerun,
//! the `DirtyReason` after each kind of edit, checksum mismatches named and recomputed,
//! atomic commits, failure isolation, `-j` invariance of the bytes, `verify` and `gc`.
//!
//! The runner computes a table from the node's inputs and its upstream tables, so the bytes
//! of every entry depend on exactly what the key covers — like the real stages. What this does
//! not establish: anything about the engine or the analysis (see the CLI tests).

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::atomic::{AtomicUsize, Ordering};

use granrheo_pipeline::cache::verify::{gc, verify_all};
use granrheo_pipeline::cache::{CacheStore, Lookup};
use granrheo_pipeline::dag::{
    execute, plan, Dag, DirtyReason, Force, Node, NodeOutcome, NodeRunner, NodeState, RunContext,
    Stage,
};
use granrheo_pipeline::error::BoxedSource;
use granrheo_pipeline::parquet_io::{ColumnValues, Table};

static DIRS: AtomicUsize = AtomicUsize::new(0);

/// A fresh, empty results directory under the system temp dir.
fn temp_results(tag: &str) -> PathBuf {
    let n = DIRS.fetch_add(1, Ordering::Relaxed);
    let dir =
        std::env::temp_dir().join(format!("granrheo-dagtest-{tag}-{}-{n}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Toy job: how many values to produce, and whether to fail.
#[derive(Clone, Copy, Debug)]
struct Toy {
    fail: bool,
    /// Fail as a full disk does.
    disk_full: bool,
}

struct ToyRunner;

impl NodeRunner<Toy> for ToyRunner {
    fn run(
        &self,
        node: &Node<Toy>,
        ctx: &RunContext<'_>,
    ) -> Result<BTreeMap<String, String>, BoxedSource> {
        if node.job.fail {
            return Err("toy failure on purpose".into());
        }
        if node.job.disk_full {
            return Err(Box::new(granrheo_pipeline::error::Error::io(
                ctx.out.dir(),
                "write",
                std::io::Error::from(std::io::ErrorKind::StorageFull),
            )));
        }
        let scale: f64 = node.inputs.get("scale").map_or(1.0, |s| s.parse().unwrap());
        let mut acc = 0.0;
        for up in ctx.upstream {
            acc += up
                .read_table("values.parquet")?
                .f64s("value_m")?
                .iter()
                .sum::<f64>();
        }
        let values: Vec<f64> = (0..200).map(|i| scale * (i as f64).sqrt() + acc).collect();
        (ctx.progress)(1.0);
        let t = Table::new().with("value_m", ColumnValues::F64(values));
        ctx.out.write_table("values.parquet", &t)?;
        Ok(BTreeMap::new())
    }
}

/// A node whose key is blake3 over stage, revision, inputs and upstream keys (the real
/// key's shape).
fn toy_node(
    dag: &Dag<Toy>,
    stage: Stage,
    label: &str,
    scale: f64,
    revision: u32,
    deps: Vec<usize>,
) -> Node<Toy> {
    let mut inputs = BTreeMap::new();
    inputs.insert("scale".to_string(), format!("{scale}"));
    // Canonical text as the campaign stages write it (header, inputs, upstream keys), so that
    // the cache can check each entry's key against it.
    let mut canonical = format!(
        "stage=s:{}:{}\nphysics_revision=u:{revision}\nscale=f:{scale:?}\n",
        stage.name().len(),
        stage.name()
    );
    for (k, &d) in deps.iter().enumerate() {
        canonical.push_str(&format!("upstream.{k}=s:64:{}\n", dag.nodes[d].key));
    }
    let key = granrheo_pipeline::key::key_of_canonical(stage.name(), &canonical)
        .expect("a campaign stage");
    Node {
        stage,
        label: label.into(),
        key,
        revision,
        inputs,
        canonical,
        deps,
        job: Toy {
            fail: false,
            disk_full: false,
        },
    }
}

/// pack(p) → shear(a), shear(b) → fit.
fn toy_dag(scale_a: f64, pack_revision: u32) -> Dag<Toy> {
    let mut dag = Dag::new("toy");
    let n = toy_node(&dag, Stage::Pack, "p", 1.0, pack_revision, vec![]);
    let p = dag.add(n);
    let n = toy_node(&dag, Stage::Shear, "a", scale_a, 1, vec![p]);
    let a = dag.add(n);
    let n = toy_node(&dag, Stage::Shear, "b", 3.0, 1, vec![p]);
    let b = dag.add(n);
    let n = toy_node(&dag, Stage::Fit, "toy", 1.0, 1, vec![a, b]);
    dag.add(n);
    dag
}

fn run(dag: &Dag<Toy>, store: &CacheStore, jobs: usize) -> Vec<NodeOutcome> {
    let forced = vec![false; dag.nodes.len()];
    execute(
        dag,
        store,
        &forced,
        jobs,
        &ToyRunner,
        &granrheo_pipeline::dag::exec::Silent,
    )
    .outcomes
}

fn computed(outcomes: &[NodeOutcome]) -> usize {
    outcomes
        .iter()
        .filter(|o| matches!(o, NodeOutcome::Computed { .. }))
        .count()
}

fn all_artifact_bytes(store: &CacheStore) -> BTreeMap<String, Vec<u8>> {
    let mut out = BTreeMap::new();
    for (stage, key) in store.entries().unwrap() {
        let dir = store.entry_dir(&stage, &key);
        for name in granrheo_pipeline::cache::store::sorted_dir_names(&dir).unwrap() {
            if name != "meta.toml" {
                out.insert(
                    format!("{stage}/{key}/{name}"),
                    std::fs::read(dir.join(&name)).unwrap(),
                );
            }
        }
    }
    out
}

#[test]
fn second_run_recomputes_nothing() {
    let results = temp_results("rerun");
    let store = CacheStore::open(&results).unwrap();
    let dag = toy_dag(2.0, 1);
    assert_eq!(computed(&run(&dag, &store, 2)), 4);
    assert!(plan(&dag, Some(&store), &Force::default())
        .iter()
        .all(|s| *s == NodeState::Cached));
    let again = run(&dag, &store, 2);
    assert_eq!(computed(&again), 0);
    assert!(again.iter().all(|o| matches!(o, NodeOutcome::Cached)));
    std::fs::remove_dir_all(&results).unwrap();
}

#[test]
fn dirty_reason_after_each_kind_of_edit() {
    let results = temp_results("why");
    let store = CacheStore::open(&results).unwrap();
    let none = Force::default();
    let dag = toy_dag(2.0, 1);
    // Never run: every node is new.
    assert!(plan(&dag, Some(&store), &none)
        .iter()
        .all(|s| *s == NodeState::Dirty(DirtyReason::New)));
    run(&dag, &store, 1);

    // An input of shear `a` changed: `a` names it with old and new value; the fit, whose own
    // inputs did not change, reports its upstream; pack and shear `b` stay cached.
    let edited = toy_dag(2.5, 1);
    let states = plan(&edited, Some(&store), &none);
    assert_eq!(states[0], NodeState::Cached);
    assert_eq!(
        states[1],
        NodeState::Dirty(DirtyReason::InputChanged {
            field: "scale".into(),
            old: "2".into(),
            new: "2.5".into(),
            others: 0
        })
    );
    assert_eq!(states[2], NodeState::Cached);
    assert_eq!(
        states[3],
        NodeState::Dirty(DirtyReason::UpstreamChanged {
            stage: "shear".into(),
            label: "a".into()
        })
    );

    // Reverting the edit finds the old entries again (content addressing).
    assert!(plan(&dag, Some(&store), &none)
        .iter()
        .all(|s| *s == NodeState::Cached));

    // A physics revision bump of the pack stage.
    let bumped = toy_dag(2.0, 2);
    let states = plan(&bumped, Some(&store), &none);
    assert_eq!(
        states[0],
        NodeState::Dirty(DirtyReason::RevisionBumped { old: 1, new: 2 })
    );
    assert_eq!(
        states[1],
        NodeState::Dirty(DirtyReason::UpstreamChanged {
            stage: "pack".into(),
            label: "p".into()
        })
    );

    // An artifact removed from the cache.
    std::fs::remove_dir_all(store.entry_dir("shear", &dag.nodes[2].key)).unwrap();
    assert_eq!(
        plan(&dag, Some(&store), &none)[2],
        NodeState::Dirty(DirtyReason::ArtifactMissing)
    );

    // An artifact's bytes altered: the file is named.
    let file = store
        .entry_dir("shear", &dag.nodes[1].key)
        .join("values.parquet");
    let mut bytes = std::fs::read(&file).unwrap();
    bytes[10] ^= 1;
    std::fs::write(&file, &bytes).unwrap();
    assert_eq!(
        plan(&dag, Some(&store), &none)[1],
        NodeState::Dirty(DirtyReason::ChecksumMismatch { file })
    );

    // --force by stage and by label.
    let by_stage = Force {
        stages: vec![Stage::Fit],
        labels: vec![],
    };
    assert_eq!(
        plan(&dag, Some(&store), &by_stage)[3],
        NodeState::Dirty(DirtyReason::Forced)
    );
    let by_label = Force {
        stages: vec![],
        labels: vec!["p".into()],
    };
    assert_eq!(
        plan(&dag, Some(&store), &by_label)[0],
        NodeState::Dirty(DirtyReason::Forced)
    );
    std::fs::remove_dir_all(&results).unwrap();
}

#[test]
fn checksum_mismatch_is_recomputed_never_used() {
    let results = temp_results("mismatch");
    let store = CacheStore::open(&results).unwrap();
    let dag = toy_dag(2.0, 1);
    run(&dag, &store, 1);
    let file = store
        .entry_dir("pack", &dag.nodes[0].key)
        .join("values.parquet");
    let good = std::fs::read(&file).unwrap();
    let mut bad = good.clone();
    let mid = bad.len() / 2;
    bad[mid] ^= 0x55;
    std::fs::write(&file, &bad).unwrap();
    // Reading it through the store is an error naming the file.
    match store.lookup("pack", &dag.nodes[0].key) {
        Lookup::Invalid(e) => assert!(e.to_string().contains(&file.display().to_string()), "{e}"),
        other => panic!("altered entry must not be a hit: {other:?}"),
    }
    // The run recomputes exactly that node (its downstream keys are unchanged and cached).
    let outcomes = run(&dag, &store, 1);
    assert!(matches!(outcomes[0], NodeOutcome::Computed { .. }));
    assert_eq!(computed(&outcomes), 1);
    assert_eq!(std::fs::read(&file).unwrap(), good);
    assert!(verify_all(&store).unwrap().is_sound());
    std::fs::remove_dir_all(&results).unwrap();
}

#[test]
fn parallel_jobs_give_identical_bytes() {
    let make = || {
        let mut dag = Dag::new("wide");
        let mut leaves = Vec::new();
        for i in 0..8 {
            let n = toy_node(
                &dag,
                Stage::Shear,
                &format!("c{i}"),
                1.0 + i as f64,
                1,
                vec![],
            );
            leaves.push(dag.add(n));
        }
        let n = toy_node(&dag, Stage::Fit, "wide", 1.0, 1, leaves);
        dag.add(n);
        dag
    };
    let (r1, r4) = (temp_results("j1"), temp_results("j4"));
    let (s1, s4) = (
        CacheStore::open(&r1).unwrap(),
        CacheStore::open(&r4).unwrap(),
    );
    run(&make(), &s1, 1);
    run(&make(), &s4, 4);
    let (b1, b4) = (all_artifact_bytes(&s1), all_artifact_bytes(&s4));
    // Nine entries, each with its artifact and its inputs.canon.
    assert_eq!(b1.len(), 18);
    assert_eq!(b1, b4);
    for r in [r1, r4] {
        std::fs::remove_dir_all(r).unwrap();
    }
}

#[test]
fn a_failed_node_skips_only_its_dependents() {
    let results = temp_results("fail");
    let store = CacheStore::open(&results).unwrap();
    let mut dag = toy_dag(2.0, 1);
    dag.nodes[1].job.fail = true;
    let outcomes = run(&dag, &store, 2);
    assert!(
        matches!(&outcomes[1], NodeOutcome::Failed(e) if e.to_string().contains("toy failure"))
    );
    assert!(matches!(outcomes[0], NodeOutcome::Computed { .. }));
    assert!(matches!(outcomes[2], NodeOutcome::Computed { .. }));
    assert!(matches!(outcomes[3], NodeOutcome::Skipped { upstream: 1 }));
    // The failure left nothing under its key and nothing in tmp/.
    assert!(matches!(
        store.lookup("shear", &dag.nodes[1].key),
        Lookup::Missing
    ));
    assert!(
        granrheo_pipeline::cache::store::sorted_dir_names(&store.root().join("tmp"))
            .unwrap()
            .is_empty()
    );
    std::fs::remove_dir_all(&results).unwrap();
}

#[test]
fn reliability_a_full_disk_stops_scheduling_new_nodes() {
    let results = temp_results("full");
    let store = CacheStore::open(&results).unwrap();
    let mut dag = toy_dag(2.0, 1);
    dag.nodes[1].job.disk_full = true;
    // One worker: node 2 (independent of node 1) would start after it, and must not.
    let outcomes = run(&dag, &store, 1);
    assert!(matches!(outcomes[0], NodeOutcome::Computed { .. }));
    assert!(matches!(&outcomes[1], NodeOutcome::Failed(e)
        if granrheo_pipeline::dag::is_storage_failure(e)));
    assert!(
        matches!(outcomes[2], NodeOutcome::Skipped { upstream: 1 }),
        "{:?}",
        outcomes[2]
    );
    assert!(matches!(outcomes[3], NodeOutcome::Skipped { upstream: 1 }));
    // An ordinary failure does not stop independent work (see above).
    assert!(!granrheo_pipeline::dag::is_storage_failure(
        &granrheo_pipeline::error::Error::io(
            &results,
            "write",
            std::io::Error::from(std::io::ErrorKind::PermissionDenied),
        )
    ));
    std::fs::remove_dir_all(&results).unwrap();
}

#[test]
fn verify_and_gc_on_a_small_cache() {
    let results = temp_results("gc");
    let store = CacheStore::open(&results).unwrap();
    let dag = toy_dag(2.0, 1);
    run(&dag, &store, 1);
    run(&toy_dag(7.0, 1), &store, 1); // supersedes shear `a` and the fit
    let report = verify_all(&store).unwrap();
    assert!(report.is_sound());
    assert_eq!(report.entries, 6);
    // Leftovers of a killed run: a temporary directory of a dead pid, a stale lock, an old
    // layout version.
    let dead = store.root().join("tmp").join("4194305-0-shear");
    std::fs::create_dir_all(&dead).unwrap();
    std::fs::write(
        store.root().join("locks").join("shear-x.lock"),
        "4194305 1\n",
    )
    .unwrap();
    std::fs::create_dir_all(results.join("cache-v0")).unwrap();
    let removed = gc(&store, false).unwrap();
    // Old shear `a` and old fit are unreferenced; pack, shear `b` and the new pair are kept.
    assert_eq!(removed.kept_entries, 4);
    assert!(removed.removed.contains(&dead));
    assert!(removed.removed.contains(&results.join("cache-v0")));
    assert!(removed
        .removed
        .contains(&store.entry_dir("shear", &dag.nodes[1].key)));
    assert!(!dead.exists() && !results.join("cache-v0").exists());
    assert!(plan(&toy_dag(7.0, 1), Some(&store), &Force::default())
        .iter()
        .all(|s| *s == NodeState::Cached));
    // Verify names an altered file.
    let file = store
        .entry_dir("pack", &dag.nodes[0].key)
        .join("values.parquet");
    let mut bytes = std::fs::read(&file).unwrap();
    bytes[20] ^= 2;
    std::fs::write(&file, &bytes).unwrap();
    let report = verify_all(&store).unwrap();
    assert_eq!(report.problems.len(), 1);
    assert!(report.problems[0].contains(&file.display().to_string()));
    std::fs::remove_dir_all(&results).unwrap();
}
