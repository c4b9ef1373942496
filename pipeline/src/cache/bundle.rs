//! Checksum-verified bundles: one file that carries a campaign's cache entries to another
//! machine, where `import` verifies every byte before anything enters the cache.
//!
//! Layout of a bundle file:
//! ```text
//! granrheo-bundle 1\n
//! blake3 <64 hex digits of everything after this line>\n
//! <a POSIX tar archive>
//! ```
//! The tar holds `bundle.toml` first ([`BundleIndex`]: the granrheo version, the campaign, and
//! for every entry its stage, key, label, physics revision, upstream keys and every file's
//! blake3 and size), then `cache-v1/<stage>/<key>/<file>` for each entry file (`meta.toml` and
//! `inputs.canon`, the canonical config its key hashes, included). The outer blake3 catches a
//! changed byte anywhere, tar padding included; the per-file digests and the key recomputed
//! from `inputs.canon` say which entry is wrong. `tail -n +3 b.bundle | tar t` lists it.

use std::collections::BTreeMap;
use std::io::{BufRead, BufReader, Read};
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::meta::{FileDigest, InputKey, META_FILE};
use super::nodes::NodeRecord;
use super::store::{verify_entry, CacheStore, CACHE_DIR, INPUTS_FILE, TMP_DIR};
use crate::error::{short_key, Error, Result};

/// First line of every bundle.
pub const MAGIC: &str = "granrheo-bundle 1";
/// Name of the index inside the tar.
pub const INDEX_FILE: &str = "bundle.toml";

/// One entry as the index records it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BundleEntry {
    /// Stage name.
    pub stage: String,
    /// Key, hex.
    pub key: String,
    /// Node label (case id or campaign name).
    pub label: String,
    /// Physics revision the entry was computed at.
    pub physics_revision: u32,
    /// Upstream keys.
    pub inputs: Vec<InputKey>,
    /// Every file of the entry directory (meta.toml included), by name.
    pub files: BTreeMap<String, FileDigest>,
}

/// `bundle.toml`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BundleIndex {
    /// Bundle format version.
    pub format: u32,
    /// Version of granrheo that wrote it (imports refuse another version: a checksum is a
    /// proof only for the binary that made it).
    pub granrheo_version: String,
    /// Campaign name.
    pub campaign: String,
    /// Stages included.
    pub stages: Vec<String>,
    /// Entries, in DAG order.
    pub entries: Vec<BundleEntry>,
}

/// What an export wrote.
#[derive(Clone, Debug, PartialEq)]
pub struct ExportSummary {
    /// Entries written.
    pub entries: usize,
    /// Files written (index excluded).
    pub files: usize,
    /// Bytes of the bundle file.
    pub bytes: u64,
}

