//! Checkpoints of running shear nodes: `<results>/cache-v1/checkpoints/<stage>/<key>/`.
//!
//! A checkpoint is not an artifact: no key, no export, no bundle. It lets a killed run go on
//! where it was, to the same bytes as a run never stopped (the engine's
//! `SystemCheckpoint` and the recorder's data up to that step). Layout of one node's
//! directory:
//! - `records-<k>.bin`: the samples and snapshots recorded between checkpoint k − 1 and k
//!   (postcard), so each checkpoint writes only what is new;
//! - `state-<k>.bin`: the state at checkpoint k (postcard), the previous one removed;
//! - `index.toml`: written last (atomically), names checkpoint k and the blake3 and size of
//!   every file it needs, with the node's key, this layout's format and the granrheo version.
//!
//! A kill at any moment leaves an index that names files which are all present: the new ones
//! are written before the index points at them, the old state is removed after. Reading
//! verifies every digest; a checkpoint that does not verify, or one of another key, format or
//! version, is unusable (the run starts over and says why), never half used.

use std::path::{Path, PathBuf};

use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};

use super::store::write_atomic;
use crate::error::{Error, Result};

/// Directory of the checkpoints inside the cache root.
pub const CHECKPOINT_DIR: &str = "checkpoints";
/// The index of one node's checkpoint.
pub const INDEX_FILE: &str = "index.toml";
/// Layout of the checkpoint files (bump on any change of what they hold).
pub const FORMAT: u32 = 1;

/// One file a checkpoint needs.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct CheckpointFile {
    /// File name inside the node's checkpoint directory.
    pub name: String,
    /// blake3, hex.
    pub blake3: String,
    /// Size, bytes.
    pub bytes: u64,
}

/// `index.toml`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CheckpointIndex {
    /// [`FORMAT`] of the files.
    pub format: u32,
    /// granrheo version that wrote them.
    pub granrheo_version: String,
    /// The node's key.
    pub key: String,
    /// Checkpoint number (1, 2, …).
    pub checkpoint: u32,
    /// Step of the run at the checkpoint.
    pub step: u64,
    /// Strain at the checkpoint.
    pub strain: f64,
    /// Wall time spent computing the node up to the checkpoint, s, summed over the parts of a
    /// resumed run (so that the entry's recorded time is the whole run's); 0 in an index
    /// written before it was recorded.
    #[serde(default)]
    pub compute_s: f64,
    /// The state file.
    pub state: CheckpointFile,
    /// The record files, oldest first.
    pub records: Vec<CheckpointFile>,
}

/// A checkpoint read back and verified.
#[derive(Debug)]
pub struct Loaded<S, R> {
    /// Its index.
    pub index: CheckpointIndex,
    /// The state.
    pub state: S,
    /// The record chunks, oldest first.
    pub records: Vec<R>,
}

/// The checkpoint directory of one node.
#[derive(Clone, Debug)]
pub struct CheckpointDir {
    dir: PathBuf,
    key: String,
}

/// Why a checkpoint on disk cannot be used.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Unusable(pub String);

impl std::fmt::Display for Unusable {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl CheckpointDir {
    /// The directory of node `stage`/`key` under the cache root.
    pub fn new(cache_root: &Path, stage: &str, key: &str) -> Self {
        Self {
            dir: cache_root.join(CHECKPOINT_DIR).join(stage).join(key),
            key: key.to_owned(),
        }
    }

    /// The directory.
    pub fn path(&self) -> &Path {
        &self.dir
    }

    /// The index, if one is there and parses (None: no checkpoint, or an unreadable index).
    pub fn index(&self) -> Option<CheckpointIndex> {
        let text = std::fs::read_to_string(self.dir.join(INDEX_FILE)).ok()?;
        toml::from_str(&text).ok()
    }

    /// Reads the checkpoint: Ok(None) when there is none, Err when there is one that cannot be
    /// used (the reason names the file).
    pub fn load<S: DeserializeOwned, R: DeserializeOwned>(
        &self,
    ) -> std::result::Result<Option<Loaded<S, R>>, Unusable> {
        let index_path = self.dir.join(INDEX_FILE);
        let text = match std::fs::read_to_string(&index_path) {
            Ok(t) => t,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
            Err(e) => return Err(Unusable(format!("{}: {e}", index_path.display()))),
        };
        let index: CheckpointIndex = toml::from_str(&text)
            .map_err(|e| Unusable(format!("{}: {e}", index_path.display())))?;
        let ours = env!("CARGO_PKG_VERSION");
        if index.format != FORMAT || index.granrheo_version != ours || index.key != self.key {
            return Err(Unusable(format!(
                "{} is format {} of granrheo {} for key {}; this is format {FORMAT} of granrheo {ours} for key {}",
                index_path.display(),
                index.format,
                index.granrheo_version,
                index.key,
                self.key
            )));
        }
        let state = self.read_verified(&index.state)?;
        let records = index
            .records
            .iter()
            .map(|f| self.read_verified(f))
            .collect::<std::result::Result<_, _>>()?;
        Ok(Some(Loaded {
            index,
            state,
            records,
        }))
    }

