//! Rerun, verify, checksum mismatch and SIGKILL recovery through the real binary.

use super::support::*;

#[test]
fn rerun_recomputes_nothing_and_an_altered_file_is_named_then_recomputed() {
    let dir = temp_dir("rerun");
    let first = run_tiny(&dir, &["-j", "2"]);
    assert_eq!(computed_nodes(&first).len(), TINY_NODES, "{}", text(&first));
    assert!(dir.join("tiny/report/index.html").is_file());
    assert!(dir.join("tiny/report/fits.toml").is_file());
    assert!(dir.join("cache-v1/CACHEDIR.TAG").is_file());

    let second = run_tiny(&dir, &[]);
    assert!(computed_nodes(&second).is_empty(), "{}", text(&second));
    assert!(String::from_utf8_lossy(&second.stderr)
        .contains(&format!("0 computed, {TINY_NODES} cached")));

    let ok = run(&["verify", "--results", dir.to_str().unwrap()]);
    assert_eq!(ok.status.code(), Some(0), "{}", text(&ok));

    // Alter one byte of one shear artifact.
    let digests = artifact_digests(&dir);
    let victim = digests
        .keys()
        .find(|k| k.starts_with("shear/") && k.ends_with("timeseries.parquet"))
        .unwrap();
    let file = dir.join("cache-v1").join(victim);
    let good = std::fs::read(&file).unwrap();
    let mut bad = good.clone();
    let mid = bad.len() / 2;
    bad[mid] ^= 0x10;
    std::fs::write(&file, &bad).unwrap();

    let v = run(&["verify", "--results", dir.to_str().unwrap()]);
    assert_eq!(v.status.code(), Some(1), "{}", text(&v));
    assert!(
        String::from_utf8_lossy(&v.stderr).contains(&file.display().to_string()),
        "{}",
        text(&v)
    );

    let p = run(&[
        "plan",
        tiny().to_str().unwrap(),
        "--results",
        dir.to_str().unwrap(),
    ]);
    assert!(p.status.success());
    let plan = String::from_utf8_lossy(&p.stdout);
    assert!(
        plan.contains(&format!("checksum mismatch: {}", file.display())),
        "{plan}"
    );
    assert!(
        plan.contains(&format!("{} cached, 1 to run", TINY_NODES - 1)),
        "{plan}"
    );

    // The rerun recomputes that one node, with the same bytes as before.
    let third = run_tiny(&dir, &[]);
    let computed = computed_nodes(&third);
    assert_eq!(computed.len(), 1, "{}", text(&third));
    assert_eq!(computed[0].0, "shear");
    assert_eq!(std::fs::read(&file).unwrap(), good);
    assert_eq!(
        run(&["verify", "--results", dir.to_str().unwrap()])
            .status
            .code(),
        Some(0)
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// SIGKILL at several moments: the cache stays valid (verify passes: no entry is half
/// written), and the rerun computes exactly the nodes that were missing and ends with the
/// same bytes as an uninterrupted run.
#[test]
fn sigkill_at_any_moment_leaves_a_valid_cache_and_rerun_completes_only_the_missing_work() {
    // During the pack, during the shears, during the observes.
    for (entries, delay_ms) in [(0usize, 40u64), (1, 10), (5, 0)] {
        let dir = temp_dir(&format!("kill{entries}"));
        let present = kill_run_after(&tiny(), &dir, entries, delay_ms);
        assert!(present < TINY_NODES, "the kill left a complete cache");
        let rerun = run_tiny(&dir, &[]);
        assert_eq!(
            computed_nodes(&rerun).len(),
            TINY_NODES - present,
            "kill at {entries} entries + {delay_ms} ms left {present} entries: {}",
            text(&rerun)
        );
        assert_eq!(
            &artifact_digests(&dir),
            reference_digests(),
            "kill at {entries} entries + {delay_ms} ms"
        );
        // The dead run's temporary directories and locks are garbage now.
        let gc = run(&["gc", "--results", dir.to_str().unwrap()]);
        assert!(gc.status.success(), "{}", text(&gc));
        assert_eq!(
            std::fs::read_dir(dir.join("cache-v1/tmp")).unwrap().count(),
            0
        );
        assert_eq!(
            std::fs::read_dir(dir.join("cache-v1/locks"))
                .unwrap()
                .count(),
            0
        );
        assert_eq!(entry_count(&dir), TINY_NODES);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
