//! The campaign DAG: pack → shear → observe → fit → report, one node per stage key.
//!
//! A [`Dag`] is a list of [`Node`]s in a topological order (every dependency has a smaller
//! index), built from a campaign by the stages module. Nodes with the same stage and key (one
//! packing shared by a μ_p sweep) are merged. [`plan`] says for each node whether it is cached
//! or why it would run ([`DirtyReason`]); [`exec`] runs the missing nodes, independent ones in
//! parallel, under per-key locks.

use std::collections::BTreeMap;

pub mod exec;
pub mod plan;

pub use exec::{
    execute, is_storage_failure, ExecObserver, ExecReport, NodeOutcome, NodeRunner, RunContext,
};
pub use plan::{plan, DirtyReason, Force, NodeState};

pub use crate::key::Stage;

/// True for the stages that run once per case.
pub fn is_per_case(stage: Stage) -> bool {
    matches!(stage, Stage::Pack | Stage::Shear | Stage::Observe)
}

/// One node: a stage applied to exactly the inputs its key covers.
#[derive(Clone, Debug)]
pub struct Node<J> {
    /// Stage.
    pub stage: Stage,
    /// Stable label: the case id for per-case stages, the campaign name for aggregates, a
    /// packing label for shared packings.
    pub label: String,
    /// The stage key, hex.
    pub key: String,
    /// The stage's physics revision (in the key; recorded to explain reruns).
    pub revision: u32,
    /// The canonical inputs the key covers, flattened to `name → value` (for "why").
    pub inputs: BTreeMap<String, String>,
    /// The full canonical text the key hashes (header and upstream keys included); kept in the
    /// entry so that `verify` can recompute the key. Required: a node without it fails.
    pub canonical: String,
    /// Indices of upstream nodes (all smaller than this node's index), in reading order.
    pub deps: Vec<usize>,
    /// What the runner needs to compute the node.
    pub job: J,
}

/// A campaign's DAG in topological order.
#[derive(Clone, Debug)]
pub struct Dag<J> {
    /// Campaign name (node records are kept per campaign).
    pub campaign: String,
    /// Nodes; `deps` of node `i` are all `< i`.
    pub nodes: Vec<Node<J>>,
    /// (stage, key) → node index, so that merging a node is a lookup, not a scan (a 10⁴-case
    /// campaign has 2·10⁴ nodes).
    index: BTreeMap<(Stage, String), usize>,
}

impl<J> Dag<J> {
    /// An empty DAG for a campaign.
    pub fn new(campaign: &str) -> Self {
        Self {
            campaign: campaign.to_string(),
            nodes: Vec::new(),
            index: BTreeMap::new(),
        }
    }

    /// The index of the node of `stage` with `key`, if added.
    pub fn find(&self, stage: Stage, key: &str) -> Option<usize> {
        self.index.get(&(stage, key.to_owned())).copied()
    }

    /// Adds a node and returns its index; a node with the same stage and key as an existing
    /// one is merged into it (the existing index is returned).
    pub fn add(&mut self, node: Node<J>) -> usize {
        if let Some(&i) = self.index.get(&(node.stage, node.key.clone())) {
            return i;
        }
        assert!(
            node.deps.iter().all(|&d| d < self.nodes.len()),
            "dependencies must be added first"
        );
        self.index
            .insert((node.stage, node.key.clone()), self.nodes.len());
        self.nodes.push(node);
        self.nodes.len() - 1
    }

    /// The nodes with `keep[i]` and everything they (transitively) depend on, in the same
    /// order, deps renumbered: the DAG a job-array task computes.
    pub fn subset(&self, keep: &[bool]) -> Dag<J>
    where
        J: Clone,
    {
        let mut need = keep.to_vec();
        need.resize(self.nodes.len(), false);
        for i in (0..self.nodes.len()).rev() {
            if need[i] {
                for &d in &self.nodes[i].deps {
                    need[d] = true;
                }
            }
        }
        let mut new_index = vec![usize::MAX; self.nodes.len()];
        let mut out = Dag::new(&self.campaign);
        for (i, node) in self.nodes.iter().enumerate().filter(|(i, _)| need[*i]) {
            let mut n = node.clone();
            n.deps = node.deps.iter().map(|&d| new_index[d]).collect();
            new_index[i] = out.add(n);
        }
        out
    }

    /// Indices of the nodes that (transitively) depend on node `i`, `i` excluded.
    pub fn dependents(&self, i: usize) -> Vec<usize> {
        let mut hit = vec![false; self.nodes.len()];
        hit[i] = true;
        let mut out = Vec::new();
        for j in i + 1..self.nodes.len() {
            if self.nodes[j].deps.iter().any(|&d| hit[d]) {
                hit[j] = true;
                out.push(j);
            }
        }
        out
    }
}

/// The canonical inputs of a key as `name → value`, without the header and upstream keys
/// (those are reported as revision bumps and upstream changes): a node record's `inputs`.
pub fn key_inputs(canonical: &str) -> BTreeMap<String, String> {
    let mut m = flatten_canonical(canonical);
    m.retain(|k, _| k != "stage" && k != "physics_revision" && !k.starts_with("upstream."));
    m
}

/// Flattens canonical text (`path=tag:value` lines, see `canon`) into `path → value`, with
/// floats shown in plain shortest round-trip form (`1.5`, not `1.5e0`) and strings without
/// their length prefix.
pub fn flatten_canonical(text: &str) -> BTreeMap<String, String> {
    let mut out = BTreeMap::new();
    for line in text.lines() {
        if let Some((path, tagged)) = line.split_once('=') {
            let value = match tagged.split_once(':') {
                // Strings are length-prefixed (`s:5:hello`): drop the length.
                Some(("s", rest)) => rest.split_once(':').map_or(rest, |(_, s)| s).to_string(),
                Some(("f", v)) => v
                    .parse::<f64>()
                    .map_or_else(|_| v.to_string(), |x| format!("{x}")),
                Some((_, v)) => v.to_string(),
                None => tagged.to_string(),
            };
            out.insert(path.to_string(), value);
        }
    }
    out
}
