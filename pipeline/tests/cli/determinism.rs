//! Byte identity of the artifacts: twice in a row, at -j 1 and -j 2, with 1 and 2 engine
//! threads.

use super::support::*;

#[test]
fn same_bytes_at_any_job_and_thread_count() {
    let dir = temp_dir("j2t2");
    run_tiny(&dir, &["-j", "2", "--threads", "2"]);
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