    fn read_verified<T: DeserializeOwned>(
        &self,
        file: &CheckpointFile,
    ) -> std::result::Result<T, Unusable> {
        let path = self.dir.join(&file.name);
        let bytes =
            std::fs::read(&path).map_err(|e| Unusable(format!("{}: {e}", path.display())))?;
        let digest = blake3::hash(&bytes).to_hex().to_string();
        if bytes.len() as u64 != file.bytes || digest != file.blake3 {
            return Err(Unusable(format!(
                "{}: {} bytes with blake3 {digest}, the index says {} bytes with {}",
                path.display(),
                bytes.len(),
                file.bytes,
                file.blake3
            )));
        }
        postcard::from_bytes(&bytes).map_err(|e| Unusable(format!("{}: {e}", path.display())))
    }

    /// Writes checkpoint `previous.checkpoint + 1` (or 1) at `step`, `strain` after
    /// `compute_s` of computing: the new records, the state, then the index; then removes the
    /// state it replaces. Returns the new index.
    pub fn write<S: Serialize, R: Serialize>(
        &self,
        previous: Option<&CheckpointIndex>,
        (step, strain, compute_s): (u64, f64, f64),
        state: &S,
        new_records: &R,
    ) -> Result<CheckpointIndex> {
        std::fs::create_dir_all(&self.dir)
            .map_err(|e| Error::io(&self.dir, "create directory", e))?;
        let k = previous.map_or(1, |p| p.checkpoint + 1);
        let records_file = self.write_file(&format!("records-{k:05}.bin"), new_records)?;
        let state_file = self.write_file(&format!("state-{k:05}.bin"), state)?;
        let mut records = previous.map(|p| p.records.clone()).unwrap_or_default();
        records.push(records_file);
        let index = CheckpointIndex {
            format: FORMAT,
            granrheo_version: env!("CARGO_PKG_VERSION").to_owned(),
            key: self.key.clone(),
            checkpoint: k,
            step,
            strain,
            compute_s,
            state: state_file,
            records,
        };
        let text = toml::to_string(&index).map_err(|e| Error::Input {
            path: self.dir.join(INDEX_FILE),
            message: format!("checkpoint index not serialisable: {e}"),
        })?;
        write_atomic(&self.dir.join(INDEX_FILE), text.as_bytes())?;
        if let Some(p) = previous {
            // The index no longer names it; a failure here leaves only a stray file.
            let _ = std::fs::remove_file(self.dir.join(&p.state.name));
        }
        Ok(index)
    }

    fn write_file<T: Serialize>(&self, name: &str, value: &T) -> Result<CheckpointFile> {
        let path = self.dir.join(name);
        let bytes = postcard::to_stdvec(value).map_err(|e| Error::Input {
            path: path.clone(),
            message: format!("checkpoint not serialisable: {e}"),
        })?;
        write_atomic(&path, &bytes)?;
        Ok(CheckpointFile {
            name: name.to_owned(),
            blake3: blake3::hash(&bytes).to_hex().to_string(),
            bytes: bytes.len() as u64,
        })
    }

    /// Removes the node's checkpoint (after its entry is committed, or when unusable). The
    /// index goes first, so a kill midway leaves no index naming missing files.
    pub fn remove(&self) -> Result<()> {
        let index = self.dir.join(INDEX_FILE);
        match std::fs::remove_file(&index) {
            Ok(()) => {}
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
            Err(e) => return Err(Error::io(&index, "remove checkpoint index", e)),
        }
        match std::fs::remove_dir_all(&self.dir) {
            Ok(()) => Ok(()),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(()),
            Err(e) => Err(Error::io(&self.dir, "remove checkpoint", e)),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn temp(tag: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("granrheo-ckpt-{tag}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        d
    }

    #[test]
    fn a_checkpoint_reads_back_and_a_tampered_one_is_unusable() {
        let root = temp("rw");
        let c = CheckpointDir::new(&root, "shear", "abc");
        assert!(c.load::<Vec<f64>, Vec<u32>>().unwrap().is_none());
        let first = c
            .write(
                None,
                (10, 0.5, 0.0),
                &vec![1.0f64, -0.0, f64::MIN_POSITIVE],
                &vec![1u32, 2],
            )
            .unwrap();
        let second = c
            .write(Some(&first), (20, 1.0, 0.0), &vec![2.5f64], &vec![3u32])
            .unwrap();
        assert_eq!(second.checkpoint, 2);
        assert!(
            !c.path().join(&first.state.name).exists(),
            "old state removed"
        );
        let l = c.load::<Vec<f64>, Vec<u32>>().unwrap().unwrap();
        assert_eq!(l.state, vec![2.5]);
        assert_eq!(l.records, vec![vec![1, 2], vec![3]]);
        assert_eq!((l.index.step, l.index.strain), (20, 1.0));
        // Another key's directory content is refused.
        let other = CheckpointDir {
            dir: c.path().to_path_buf(),
            key: "other".into(),
        };
        let e = other.load::<Vec<f64>, Vec<u32>>().unwrap_err();
        assert!(e.0.contains("for key abc"), "{e}");
        // A flipped byte in a record file names that file.
        let rec = c.path().join(&second.records[0].name);
        let mut bytes = std::fs::read(&rec).unwrap();
        bytes[0] ^= 1;
        std::fs::write(&rec, bytes).unwrap();
        let e = c.load::<Vec<f64>, Vec<u32>>().unwrap_err();
        assert!(
            e.0.contains("records-00001.bin") && e.0.contains("the index says"),
            "{e}"
        );
        c.remove().unwrap();
        assert!(!c.path().exists());
        c.remove().unwrap();
        std::fs::remove_dir_all(&root).unwrap();
    }
}