/// Writes the bundle of `entries` (stage, key) of `store` to `out`, atomically (a temporary
/// file beside it, renamed into place). Every entry is verified first: a bundle never carries
/// an altered artifact.
pub fn write_bundle(
    store: &CacheStore,
    campaign: &str,
    stages: &[String],
    entries: &[(String, String)],
    out: &Path,
) -> Result<ExportSummary> {
    let mut index = BundleIndex {
        format: 1,
        granrheo_version: env!("CARGO_PKG_VERSION").to_string(),
        campaign: campaign.to_string(),
        stages: stages.to_vec(),
        entries: Vec::new(),
    };
    for (stage, key) in entries {
        let dir = store.entry_dir(stage, key);
        let meta = verify_entry(&dir, Some((stage, key)))?;
        let mut files = meta.files.clone();
        files.insert(
            META_FILE.to_string(),
            super::meta::digest_file(&dir.join(META_FILE))?,
        );
        index.entries.push(BundleEntry {
            stage: stage.clone(),
            key: key.clone(),
            label: meta.label.clone(),
            physics_revision: meta.physics_revision,
            inputs: meta.inputs.clone(),
            files,
        });
    }
    let index_text = toml::to_string(&index).map_err(|e| Error::Input {
        path: out.to_path_buf(),
        message: format!("bundle index does not serialise: {e}"),
    })?;

    let mut tar_bytes = Vec::new();
    {
        let mut builder = tar::Builder::new(&mut tar_bytes);
        builder.mode(tar::HeaderMode::Deterministic);
        let mut add = |name: &str, bytes: &[u8]| -> std::io::Result<()> {
            let mut header = tar::Header::new_ustar();
            header.set_size(bytes.len() as u64);
            header.set_mode(0o644);
            header.set_mtime(0);
            header.set_cksum();
            builder.append_data(&mut header, name, bytes)
        };
        add(INDEX_FILE, index_text.as_bytes()).map_err(|e| Error::io(out, "write tar", e))?;
        let mut files = 0usize;
        for e in &index.entries {
            let dir = store.entry_dir(&e.stage, &e.key);
            for name in e.files.keys() {
                let path = dir.join(name);
                let bytes = std::fs::read(&path).map_err(|err| Error::io(&path, "read", err))?;
                add(&member_name(&e.stage, &e.key, name), &bytes)
                    .map_err(|err| Error::io(out, "write tar", err))?;
                files += 1;
            }
        }
        builder
            .finish()
            .map_err(|e| Error::io(out, "write tar", e))?;
        drop(builder);
        let digest = blake3::hash(&tar_bytes).to_hex().to_string();
        let mut file_bytes = format!("{MAGIC}\nblake3 {digest}\n").into_bytes();
        file_bytes.extend_from_slice(&tar_bytes);
        super::store::write_atomic(out, &file_bytes)?;
        Ok(ExportSummary {
            entries: index.entries.len(),
            files,
            bytes: file_bytes.len() as u64,
        })
    }
}

/// The index's stages, keys and file names become paths under the cache: each must be a known
/// stage, 64 lower-case hex digits, and one plain file name, so that no entry can name a path
/// outside its own directory (the outer blake3 proves the bundle intact, not who made it).
fn check_names(index: &BundleIndex) -> std::result::Result<(), String> {
    let plain = |f: &str| {
        !f.is_empty()
            && f != "."
            && f != ".."
            && f.len() <= 255
            && f.bytes()
                .all(|b| b.is_ascii_alphanumeric() || b"._-".contains(&b))
    };
    let hex = |k: &str| {
        k.len() == 64
            && k.bytes()
                .all(|b| b.is_ascii_digit() || (b'a'..=b'f').contains(&b))
    };
    let mut seen = std::collections::BTreeSet::new();
    for e in &index.entries {
        if !seen.insert((&e.stage, &e.key)) {
            return Err(format!(
                "entry {:?}: {}/{} is listed twice",
                e.label,
                e.stage,
                short_key(&e.key)
            ));
        }
        if !crate::key::Stage::ALL.iter().any(|s| s.name() == e.stage) {
            return Err(format!("entry {:?}: unknown stage {:?}", e.label, e.stage));
        }
        if !hex(&e.key) || e.inputs.iter().any(|i| !hex(&i.key)) {
            return Err(format!(
                "entry {:?}: a key that is not 64 lower-case hex digits",
                e.label
            ));
        }
        if let Some(f) = e.files.keys().find(|f| !plain(f)) {
            return Err(format!(
                "entry {:?}: file name {f:?} is not one plain name ([A-Za-z0-9._-])",
                e.label
            ));
        }
    }
    Ok(())
}

fn member_name(stage: &str, key: &str, file: &str) -> String {
    format!("{CACHE_DIR}/{stage}/{key}/{file}")
}

/// What an import did.
#[derive(Clone, Debug, PartialEq)]
pub struct ImportSummary {
    /// The bundle's campaign.
    pub campaign: String,
    /// Entries added to the cache.
    pub added: usize,
    /// Entries the cache already held with the same bytes.
    pub already_present: usize,
}

fn refuse(bundle: &Path, message: impl Into<String>) -> Error {
    Error::Input {
        path: bundle.to_path_buf(),
        message: message.into(),
    }
}

