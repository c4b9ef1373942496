//! The dry run: for every node, cached or why it would run.
//!
//! A node is cached when an entry under its key exists and every file hashes to its recorded
//! digest. Otherwise the node's record (what it had when it last completed, see
//! `cache::nodes`) tells why: never run, an input changed (first differing input named with
//! old and new value), an upstream key changed, the physics revision was bumped, the artifact
//! is missing, or an artifact's checksum does not match.

use std::fmt;
use std::path::PathBuf;

use super::{Dag, Node, Stage};
use crate::cache::{CacheStore, Lookup};
use crate::error::Error;

/// Why a node would run.
#[derive(Clone, Debug, PartialEq)]
pub enum DirtyReason {
    /// The node never completed in this results directory.
    New,
    /// One of the node's own inputs changed (the first in name order; `others` more).
    InputChanged {
        /// Dotted input name.
        field: String,
        /// Value last time (`(none)` if the input is new).
        old: String,
        /// Value now (`(none)` if the input was removed).
        new: String,
        /// Further inputs that changed too.
        others: usize,
    },
    /// An upstream artifact's key changed.
    UpstreamChanged {
        /// The upstream stage.
        stage: String,
        /// The upstream node's label (a chained case's upstream case id, a packing's label).
        label: String,
    },
    /// The stage's physics revision was bumped.
    RevisionBumped {
        /// Revision last time.
        old: u32,
        /// Revision now.
        new: u32,
    },
    /// The key is the same as last time but its entry is gone.
    ArtifactMissing,
    /// The entry exists but a file's bytes changed.
    ChecksumMismatch {
        /// The altered file.
        file: PathBuf,
    },
    /// The entry exists but cannot be used (unreadable or inconsistent `meta.toml`, a
    /// missing or unrecorded file).
    EntryInvalid {
        /// What is wrong, naming the file.
        message: String,
    },
    /// The key changed although no recorded input did (e.g. the key's definition changed).
    KeyChanged,
    /// `--force` named this node's stage or case.
    Forced,
}

impl fmt::Display for DirtyReason {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            DirtyReason::New => write!(f, "new"),
            DirtyReason::InputChanged {
                field,
                old,
                new,
                others,
            } => {
                write!(f, "input changed: `{field}` {old} → {new}")?;
                if *others > 0 {
                    write!(f, " (and {others} more)")?;
                }
                Ok(())
            }
            DirtyReason::UpstreamChanged { stage, label } => {
                write!(
                    f,
                    "input changed: upstream {stage} {label} artifact changed"
                )
            }
            DirtyReason::RevisionBumped { old, new } => {
                write!(f, "revision bumped: physics revision {old} → {new}")
            }
            DirtyReason::ArtifactMissing => write!(f, "artifact missing"),
            DirtyReason::ChecksumMismatch { file } => {
                write!(f, "checksum mismatch: {}", file.display())
            }
            DirtyReason::EntryInvalid { message } => write!(f, "invalid entry: {message}"),
            DirtyReason::KeyChanged => write!(f, "key changed"),
            DirtyReason::Forced => write!(f, "forced"),
        }
    }
}

/// A node's state in a plan.
#[derive(Clone, Debug, PartialEq)]
pub enum NodeState {
    /// A verified entry exists under the node's key.
    Cached,
    /// The node would run.
    Dirty(DirtyReason),
}

impl NodeState {
    /// True when the node would run.
    pub fn is_dirty(&self) -> bool {
        matches!(self, NodeState::Dirty(_))
    }
}

/// What `--force` names.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Force {
    /// Every node of these stages.
    pub stages: Vec<Stage>,
    /// Every node with these labels (case ids).
    pub labels: Vec<String>,
}

impl Force {
    /// True if the node is forced.
    pub fn forces<J>(&self, node: &Node<J>) -> bool {
        self.stages.contains(&node.stage) || self.labels.iter().any(|l| l == &node.label)
    }
}

/// The state of one node, given the cache.
pub fn node_state<J>(
    campaign: &str,
    node: &Node<J>,
    store: Option<&CacheStore>,
    force: &Force,
) -> NodeState {
    if force.forces(node) {
        return NodeState::Dirty(DirtyReason::Forced);
    }
    let Some(store) = store else {
        return NodeState::Dirty(DirtyReason::New);
    };
    match store.lookup(node.stage.name(), &node.key) {
        Lookup::Hit(_) => return NodeState::Cached,
        Lookup::Invalid(Error::ChecksumMismatch { file, .. }) => {
            return NodeState::Dirty(DirtyReason::ChecksumMismatch { file })
        }
        Lookup::Invalid(e) => {
            return NodeState::Dirty(DirtyReason::EntryInvalid {
                message: e.to_string(),
            })
        }
        Lookup::Missing => {}
    }
    let Some(record) = store.node_record(campaign, node.stage.name(), &node.label) else {
        return NodeState::Dirty(DirtyReason::New);
    };
    if record.key == node.key {
        return NodeState::Dirty(DirtyReason::ArtifactMissing);
    }
    if record.physics_revision != node.revision {
        return NodeState::Dirty(DirtyReason::RevisionBumped {
            old: record.physics_revision,
            new: node.revision,
        });
    }
    let mut changed = Vec::new();
    for (name, value) in &node.inputs {
        match record.inputs.get(name) {
            Some(old) if old == value => {}
            Some(old) => changed.push((name.clone(), old.clone(), value.clone())),
            None => changed.push((name.clone(), "(none)".into(), value.clone())),
        }
    }
    for (name, old) in &record.inputs {
        if !node.inputs.contains_key(name) {
            changed.push((name.clone(), old.clone(), "(none)".into()));
        }
    }
    changed.sort();
    if let Some((field, old, new)) = changed.first().cloned() {
        return NodeState::Dirty(DirtyReason::InputChanged {
            field,
            old,
            new,
            others: changed.len() - 1,
        });
    }
    NodeState::Dirty(DirtyReason::KeyChanged)
}

/// The dry run over a DAG: one state per node, in node order. Upstream-key changes are
/// reported by [`DirtyReason::UpstreamChanged`] when the node's own inputs are unchanged.
pub fn plan<J>(dag: &Dag<J>, store: Option<&CacheStore>, force: &Force) -> Vec<NodeState> {
    let mut states: Vec<NodeState> = Vec::with_capacity(dag.nodes.len());
    for node in &dag.nodes {
        let mut state = node_state(&dag.campaign, node, store, force);
        if state == NodeState::Dirty(DirtyReason::KeyChanged) {
            // Own inputs and revision unchanged: the key moved because an upstream key did.
            if let Some(store) = store {
                if let Some(record) =
                    store.node_record(&dag.campaign, node.stage.name(), &node.label)
                {
                    let recorded: std::collections::BTreeSet<(&str, &str)> = record
                        .upstream
                        .iter()
                        .map(|u| (u.stage.as_str(), u.key.as_str()))
                        .collect();
                    for &d in &node.deps {
                        let dep = &dag.nodes[d];
                        if !recorded.contains(&(dep.stage.name(), dep.key.as_str())) {
                            state = NodeState::Dirty(DirtyReason::UpstreamChanged {
                                stage: dep.stage.name().into(),
                                label: dep.label.clone(),
                            });
                            break;
                        }
                    }
                }
            }
        }
        states.push(state);
    }
    states
}
