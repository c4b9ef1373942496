//! Checkpoint and resume through the real binary: a chained, adaptively stopped campaign that
//! checkpoints by strain is SIGKILLed at seeded random moments after a checkpoint, and each
//! rerun resumes its running case from its checkpoint (saying so) and ends with the same bytes
//! as the run never stopped; a corrupted checkpoint is refused (named) and the case recomputed
//! from its start to the same bytes.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use super::support::*;

/// The tiny campaign chained (as chain.rs), checkpointing every 0.1 strain, no clock.
fn checkpointed_tiny(dir: &Path) -> PathBuf {
    edited_tiny(dir, |t| {
        t.replace(
            "bulk_stress = true\n",
            "bulk_stress = true\nstart = \"chain\"\nchain_strain_discard = 0.25\ntarget_mu_rel_se = 0.05\ncheck_every_strain = 0.25\ncheckpoint_every_strain = 0.1\ncheckpoint_every_minutes = 0\n",
        )
    })
}

/// Index files of the checkpoints present.
fn checkpoint_indexes(results: &Path) -> Vec<PathBuf> {
    let root = results.join("cache-v1/checkpoints/shear");
    let Ok(dirs) = std::fs::read_dir(&root) else {
        return Vec::new();
    };
    dirs.filter_map(|d| {
        let p = d.ok()?.path().join("index.toml");
        p.is_file().then_some(p)
    })
    .collect()
}

/// Starts a run and SIGKILLs it `extra_ms` after a checkpoint index first appears (or when
/// the run ends by itself). Returns whether it was killed.
fn kill_after_checkpoint(manifest: &Path, results: &Path, extra_ms: u64) -> bool {
    let mut child = spawn_quiet_run(manifest, results);
    let deadline = Instant::now() + Duration::from_secs(120);
    while checkpoint_indexes(results).is_empty() && Instant::now() < deadline {
        if child.try_wait().unwrap().is_some() {
            return false;
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    std::thread::sleep(Duration::from_millis(extra_ms));
    let killed = child.try_wait().unwrap().is_none();
    let _ = child.kill(); // SIGKILL on Unix
    child.wait().unwrap();
    killed
}

/// A small seeded generator for the kill moments (reproducible, not clustered).
fn delays(seed: u64, n: usize) -> Vec<u64> {
    let mut x = seed;
    (0..n)
        .map(|_| {
            x = x
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (x >> 33) % 120
        })
        .collect()
}

#[test]
fn a_killed_case_resumes_from_its_checkpoint_to_the_same_bytes() {
    let m = temp_dir("ckpt-manifest");
    let manifest = checkpointed_tiny(&m);
    let whole = temp_dir("ckpt-whole");
    run_to_end(&manifest, &whole, &["--quiet"]);
    let reference = artifact_digests(&whole);
    assert!(
        checkpoint_indexes(&whole).is_empty(),
        "a committed case leaves no checkpoint"
    );

    // Four kills in a row, each attempt resuming what the one before left (quietly).
    let dir = temp_dir("ckpt-killed");
    let mut resumed = 0;
    for extra_ms in delays(0x5eed, 4) {
        if !kill_after_checkpoint(&manifest, &dir, extra_ms) {
            break;
        }
        let v = run(&["verify", "--results", dir.to_str().unwrap()]);
        assert_eq!(v.status.code(), Some(0), "{}", text(&v));
    }
    let said = run_to_end(&manifest, &dir, &[]);
    resumed += said
        .matches("resumed from its checkpoint at strain")
        .count();
    assert_eq!(artifact_digests(&dir), reference, "{said}");
    assert!(checkpoint_indexes(&dir).is_empty(), "{said}");

    // One more kill, this time reading every rerun's words: the resume is said, and a
    // corrupted checkpoint is named and not used.
    let again = temp_dir("ckpt-corrupt");
    assert!(kill_after_checkpoint(&manifest, &again, 0));
    let index = checkpoint_indexes(&again)
        .pop()
        .expect("a checkpoint is left");
    let records = index.parent().unwrap().join("records-00001.bin");
    let mut bytes = std::fs::read(&records).unwrap();
    let last = bytes.len() - 1;
    bytes[last] ^= 0x40;
    std::fs::write(&records, bytes).unwrap();
    let said = run_to_end(&manifest, &again, &[]);
    assert!(
        said.contains("its checkpoint is unusable") && said.contains("records-00001.bin"),
        "{said}"
    );
    assert_eq!(artifact_digests(&again), reference);

    // And one clean resume, counted.
    let third = temp_dir("ckpt-resume");
    assert!(kill_after_checkpoint(&manifest, &third, 30));
    let lines = plan_lines(&manifest, &third);
    assert!(
        lines.iter().any(
            |l| l.starts_with("shear") && l.contains("[resumes from its checkpoint at strain ")
        ),
        "{lines:#?}"
    );
    // The compute time of the killed part is carried: each index records the time so far,
    // and the resumed entry's recorded wall time includes it.
    let left: Vec<(String, f64)> = checkpoint_indexes(&third)
        .iter()
        .map(|p| {
            let t: toml::Table = std::fs::read_to_string(p).unwrap().parse().unwrap();
            let key = t["key"].as_str().unwrap().to_owned();
            (key, t["compute_s"].as_float().expect("compute_s recorded"))
        })
        .collect();
    assert!(!left.is_empty(), "the kill left no checkpoint");
    assert!(left.iter().all(|(_, s)| *s > 0.0), "{left:?}");
    let said = run_to_end(&manifest, &third, &[]);
    resumed += said
        .matches("resumed from its checkpoint at strain")
        .count();
    assert_eq!(artifact_digests(&third), reference, "{said}");
    for (key, before_s) in &left {
        let meta = third.join("cache-v1/shear").join(key).join("meta.toml");
        let t: toml::Table = std::fs::read_to_string(&meta).unwrap().parse().unwrap();
        let wall_s = t["wall_time_s"].as_float().unwrap();
        assert!(
            wall_s >= *before_s,
            "{}: {wall_s} s recorded, {before_s} s before the kill",
            meta.display()
        );
    }
    assert!(resumed >= 1, "no rerun resumed from a checkpoint: {said}");
    for d in [m, whole, dir, again, third] {
        std::fs::remove_dir_all(&d).unwrap();
    }
}
