//! Whole-cache operations: `verify` (re-hash every artifact) and `gc` (remove leftovers of
//! killed runs, stale locks, unknown layout versions and entries no node refers to).

use std::collections::BTreeSet;
use std::path::PathBuf;

use super::exported::{self, exported_campaigns};
use super::lock::is_stale;
use super::meta::META_FILE;
use super::store::{sorted_dir_names, verify_entry, CacheStore, CACHE_DIR, LOCK_DIR, TMP_DIR};
use crate::error::{Error, Result};

/// What `verify` found.
#[derive(Debug, Default)]
pub struct VerifyReport {
    /// Entries checked.
    pub entries: usize,
    /// Artifact files re-hashed.
    pub files: usize,
    /// Bytes re-hashed.
    pub bytes: u64,
    /// Campaign exports checked (folders with an export record).
    pub exports: usize,
    /// Exported files re-hashed.
    pub export_files: usize,
    /// One line per problem, naming the file.
    pub problems: Vec<String>,
}

impl VerifyReport {
    /// True when nothing is wrong.
    pub fn is_sound(&self) -> bool {
        self.problems.is_empty()
    }

    /// `Ok` when sound, else [`Error::VerifyFailed`].
    pub fn into_result(self) -> Result<VerifyReport> {
        if self.is_sound() {
            Ok(self)
        } else {
            Err(Error::VerifyFailed {
                problems: self.problems,
            })
        }
    }
}

/// Re-hashes every artifact of every entry against its `meta.toml`, and every exported file of
/// every campaign folder against its export record.
pub fn verify_all(store: &CacheStore) -> Result<VerifyReport> {
    let mut report = VerifyReport::default();
    for (stage, key) in store.entries()? {
        let dir = store.entry_dir(&stage, &key);
        report.entries += 1;
        match verify_entry(&dir, Some((&stage, &key))) {
            Ok(meta) => {
                report.files += meta.files.len();
                report.bytes += meta.files.values().map(|d| d.bytes).sum::<u64>();
            }
            Err(e) => report.problems.push(e.to_string()),
        }
    }
    for dir in exported_campaigns(store.results_dir())? {
        report.exports += 1;
        let record = match exported::read_record(&dir) {
            Ok(Some(record)) => record,
            Ok(None) => continue,
            Err(e) => {
                report.problems.push(e.to_string());
                continue;
            }
        };
        report.export_files += record.files.len();
        for problem in exported::check_record(&dir, &record)? {
            report.problems.push(problem.to_string());
        }
    }
    Ok(report)
}

/// What `gc` removed (or would remove with `dry_run`).
#[derive(Debug, Default)]
pub struct GcReport {
    /// Paths removed.
    pub removed: Vec<PathBuf>,
    /// Entries kept.
    pub kept_entries: usize,
}

fn pid_of_tmp(name: &str) -> Option<u32> {
    name.split('-').next()?.parse().ok()
}

fn remove(path: &PathBuf, dry_run: bool, report: &mut GcReport) -> Result<()> {
    if !dry_run {
        let r = if path.is_dir() {
            std::fs::remove_dir_all(path)
        } else {
            std::fs::remove_file(path)
        };
        match r {
            Ok(()) => {}
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
            Err(e) => return Err(Error::io(path, "remove", e)),
        }
    }
    report.removed.push(path.clone());
    Ok(())
}

/// Removes: temporary directories of processes that are gone, stale locks, spent checkpoints
/// (their entry is committed), cache roots of
/// unknown layout versions (`cache-v*` other than the current one), report staging folders of
/// exports whose process is gone (`<campaign>/.report-tmp-<pid>`, `.report-old-<pid>`), and
/// entries that no node record nor import record refers to, directly or as an upstream input
/// of a referenced entry.
pub fn gc(store: &CacheStore, dry_run: bool) -> Result<GcReport> {
    // Every record first: one that cannot be read stops gc before it removes anything.
    let runs = store.all_node_records()?;
    let imports = store.all_import_records()?;
    let mut report = GcReport::default();
    let root = store.root().to_path_buf();
    for name in sorted_dir_names(&root.join(TMP_DIR))? {
        let alive = pid_of_tmp(&name).is_some_and(super::lock::process_alive);
        if !alive {
            remove(&root.join(TMP_DIR).join(name), dry_run, &mut report)?;
        }
    }
    for name in sorted_dir_names(&root.join(LOCK_DIR))? {
        let path = root.join(LOCK_DIR).join(&name);
        if is_stale(&path) {
            remove(&path, dry_run, &mut report)?;
        }
    }
    for name in sorted_dir_names(store.results_dir())? {
        let path = store.results_dir().join(&name);
        if name.starts_with("cache-v") && name != CACHE_DIR {
            remove(&path, dry_run, &mut report)?;
        } else if path.is_dir() {
            for leftover in crate::stages::report::dead_staging(&path) {
                remove(&leftover, dry_run, &mut report)?;
            }
        }
    }
    // Checkpoints whose entry is already committed are spent (a kill between the commit and
    // their removal leaves them); others belong to a case still to finish and are kept.
    let checkpoints = root.join(super::checkpoint::CHECKPOINT_DIR);
    for stage in sorted_dir_names(&checkpoints)? {
        for key in sorted_dir_names(&checkpoints.join(&stage))? {
            if store.entry_dir(&stage, &key).is_dir() {
                remove(&checkpoints.join(&stage).join(&key), dry_run, &mut report)?;
            }
        }
    }
    // Referenced set: keys of node records and of import records, closed over meta inputs.
    let mut referenced: BTreeSet<(String, String)> = BTreeSet::new();
    let mut stack: Vec<(String, String)> =
        runs.into_iter().map(|(_, r)| (r.stage, r.key)).collect();
    // (A run's record removes its node's import records when it is written.)
    stack.extend(imports.into_iter().map(|(_, r)| (r.node.stage, r.node.key)));
    while let Some(item) = stack.pop() {
        if !referenced.insert(item.clone()) {
            continue;
        }
        let meta_path = store.entry_dir(&item.0, &item.1).join(META_FILE);
        if let Ok(meta) = super::meta::EntryMeta::read(&meta_path) {
            for input in meta.inputs {
                stack.push((input.stage, input.key));
            }
        }
    }
    for (stage, key) in store.entries()? {
        if referenced.contains(&(stage.clone(), key.clone())) {
            report.kept_entries += 1;
        } else {
            remove(&store.entry_dir(&stage, &key), dry_run, &mut report)?;
        }
    }
    Ok(report)
}