/// Checks that `bundle` opens and starts with the bundle's first line (before anything, such
/// as a cache directory, is made for it); returns the reader past that line.
pub fn check_magic(bundle: &Path) -> Result<BufReader<std::fs::File>> {
    let file = std::fs::File::open(bundle).map_err(|e| Error::io(bundle, "open", e))?;
    let mut reader = BufReader::new(file);
    let mut magic = Vec::new();
    // Each envelope line is short: read at most a little more than it, so that a file with no
    // newline (a device, a huge binary) is refused instead of read whole; as bytes, so that a
    // binary file is "not a bundle" rather than "not UTF-8".
    (&mut reader)
        .take(MAGIC.len() as u64 + 1)
        .read_until(b'\n', &mut magic)
        .map_err(|e| Error::io(bundle, "read", e))?;
    if magic.strip_suffix(b"\n") != Some(MAGIC.as_bytes()) {
        return Err(refuse(
            bundle,
            format!("not a granrheo bundle (first line is not `{MAGIC}`)"),
        ));
    }
    Ok(reader)
}

/// Reads the bundle's envelope and returns its tar bytes once their blake3 matches.
fn read_envelope(bundle: &Path) -> Result<Vec<u8>> {
    let mut reader = check_magic(bundle)?;
    let mut digest_line = String::new();
    (&mut reader)
        .take(7 + 64 + 1)
        .read_line(&mut digest_line)
        .map_err(|e| Error::io(bundle, "read", e))?;
    let Some(want) = digest_line
        .trim_end_matches('\n')
        .strip_prefix("blake3 ")
        .filter(|d| d.len() == 64)
    else {
        return Err(refuse(
            bundle,
            "second line is not `blake3 <64 hex digits>`",
        ));
    };
    let mut tar_bytes = Vec::new();
    reader
        .read_to_end(&mut tar_bytes)
        .map_err(|e| Error::io(bundle, "read", e))?;
    let got = blake3::hash(&tar_bytes).to_hex().to_string();
    if got != want {
        return Err(Error::ChecksumMismatch {
            file: bundle.to_path_buf(),
            expected: want.to_string(),
            actual: got,
        });
    }
    Ok(tar_bytes)
}

