//! Helpers: run the binary, temp results directories, digests of the cache's artifacts.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::OnceLock;

static DIRS: AtomicUsize = AtomicUsize::new(0);

/// The binary under test.
pub fn granrheo() -> Command {
    Command::new(env!("CARGO_BIN_EXE_granrheo"))
}

/// The tiny fixture manifest.
pub fn tiny() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/tiny.toml")
}

/// Number of nodes of the tiny campaign: 1 pack + 4 shear + 4 observe + fit + report.
pub const TINY_NODES: usize = 11;

/// A fresh empty directory.
pub fn temp_dir(tag: &str) -> PathBuf {
    let n = DIRS.fetch_add(1, Ordering::Relaxed);
    let dir = std::env::temp_dir().join(format!("granrheo-cli-{tag}-{}-{n}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Runs the binary with `args`; panics with its output if it could not start.
pub fn run(args: &[&str]) -> Output {
    granrheo().args(args).output().expect("granrheo starts")
}

/// stdout + stderr as text, for assertion messages.
pub fn text(o: &Output) -> String {
    format!(
        "status {:?}\n--- stdout\n{}\n--- stderr\n{}",
        o.status,
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

/// `granrheo run tiny --results DIR [extra…]`, asserted successful.
pub fn run_tiny(results: &Path, extra: &[&str]) -> Output {
    run_manifest(&tiny(), results, extra)
}

/// `(stage, short key)` of every node a run's stderr says it computed.
pub fn computed_nodes(o: &Output) -> Vec<(String, String)> {
    String::from_utf8_lossy(&o.stderr)
        .lines()
        .filter(|l| l.contains(": computed in "))
        .map(|l| {
            let stage = l.split_whitespace().next().unwrap().to_string();
            let key = l
                .split("(key ")
                .nth(1)
                .unwrap()
                .split(')')
                .next()
                .unwrap()
                .to_string();
            (stage, key)
        })
        .collect()
}

/// blake3 of every Parquet artifact of the pack, shear, observe and fit entries and of every
/// file of the report entry (figures, CSV, index.html, report.md, fits.toml), by path relative
/// to the cache root; `meta.toml` (measured wall times) is left out.
pub fn artifact_digests(results: &Path) -> BTreeMap<String, String> {
    let root = results.join("cache-v1");
    let mut out = BTreeMap::new();
    for stage in ["pack", "shear", "observe", "fit", "report"] {
        let Ok(keys) = std::fs::read_dir(root.join(stage)) else {
            continue;
        };
        for key in keys {
            let key = key.unwrap().path();
            for file in std::fs::read_dir(&key).unwrap() {
                let file = file.unwrap().path();
                let name = file.file_name().unwrap().to_string_lossy().into_owned();
                let wanted = if stage == "report" {
                    name != "meta.toml"
                } else {
                    file.extension().is_some_and(|e| e == "parquet")
                };
                if wanted {
                    let rel = file.strip_prefix(&root).unwrap().display().to_string();
                    out.insert(
                        rel,
                        blake3::hash(&std::fs::read(&file).unwrap())
                            .to_hex()
                            .to_string(),
                    );
                }
            }
        }
    }
    out
}

/// Number of complete entries (directories with meta.toml) under the cache.
pub fn entry_count(results: &Path) -> usize {
    let root = results.join("cache-v1");
    ["pack", "shear", "observe", "fit", "report"]
        .iter()
        .map(|s| match std::fs::read_dir(root.join(s)) {
            Ok(rd) => rd
                .filter(|e| e.as_ref().unwrap().path().join("meta.toml").is_file())
                .count(),
            Err(_) => 0,
        })
        .sum()
}

/// Digests of one clean `-j 1` run of the tiny campaign, shared by the tests that compare
/// against it.
pub fn reference_digests() -> &'static BTreeMap<String, String> {
    static REF: OnceLock<BTreeMap<String, String>> = OnceLock::new();
    REF.get_or_init(|| {
        let dir = temp_dir("reference");
        run_tiny(&dir, &["-j", "1", "--threads", "1"]);
        let d = artifact_digests(&dir);
        std::fs::remove_dir_all(&dir).unwrap();
        d
    })
}

/// A copy of the tiny manifest with `edit` applied to its text, written into `dir`.
pub fn edited_tiny(dir: &Path, edit: impl Fn(String) -> String) -> PathBuf {
    let text = std::fs::read_to_string(tiny()).unwrap();
    let path = dir.join("tiny-edited.toml");
    std::fs::write(&path, edit(text)).unwrap();
    path
}

/// `granrheo plan MANIFEST --results RESULTS`'s stdout lines (the command must succeed).
pub fn plan_lines(manifest: &Path, results: &Path) -> Vec<String> {
    let o = run(&[
        "plan",
        manifest.to_str().unwrap(),
        "--results",
        results.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    String::from_utf8_lossy(&o.stdout)
        .lines()
        .map(String::from)
        .collect()
}

/// Starts `granrheo run MANIFEST --results RESULTS --quiet`, SIGKILLs it `delay_ms` after
/// its cache holds `entries` complete entries, and checks that whatever cache it left verifies
/// (no entry half written). Returns the complete entries left. Panics if the run ended before
/// the kill: the caller would then test nothing (the tiny campaign takes well under a second,
/// so the moment is counted in entries, not in time from the start).
pub fn kill_run_after(manifest: &Path, results: &Path, entries: usize, delay_ms: u64) -> usize {
    let mut child = spawn_quiet_run(manifest, results);
    while entry_count(results) < entries {
        assert!(
            child.try_wait().unwrap().is_none(),
            "the run ended before {entries} entries were complete"
        );
        std::thread::sleep(std::time::Duration::from_millis(1));
    }
    std::thread::sleep(std::time::Duration::from_millis(delay_ms));
    let running = child.try_wait().unwrap().is_none();
    let _ = child.kill(); // SIGKILL on Unix
    child.wait().unwrap();
    assert!(
        running,
        "the run ended before its kill ({entries} entries + {delay_ms} ms)"
    );
    if results.join("cache-v1").is_dir() {
        let v = run(&["verify", "--results", results.to_str().unwrap()]);
        assert_eq!(
            v.status.code(),
            Some(0),
            "after kill at {entries} entries + {delay_ms} ms: {}",
            text(&v)
        );
    }
    entry_count(results)
}

/// `--threads 2` with one engine thread per 100 spheres, so that the tiny cell (≈ 280 spheres)
/// really runs two engine threads (at the default of one per 1 000 it would get one).
pub const TWO_ENGINE_THREADS: [&str; 4] = ["--threads", "2", "--spheres-per-thread", "100"];

/// The engine threads each pack and shear entry of `results` recorded in its `meta.toml`
/// (`engine_threads` of its summary), as (stage, threads) → entries.
pub fn engine_threads_used(results: &Path) -> BTreeMap<(String, String), usize> {
    use granrheo_pipeline::cache::{CacheStore, EntryMeta};
    let store = CacheStore::open(results).unwrap();
    let mut out = BTreeMap::new();
    for (stage, key) in store.entries().unwrap() {
        if stage != "pack" && stage != "shear" {
            continue;
        }
        let meta = EntryMeta::read(&store.entry_dir(&stage, &key).join("meta.toml")).unwrap();
        let threads = meta
            .summary
            .get("engine_threads")
            .unwrap_or_else(|| panic!("{stage}/{key} has no engine_threads"))
            .clone();
        *out.entry((stage, threads)).or_default() += 1;
    }
    out
}

/// Starts `granrheo run MANIFEST --results RESULTS --quiet` in the background.
pub fn spawn_quiet_run(manifest: &Path, results: &Path) -> std::process::Child {
    granrheo()
        .args([
            "run",
            manifest.to_str().unwrap(),
            "--results",
            results.to_str().unwrap(),
            "--quiet",
        ])
        .spawn()
        .unwrap()
}

/// `granrheo run MANIFEST --results RESULTS [extra…]`, asserted successful.
pub fn run_manifest(manifest: &Path, results: &Path, extra: &[&str]) -> Output {
    let mut args = vec![
        "run",
        manifest.to_str().unwrap(),
        "--results",
        results.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    let o = run(&args);
    assert!(o.status.success(), "{}", text(&o));
    o
}

/// [`run_manifest`]'s stderr.
pub fn run_to_end(manifest: &Path, results: &Path, extra: &[&str]) -> String {
    String::from_utf8_lossy(&run_manifest(manifest, results, extra).stderr).into_owned()
}

/// The tiny campaign's pack and its four shear runs each ran two engine threads.
pub fn assert_two_engine_threads(results: &Path) {
    let expected: BTreeMap<(String, String), usize> = [(("pack", "2"), 1), (("shear", "2"), 4)]
        .map(|((s, t), n)| ((s.to_string(), t.to_string()), n))
        .into();
    assert_eq!(engine_threads_used(results), expected);
}

/// Every file under `dir` (recursively; none when it does not exist), sorted.
pub fn walk_files(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        let Ok(entries) = std::fs::read_dir(&d) else {
            continue;
        };
        for entry in entries {
            let path = entry.unwrap().path();
            if path.is_dir() {
                stack.push(path);
            } else {
                out.push(path);
            }
        }
    }
    out.sort();
    out
}
