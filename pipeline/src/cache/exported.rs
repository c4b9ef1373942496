//! The checksum record of a campaign's exported files, `<results>/<campaign>/export.toml`.
//!
//! The export (report folder, `fits.parquet`, `observed.parquet`, `artifacts.toml`) is a copy of
//! cache entries that people open and share, so it is checked like the cache: the record holds
//! the blake3 and size of every exported file, written last and atomically. `verify` re-hashes
//! them, `plan` says when an export is altered or missing, and `run` says which files it
//! restores before it rewrites them.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::meta::{digest_file, FileDigest};
use super::store::{sorted_dir_names, write_atomic};
use crate::error::{Error, Result};

/// Name of the record inside `<results>/<campaign>/`.
pub const EXPORT_RECORD: &str = "export.toml";

/// Contents of [`EXPORT_RECORD`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExportRecord {
    /// Campaign name (the folder's name).
    pub campaign: String,
    /// Version of the granrheo-pipeline crate that exported.
    pub crate_version: String,
    /// Key of the report entry the report folder was copied from, hex.
    pub report_key: String,
    /// Key of the fit entry the campaign tables were copied from, hex.
    pub fit_key: String,
    /// Every exported file, by path relative to the campaign folder (`/`-separated, sorted).
    pub files: BTreeMap<String, FileDigest>,
}

/// What is wrong with one exported file.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum ExportProblem {
    /// The bytes no longer match the record.
    Altered(PathBuf),
    /// The file is gone.
    Missing(PathBuf),
}

impl ExportProblem {
    /// The file concerned.
    pub fn path(&self) -> &Path {
        match self {
            ExportProblem::Altered(p) | ExportProblem::Missing(p) => p,
        }
    }
}

impl std::fmt::Display for ExportProblem {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ExportProblem::Altered(p) => write!(
                f,
                "{}: blake3 differs from {EXPORT_RECORD} (altered after export)",
                p.display()
            ),
            ExportProblem::Missing(p) => {
                write!(f, "{}: listed in {EXPORT_RECORD} but missing", p.display())
            }
        }
    }
}

/// Hashes `files` (relative to `campaign_dir`) and writes the record atomically.
pub fn write_record(
    campaign_dir: &Path,
    campaign: &str,
    report_key: &str,
    fit_key: &str,
    files: &[String],
) -> Result<()> {
    let mut digests = BTreeMap::new();
    for rel in files {
        digests.insert(rel.clone(), digest_file(&campaign_dir.join(rel))?);
    }
    let record = ExportRecord {
        campaign: campaign.to_owned(),
        crate_version: env!("CARGO_PKG_VERSION").to_owned(),
        report_key: report_key.to_owned(),
        fit_key: fit_key.to_owned(),
        files: digests,
    };
    let text = toml::to_string(&record).map_err(|e| Error::Meta {
        path: campaign_dir.join(EXPORT_RECORD),
        message: e.to_string(),
    })?;
    let header = "# Written by granrheo after exporting this campaign: blake3 of every exported\n\
                  # file. `granrheo verify` re-hashes them; `granrheo run` restores altered ones.\n";
    write_atomic(
        &campaign_dir.join(EXPORT_RECORD),
        format!("{header}{text}").as_bytes(),
    )
}

/// Reads the record of `campaign_dir`; `None` when there is none (never exported).
pub fn read_record(campaign_dir: &Path) -> Result<Option<ExportRecord>> {
    let path = campaign_dir.join(EXPORT_RECORD);
    let text = match std::fs::read_to_string(&path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(e) => return Err(Error::io(&path, "read", e)),
    };
    toml::from_str(&text).map(Some).map_err(|e| Error::Meta {
        path,
        message: format!(
            "{e}\nthe export record is damaged; delete it and `granrheo run` the campaign again to re-export it from the cache (nothing is recomputed)"
        ),
    })
}

/// Re-hashes every file the record of `campaign_dir` lists. `Ok(None)` when there is no record.
pub fn check(campaign_dir: &Path) -> Result<Option<Vec<ExportProblem>>> {
    read_record(campaign_dir)?
        .map(|record| check_record(campaign_dir, &record))
        .transpose()
}

/// Re-hashes every file `record` (of `campaign_dir`) lists.
pub fn check_record(campaign_dir: &Path, record: &ExportRecord) -> Result<Vec<ExportProblem>> {
    let mut problems = Vec::new();
    for (rel, want) in &record.files {
        let path = campaign_dir.join(rel);
        if !path.is_file() {
            problems.push(ExportProblem::Missing(path));
            continue;
        }
        match digest_file(&path) {
            Ok(d) if &d != want => problems.push(ExportProblem::Altered(path)),
            Ok(_) => {}
            // Another process's export may replace the folder between the two calls: a file
            // gone by now is missing, not an error.
            Err(_) if !path.is_file() => problems.push(ExportProblem::Missing(path)),
            Err(e) => return Err(e),
        }
    }
    Ok(problems)
}

/// The campaign folders of a results directory that carry an export record (sorted).
pub fn exported_campaigns(results: &Path) -> Result<Vec<PathBuf>> {
    Ok(sorted_dir_names(results)?
        .into_iter()
        .map(|name| results.join(name))
        .filter(|dir| dir.join(EXPORT_RECORD).is_file())
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_flipped_byte_and_a_removed_file_are_named() {
        let dir = std::env::temp_dir().join(format!("granrheo-exported-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(dir.join("report")).unwrap();
        std::fs::write(dir.join("observed.parquet"), b"PAR1 rows").unwrap();
        std::fs::write(dir.join("report/fits.toml"), b"[mu_of_I]").unwrap();
        let files = ["observed.parquet".to_owned(), "report/fits.toml".to_owned()];
        write_record(&dir, "c", "aa", "bb", &files).unwrap();
        assert_eq!(check(&dir).unwrap(), Some(vec![]));
        std::fs::write(dir.join("observed.parquet"), b"PAR1 rowt").unwrap();
        std::fs::remove_file(dir.join("report/fits.toml")).unwrap();
        let problems = check(&dir).unwrap().unwrap();
        assert_eq!(
            problems,
            vec![
                ExportProblem::Altered(dir.join("observed.parquet")),
                ExportProblem::Missing(dir.join("report/fits.toml")),
            ]
        );
        assert!(problems[0].to_string().contains("altered after export"));
        assert_eq!(check(&dir.join("nothing")).unwrap(), None);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