/// Verifies `bundle` completely and then adds its entries to `store`. Nothing enters the
/// cache unless every check passes: the envelope's blake3, the granrheo version, every
/// member named by the index (and nothing else), every file's blake3, every key against its
/// `inputs.canon`, and every entry the cache already holds under the same key having the same
/// bytes (a different one is refused, never overwritten).
pub fn import_bundle(bundle: &Path, store: &CacheStore) -> Result<ImportSummary> {
    let tar_bytes = read_envelope(bundle)?;
    let mut archive = tar::Archive::new(&tar_bytes[..]);
    let members = archive
        .entries()
        .map_err(|e| refuse(bundle, format!("unreadable tar: {e}")))?;
    let staging = store
        .root()
        .join(TMP_DIR)
        .join(format!("import-{}", std::process::id()));
    let _cleanup = RemoveOnDrop(staging.clone());
    let mut index: Option<BundleIndex> = None;
    // Member name → (stage, key, file, digest) of every file the index lists, built once; each
    // member found is taken out, so what is left at the end was missing.
    let mut expected: BTreeMap<String, (String, String, String, FileDigest)> = BTreeMap::new();
    for member in members {
        let mut member = member.map_err(|e| refuse(bundle, format!("unreadable tar: {e}")))?;
        let name = member
            .path()
            .map_err(|e| refuse(bundle, format!("unreadable member name: {e}")))?
            .to_string_lossy()
            .into_owned();
        let mut bytes = Vec::new();
        member
            .read_to_end(&mut bytes)
            .map_err(|e| refuse(bundle, format!("{name}: unreadable: {e}")))?;
        if index.is_none() {
            if name != INDEX_FILE {
                return Err(refuse(
                    bundle,
                    format!("first member is {name}, not {INDEX_FILE}"),
                ));
            }
            let text = String::from_utf8(bytes)
                .map_err(|_| refuse(bundle, format!("{INDEX_FILE} is not UTF-8")))?;
            let parsed: BundleIndex =
                toml::from_str(&text).map_err(|e| refuse(bundle, format!("{INDEX_FILE}: {e}")))?;
            let ours = env!("CARGO_PKG_VERSION");
            if parsed.format != 1 || parsed.granrheo_version != ours {
                return Err(refuse(
                    bundle,
                    format!(
                        "made by granrheo {} (bundle format {}); this is granrheo {ours} (format 1): recompute with that version or export again with this one",
                        parsed.granrheo_version, parsed.format
                    ),
                ));
            }
            check_names(&parsed).map_err(|m| refuse(bundle, format!("{INDEX_FILE}: {m}")))?;
            for e in &parsed.entries {
                for (f, d) in &e.files {
                    expected.insert(
                        member_name(&e.stage, &e.key, f),
                        (e.stage.clone(), e.key.clone(), f.clone(), d.clone()),
                    );
                }
            }
            index = Some(parsed);
            continue;
        }
        let Some((stage, key, file, digest)) = expected.remove(&name) else {
            return Err(refuse(
                bundle,
                format!("member {name} is not in {INDEX_FILE}"),
            ));
        };
        let got = blake3::hash(&bytes).to_hex().to_string();
        if got != digest.blake3 || bytes.len() as u64 != digest.bytes {
            return Err(Error::ChecksumMismatch {
                file: bundle.join(&name),
                expected: digest.blake3.clone(),
                actual: got,
            });
        }
        let dir = staging.join(&stage).join(&key);
        std::fs::create_dir_all(&dir).map_err(|e| Error::io(&dir, "create", e))?;
        let path = dir.join(file);
        std::fs::write(&path, &bytes).map_err(|e| Error::io(&path, "write", e))?;
    }
    let Some(index) = index else {
        return Err(refuse(bundle, format!("empty archive (no {INDEX_FILE})")));
    };
    if let Some(name) = expected.keys().next() {
        return Err(refuse(bundle, format!("truncated: {name} is missing")));
    }
    // Each staged entry as the cache would verify it (files, digests, key vs inputs.canon),
    // then against what the cache already holds.
    let mut to_add = Vec::new();
    let mut already_present = 0usize;
    for e in &index.entries {
        let dir = staging.join(&e.stage).join(&e.key);
        let meta = verify_entry(&dir, Some((&e.stage, &e.key))).map_err(|err| {
            refuse(
                bundle,
                format!(
                    "entry {}/{} ({}): {err}",
                    e.stage,
                    short_key(&e.key),
                    e.label
                ),
            )
        })?;
        let target = store.entry_dir(&e.stage, &e.key);
        if target.exists() {
            let existing = verify_entry(&target, Some((&e.stage, &e.key))).map_err(|err| {
                refuse(
                    bundle,
                    format!(
                        "entry {}/{} ({}) is already in {} but fails verification ({err}); run `granrheo verify` and `granrheo gc` there first, nothing was imported",
                        e.stage,
                        short_key(&e.key),
                        e.label,
                        target.display()
                    ),
                )
            })?;
            if let Some((name, _)) = meta
                .files
                .iter()
                .find(|(n, d)| existing.files.get(*n) != Some(d))
            {
                return Err(refuse(
                    bundle,
                    format!(
                        "entry {}/{} ({}) is already in {} with different bytes (first differing file: {name}); refusing to overwrite it",
                        e.stage,
                        short_key(&e.key),
                        e.label,
                        target.display()
                    ),
                ));
            }
            if existing.files.len() != meta.files.len() {
                return Err(refuse(
                    bundle,
                    format!(
                        "entry {}/{} ({}) is already in {} with a different file list; refusing to overwrite it",
                        e.stage,
                        short_key(&e.key),
                        e.label,
                        target.display()
                    ),
                ));
            }
            already_present += 1;
        } else {
            to_add.push((dir, target));
        }
    }
    for (dir, target) in &to_add {
        let parent = target.parent().expect("entry dirs have a stage parent");
        std::fs::create_dir_all(parent).map_err(|e| Error::io(parent, "create", e))?;
        std::fs::rename(dir, target).map_err(|e| Error::io(target, "rename into place", e))?;
    }
    // Each entry's node, so that `gc` keeps what was imported until a run here supersedes it.
    for e in &index.entries {
        let canon = store.entry_dir(&e.stage, &e.key).join(INPUTS_FILE);
        let inputs = std::fs::read_to_string(&canon)
            .map(|t| crate::dag::key_inputs(&t))
            .unwrap_or_default();
        let node = NodeRecord {
            stage: e.stage.clone(),
            label: e.label.clone(),
            key: e.key.clone(),
            physics_revision: e.physics_revision,
            upstream: e.inputs.clone(),
            inputs,
        };
        store.write_import_record(&index.campaign, &node)?;
    }
    Ok(ImportSummary {
        campaign: index.campaign,
        added: to_add.len(),
        already_present,
    })
}

