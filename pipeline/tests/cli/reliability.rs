//! Issue 14: hostile input and faults through the real binary.

use std::time::{Duration, Instant};

use super::support::*;

/// Item 1: a campaign named like the cache is refused before anything runs (rc 2, the key named).
#[test]
fn reliability_campaign_named_cache_v1_is_refused_and_the_cache_stays_sound() {
    let dir = temp_dir("reserved");
    let manifest = edited_tiny(&dir, |t| {
        t.replacen("name = \"tiny\"", "name = \"cache-v1\"", 1)
    });
    let o = run(&[
        "run",
        manifest.to_str().unwrap(),
        "--results",
        dir.to_str().unwrap(),
        "--quiet",
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("campaign.name") && err.contains("reserved"),
        "{err}"
    );
    assert!(!dir.join("cache-v1").exists(), "nothing may be written");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Item 2: a 10⁷-case sweep is refused at once, naming the product.
#[test]
fn reliability_a_ten_million_case_sweep_is_refused_quickly() {
    let dir = temp_dir("huge");
    let mu: Vec<String> = (1..=3162).map(|k| format!("{}", k as f64 * 1e-4)).collect();
    let inertial: Vec<String> = (1..=3163).map(|k| format!("{}", k as f64 * 1e-4)).collect();
    let manifest = edited_tiny(&dir, |t| {
        let mut out = String::new();
        for line in t.lines() {
            if line.starts_with("mu_p = ") {
                out.push_str(&format!("mu_p = [{}]\n", mu.join(", ")));
            } else if line.starts_with("inertial_number = ") {
                out.push_str(&format!("inertial_number = [{}]\n", inertial.join(", ")));
            } else {
                out.push_str(line);
                out.push('\n');
            }
        }
        out
    });
    let start = Instant::now();
    let o = run(&[
        "plan",
        manifest.to_str().unwrap(),
        "--results",
        dir.to_str().unwrap(),
    ]);
    let took = start.elapsed();
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("10001406 cases"), "{err}");
    // Not a timing assertion on the engine: a refusal must not expand the sweep at all.
    assert!(took < Duration::from_secs(30), "took {took:?}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Item 3: exported files carry checksums that verify checks, plan reports and run restores
/// with a line saying so.
#[test]
fn reliability_verify_checks_the_exported_files() {
    let dir = temp_dir("exports");
    run_tiny(&dir, &["--quiet"]);
    let ok = run(&["verify", "--results", dir.to_str().unwrap()]);
    assert_eq!(ok.status.code(), Some(0), "{}", text(&ok));
    assert!(String::from_utf8_lossy(&ok.stdout).contains("of 1 campaign(s) match"));

    let observed = dir.join("tiny/observed.parquet");
    let fits = dir.join("tiny/report/fits.toml");
    let (good_obs, good_fits) = (
        std::fs::read(&observed).unwrap(),
        std::fs::read(&fits).unwrap(),
    );
    for (file, good) in [(&observed, &good_obs), (&fits, &good_fits)] {
        let mut bad = good.clone();
        let mid = bad.len() / 2;
        bad[mid] ^= 0x01;
        std::fs::write(file, &bad).unwrap();
    }
    let v = run(&["verify", "--results", dir.to_str().unwrap()]);
    assert_eq!(v.status.code(), Some(1), "{}", text(&v));
    let err = String::from_utf8_lossy(&v.stderr);
    for file in [&observed, &fits] {
        assert!(err.contains(&file.display().to_string()), "{err}");
    }

    let p = run(&[
        "plan",
        tiny().to_str().unwrap(),
        "--results",
        dir.to_str().unwrap(),
    ]);
    assert!(p.status.success(), "{}", text(&p));
    let plan = String::from_utf8_lossy(&p.stdout);
    assert!(plan.contains("2 file(s) to restore"), "{plan}");
    assert!(plan.contains(&observed.display().to_string()), "{plan}");

    let again = run_tiny(&dir, &["--quiet"]);
    let said = String::from_utf8_lossy(&again.stderr);
    assert!(
        said.contains("restored from the cache") && said.contains(&fits.display().to_string()),
        "{said}"
    );
    assert_eq!(std::fs::read(&observed).unwrap(), good_obs);
    assert_eq!(std::fs::read(&fits).unwrap(), good_fits);
    let ok = run(&["verify", "--results", dir.to_str().unwrap()]);
    assert_eq!(ok.status.code(), Some(0), "{}", text(&ok));
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Item 12: staging folders left by a dead export are removed by gc.
#[test]
fn reliability_gc_removes_dead_report_staging() {
    let dir = temp_dir("staging");
    run_tiny(&dir, &["--quiet"]);
    // pid 4194304 is above Linux's pid_max limit: never alive.
    let dead = [
        dir.join("tiny/.report-tmp-4194304"),
        dir.join("tiny/.report-old-4194304"),
    ];
    for d in &dead {
        std::fs::create_dir_all(d).unwrap();
        std::fs::write(d.join("index.html"), b"<html>").unwrap();
    }
    let o = run(&["gc", "--results", dir.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o));
    for d in &dead {
        assert!(!d.exists(), "{} left behind: {}", d.display(), text(&o));
    }
    assert!(dir.join("tiny/report/index.html").is_file());
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A node record that cannot be read stops gc before it removes anything (gc keeps what the
/// records point at, so it must not guess), naming the record.
#[test]
fn reliability_gc_refuses_an_unreadable_node_record_and_removes_nothing() {
    let dir = temp_dir("badrecord");
    run_tiny(&dir, &["--quiet"]);
    let records = walk_files(&dir.join("cache-v1/nodes"));
    let victim = records
        .iter()
        .find(|p| p.to_string_lossy().contains("/report/"))
        .expect("the report node's record");
    std::fs::write(victim, "garbage =").unwrap();
    let o = run(&["gc", "--results", dir.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains(&*victim.to_string_lossy()), "{err}");
    assert!(err.contains("unreadable node record"), "{err}");
    assert_eq!(
        entry_count(&dir),
        TINY_NODES,
        "nothing removed: {}",
        text(&o)
    );
    // A run rewrites the record, and gc is sound again.
    run_tiny(&dir, &["--quiet"]);
    let o = run(&["gc", "--results", dir.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o));
    assert_eq!(entry_count(&dir), TINY_NODES);
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Items 5, 6, 11: every subcommand has --help; thread counts are checked at the command line;
/// a results path that is a file is refused by plan and status.
#[test]
fn reliability_help_thread_bounds_and_results_file() {
    for cmd in [
        "run",
        "reproduce-paper",
        "plan",
        "status",
        "verify",
        "gc",
        "bench",
    ] {
        for flag in ["--help", "-h"] {
            let o = run(&[cmd, flag]);
            assert_eq!(o.status.code(), Some(0), "{cmd} {flag}: {}", text(&o));
            let help = String::from_utf8_lossy(&o.stdout);
            assert!(help.contains(&format!("granrheo {cmd}")), "{cmd}: {help}");
        }
    }
    let run_help = String::from_utf8_lossy(&run(&["run", "--help"]).stdout).into_owned();
    for option in ["--results", "--jobs", "--threads", "--quiet", "--force"] {
        assert!(run_help.contains(option), "{run_help}");
    }
    let manifest = tiny();
    for (flag, value) in [("-j", "100000"), ("--threads", "10000"), ("-j", "0")] {
        let o = run(&["run", manifest.to_str().unwrap(), flag, value]);
        assert_eq!(o.status.code(), Some(2), "{flag} {value}: {}", text(&o));
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains(flag) && err.contains("1 to"), "{err}");
    }
    let dir = temp_dir("resfile");
    let file = dir.join("a-file");
    std::fs::write(&file, b"x").unwrap();
    for cmd in ["plan", "status"] {
        let o = run(&[
            cmd,
            manifest.to_str().unwrap(),
            "--results",
            file.to_str().unwrap(),
        ]);
        assert_eq!(o.status.code(), Some(2), "{cmd}: {}", text(&o));
        assert!(
            String::from_utf8_lossy(&o.stderr).contains("not a directory"),
            "{}",
            text(&o)
        );
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Item 13: an edited `physics_revision` in an entry's meta.toml is caught by verify and plan.
#[test]
fn reliability_an_edited_physics_revision_is_caught() {
    let dir = temp_dir("revision");
    run_tiny(&dir, &["--quiet"]);
    let shear = dir.join("cache-v1/shear");
    let entry = std::fs::read_dir(&shear)
        .unwrap()
        .next()
        .unwrap()
        .unwrap()
        .path();
    let meta = entry.join("meta.toml");
    let meta_text = std::fs::read_to_string(&meta).unwrap();
    let line = meta_text
        .lines()
        .find(|l| l.starts_with("physics_revision"))
        .unwrap()
        .to_owned();
    std::fs::write(&meta, meta_text.replacen(&line, "physics_revision = 99", 1)).unwrap();
    let v = run(&["verify", "--results", dir.to_str().unwrap()]);
    assert_eq!(v.status.code(), Some(1), "{}", text(&v));
    let err = String::from_utf8_lossy(&v.stderr);
    assert!(
        err.contains(&meta.display().to_string()) && err.contains("physics_revision 99"),
        "{err}"
    );
    let p = run(&[
        "plan",
        tiny().to_str().unwrap(),
        "--results",
        dir.to_str().unwrap(),
    ]);
    let plan = String::from_utf8_lossy(&p.stdout);
    assert!(
        plan.contains(&format!("{} cached, 1 to run", TINY_NODES - 1)),
        "{plan}"
    );
    // The rerun recomputes it and the cache is sound again.
    run_tiny(&dir, &["--quiet"]);
    let ok = run(&["verify", "--results", dir.to_str().unwrap()]);
    assert_eq!(ok.status.code(), Some(0), "{}", text(&ok));
    std::fs::remove_dir_all(&dir).unwrap();
}
