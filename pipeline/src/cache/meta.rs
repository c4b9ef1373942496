//! `meta.toml`: what a cache entry is (stage, key, inputs, physics revision), what it holds
//! (blake3 and size of every file) and how it was made (wall time, crate version). Nothing in
//! here feeds a key; wall time and versions are for people.

use std::collections::BTreeMap;
use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

/// Name of the metadata file inside each entry directory.
pub const META_FILE: &str = "meta.toml";

/// The on-disk layout version of entries (also in the cache root's directory name).
pub const LAYOUT_VERSION: u32 = 1;

/// Digest of one artifact file.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FileDigest {
    /// blake3 of the file's bytes, hex.
    pub blake3: String,
    /// Size in bytes.
    pub bytes: u64,
}

/// One upstream artifact this entry was computed from.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InputKey {
    /// Upstream stage name.
    pub stage: String,
    /// Upstream key, hex.
    pub key: String,
}

/// Contents of `meta.toml`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EntryMeta {
    /// Layout version ([`LAYOUT_VERSION`]).
    pub layout: u32,
    /// Stage name.
    pub stage: String,
    /// This entry's key, hex.
    pub key: String,
    /// Human label of the node that produced it (case id or campaign name).
    pub label: String,
    /// Physics revision of the stage when the entry was written.
    pub physics_revision: u32,
    /// Version of the granrheo-pipeline crate that wrote it.
    pub crate_version: String,
    /// Wall time of the computation, s, summed over the parts of a run resumed from
    /// checkpoints (not part of any key).
    pub wall_time_s: f64,
    /// Upstream artifacts, in the order the stage reads them.
    pub inputs: Vec<InputKey>,
    /// Every artifact file of the entry, by file name (sorted).
    pub files: BTreeMap<String, FileDigest>,
    /// Small stage-specific facts for status displays (e.g. steps, dt), as text.
    #[serde(default)]
    pub summary: BTreeMap<String, String>,
}

impl EntryMeta {
    /// CPU seconds the entry took: its wall time × the engine threads it ran (`engine_threads`
    /// of the summary; 1 where it is not recorded: non-engine stages, and entries written
    /// before it was). The pool's threads spin while they wait, so this counts them busy.
    pub fn cpu_s(&self) -> f64 {
        let threads = self
            .summary
            .get("engine_threads")
            .and_then(|t| t.parse::<u32>().ok())
            .unwrap_or(1);
        self.wall_time_s * f64::from(threads.max(1))
    }

    /// Reads and parses a `meta.toml`.
    pub fn read(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, "read", e))?;
        let meta: EntryMeta = toml::from_str(&text).map_err(|e| Error::Meta {
            path: path.into(),
            message: e.to_string(),
        })?;
        if meta.layout != LAYOUT_VERSION {
            return Err(Error::Meta {
                path: path.into(),
                message: format!(
                    "layout {} (this build reads layout {LAYOUT_VERSION})",
                    meta.layout
                ),
            });
        }
        Ok(meta)
    }

    /// The TOML text of this meta.
    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("EntryMeta serialises")
    }
}

/// blake3 (hex) and size of a file's bytes.
pub fn digest_file(path: &Path) -> Result<FileDigest> {
    let mut file = std::fs::File::open(path).map_err(|e| Error::io(path, "open", e))?;
    let mut hasher = blake3::Hasher::new();
    let bytes = std::io::copy(&mut file, &mut hasher).map_err(|e| Error::io(path, "read", e))?;
    Ok(FileDigest {
        blake3: hasher.finalize().to_hex().to_string(),
        bytes,
    })
}