/// Removes a staging directory however the import ends.
struct RemoveOnDrop(PathBuf);
impl Drop for RemoveOnDrop {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// The entries of a bundle without importing it (for `tar`-free inspection in tests).
pub fn read_index(bundle: &Path) -> Result<BundleIndex> {
    let tar_bytes = read_envelope(bundle)?;
    let mut archive = tar::Archive::new(&tar_bytes[..]);
    let mut members = archive
        .entries()
        .map_err(|e| refuse(bundle, format!("unreadable tar: {e}")))?;
    let Some(first) = members.next() else {
        return Err(refuse(bundle, format!("empty archive (no {INDEX_FILE})")));
    };
    let mut first = first.map_err(|e| refuse(bundle, format!("unreadable tar: {e}")))?;
    let mut text = String::new();
    first
        .read_to_string(&mut text)
        .map_err(|e| refuse(bundle, format!("{INDEX_FILE}: {e}")))?;
    toml::from_str(&text).map_err(|e| refuse(bundle, format!("{INDEX_FILE}: {e}")))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn index(stage: &str, key: &str, file: &str) -> BundleIndex {
        BundleIndex {
            format: 1,
            granrheo_version: env!("CARGO_PKG_VERSION").into(),
            campaign: "c".into(),
            stages: vec![stage.into()],
            entries: vec![BundleEntry {
                stage: stage.into(),
                key: key.into(),
                label: "x".into(),
                physics_revision: 1,
                inputs: Vec::new(),
                files: [(
                    file.to_string(),
                    FileDigest {
                        blake3: "0".repeat(64),
                        bytes: 0,
                    },
                )]
                .into(),
            }],
        }
    }

    /// No stage, key or file name of an index can make a path outside its entry's directory.
    #[test]
    fn names_that_would_leave_the_entry_directory_are_refused() {
        let key = "0123456789abcdef".repeat(4);
        assert_eq!(
            check_names(&index("shear", &key, "timeseries.parquet")),
            Ok(())
        );
        // The same entry twice would pass every other check and half-import.
        let mut twice = index("shear", &key, "timeseries.parquet");
        twice.entries.push(twice.entries[0].clone());
        assert!(check_names(&twice).unwrap_err().contains("listed twice"));
        for (stage, k, file) in [
            ("../x", key.as_str(), "a"),
            ("shear", "../../../tmp/k", "a"),
            ("shear", &key.to_uppercase(), "a"),
            ("shear", &key[..63], "a"),
            ("shear", key.as_str(), "../../../../tmp/pwned"),
            ("shear", key.as_str(), "/tmp/pwned"),
            ("shear", key.as_str(), ".."),
            ("shear", key.as_str(), "a/b"),
            ("shear", key.as_str(), ""),
        ] {
            assert!(
                check_names(&index(stage, k, file)).is_err(),
                "{stage:?} {k:?} {file:?}"
            );
        }
    }
}
