//! Byte identity of the artifacts: twice in a row, at -j 1 and -j 2, with 1 and 2 engine
//! threads (two really: `TWO_ENGINE_THREADS`, checked in the entries' `meta.toml`).

use super::support::*;

#[test]
fn same_bytes_at_any_job_and_thread_count() {
    let dir = temp_dir("j2t2");
    let mut args = vec!["-j", "2"];
    args.extend(TWO_ENGINE_THREADS);
    run_tiny(&dir, &args);
    assert_two_engine_threads(&dir);
    let digests = artifact_digests(&dir);
    // pack 1, shear 4 × (timeseries, frames, snapshots, contacts), observe 4 × (row,
    // histograms, profile), fit 2, and the report's files.
    assert!(digests.len() >= 1 + 4 + 4 + 2, "{digests:?}");
    assert!(
        digests
            .keys()
            .any(|k| k.starts_with("report/") && k.ends_with("index.html")),
        "the report entry is compared too: {digests:?}"
    );
    assert_eq!(&digests, reference_digests());
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Every file a run writes (cache, node records, export) is the same bytes at 1 and 2 engine
/// threads, except the entries' `meta.toml` (wall times) and the export's `timings.toml`.
#[test]
fn every_written_file_is_the_same_at_one_and_two_threads() {
    let files = |dir: &std::path::Path| {
        walk_files(dir)
            .into_iter()
            .filter(|p| {
                let name = p.file_name().unwrap();
                name != "meta.toml" && name != "timings.toml"
            })
            .map(|p| {
                let rel = p.strip_prefix(dir).unwrap().to_string_lossy().into_owned();
                (rel, std::fs::read(&p).unwrap())
            })
            .collect::<std::collections::BTreeMap<_, _>>()
    };
    let one = temp_dir("t1");
    let two = temp_dir("t2");
    run_tiny(&one, &["-j", "1", "--threads", "1", "--quiet"]);
    let mut args = vec!["-j", "1", "--quiet"];
    args.extend(TWO_ENGINE_THREADS);
    run_tiny(&two, &args);
    assert_two_engine_threads(&two);
    let (a, b) = (files(&one), files(&two));
    assert_eq!(
        a.keys().collect::<Vec<_>>(),
        b.keys().collect::<Vec<_>>(),
        "same file list"
    );
    for (name, bytes) in &a {
        assert!(&b[name] == bytes, "{name} differs between 1 and 2 threads");
    }
    assert!(a.keys().any(|k| k.ends_with("tiny/report/index.html")));
    assert!(a.keys().any(|k| k.ends_with("tiny/export.toml")));
    assert!(one.join("tiny/report/timings.toml").is_file());
    std::fs::remove_dir_all(&one).unwrap();
    std::fs::remove_dir_all(&two).unwrap();
}
