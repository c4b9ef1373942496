//! Per-node "why" records (cargo's fingerprint sidecar): for every node of every campaign that
//! has run, the key it last had, its physics revision, its upstream keys and a flat list of
//! its canonical inputs. `plan` compares a node's current inputs with this record to say *why*
//! it would run ("input `mu_p` changed 0.1 → 0.2", "physics revision 3 → 4"), and `gc` keeps
//! the entries these records point at.
//!
//! Path: `<cache>/nodes/<campaign>/<stage>/<label>.toml` (label sanitised for file names).
//!
//! `import` writes an [`ImportRecord`] per imported entry instead, under
//! `<cache>/imports/<campaign>/<stage>/<label>/<key>.toml` (one per bundle entry, so that two
//! bundles of a campaign keep each other's entries), so that `gc` keeps what was imported until
//! a run of the same node here records its own: writing a run record removes that node's
//! import records. `plan` reads only the run records.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::meta::InputKey;
use super::store::{sorted_dir_names, write_atomic, CacheStore, IMPORTS_DIR, NODES_DIR};
use crate::error::{Error, Result};

/// The last recorded state of one node.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NodeRecord {
    /// Stage name.
    pub stage: String,
    /// Node label (case id or campaign name).
    pub label: String,
    /// Key the node had when it last completed, hex.
    pub key: String,
    /// Physics revision it had.
    pub physics_revision: u32,
    /// Upstream keys it had.
    pub upstream: Vec<InputKey>,
    /// Its canonical inputs, flattened to `name = value` text.
    pub inputs: BTreeMap<String, String>,
}

/// The node of an imported entry, as the bundle's index names it (campaign included, since the
/// directory name is sanitised).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ImportRecord {
    /// Campaign the bundle was exported from.
    pub campaign: String,
    /// The node, as a run would have recorded it.
    pub node: NodeRecord,
}

fn file_label(label: &str) -> String {
    let safe: String = label
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || "-_.=".contains(c) {
                c
            } else {
                '_'
            }
        })
        .collect();
    let short: String = safe.chars().take(80).collect();
    let h = blake3::hash(label.as_bytes()).to_hex();
    format!("{short}-{}", &h[..8])
}

impl CacheStore {
    fn node_path(&self, campaign: &str, stage: &str, label: &str) -> PathBuf {
        record_path(&self.root().join(NODES_DIR), campaign, stage, label)
    }

    /// The record of a node, if it ever completed (an unreadable record counts as none).
    pub fn node_record(&self, campaign: &str, stage: &str, label: &str) -> Option<NodeRecord> {
        let text = std::fs::read_to_string(self.node_path(campaign, stage, label)).ok()?;
        toml::from_str(&text).ok()
    }

    /// Writes (atomically) the record of a node that just completed or was found cached.
    pub fn write_node_record(&self, campaign: &str, record: &NodeRecord) -> Result<()> {
        let path = self.node_path(campaign, &record.stage, &record.label);
        if self
            .node_record(campaign, &record.stage, &record.label)
            .as_ref()
            == Some(record)
        {
            return Ok(());
        }
        let parent = path.parent().expect("node path has a parent");
        std::fs::create_dir_all(parent).map_err(|e| Error::io(parent, "create directory", e))?;
        let text = toml::to_string(record).expect("NodeRecord serialises");
        write_atomic(&path, text.as_bytes())?;
        // This node has now run here: its import records (if any) are superseded.
        let imported = self.import_dir(campaign, &record.stage, &record.label);
        match std::fs::remove_dir_all(&imported) {
            Ok(()) => Ok(()),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(()),
            Err(e) => Err(Error::io(&imported, "remove", e)),
        }
    }

    /// The directory of a node's import records.
    fn import_dir(&self, campaign: &str, stage: &str, label: &str) -> PathBuf {
        self.root()
            .join(IMPORTS_DIR)
            .join(file_label(campaign))
            .join(stage)
            .join(file_label(label))
    }

    /// Every node record in the cache (all campaigns), in path order.
    pub fn all_node_records(&self) -> Result<Vec<(PathBuf, NodeRecord)>> {
        let base = self.root().join(NODES_DIR);
        let mut out = Vec::new();
        for campaign in sorted_dir_names(&base)? {
            out.extend(records_under::<NodeRecord>(
                &base.join(&campaign),
                "node record",
                "fix or delete it (a run rewrites it)",
            )?);
        }
        Ok(out)
    }

    /// Writes (atomically) the record of an entry `import` added or found present.
    pub fn write_import_record(&self, campaign: &str, node: &NodeRecord) -> Result<()> {
        let path = self
            .import_dir(campaign, &node.stage, &node.label)
            .join(format!("{}.toml", node.key));
        let parent = path.parent().expect("record path has a parent");
        std::fs::create_dir_all(parent).map_err(|e| Error::io(parent, "create directory", e))?;
        let record = ImportRecord {
            campaign: campaign.to_string(),
            node: node.clone(),
        };
        let text = toml::to_string(&record).expect("ImportRecord serialises");
        write_atomic(&path, text.as_bytes())
    }

    /// Every import record in the cache, in path order.
    pub fn all_import_records(&self) -> Result<Vec<(PathBuf, ImportRecord)>> {
        let base = self.root().join(IMPORTS_DIR);
        let mut out = Vec::new();
        for campaign in sorted_dir_names(&base)? {
            for stage in sorted_dir_names(&base.join(&campaign))? {
                out.extend(records_under::<ImportRecord>(
                    &base.join(&campaign).join(&stage),
                    "import record",
                    "delete it, or import its bundle again",
                )?);
            }
        }
        Ok(out)
    }
}

fn record_path(base: &Path, campaign: &str, stage: &str, label: &str) -> PathBuf {
    base.join(file_label(campaign))
        .join(stage)
        .join(format!("{}.toml", file_label(label)))
}

/// The records `<base>/<group>/<name>.toml`, in path order. An unreadable one is an error
/// naming it (`what` it is and the `remedy`): `gc` keeps what records point at, so it must not
/// guess.
fn records_under<T: serde::de::DeserializeOwned>(
    base: &Path,
    what: &str,
    remedy: &str,
) -> Result<Vec<(PathBuf, T)>> {
    let mut out = Vec::new();
    for group in sorted_dir_names(base)? {
        let dir = base.join(&group);
        for name in sorted_dir_names(&dir)? {
            let path = dir.join(&name);
            if !name.ends_with(".toml") {
                continue;
            }
            let text = std::fs::read_to_string(&path).map_err(|e| Error::io(&path, "read", e))?;
            let record = toml::from_str(&text).map_err(|e| Error::Meta {
                path: path.clone(),
                message: format!("unreadable {what} ({e}); {remedy}"),
            })?;
            out.push((path, record));
        }
    }
    Ok(out)
}
