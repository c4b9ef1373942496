//! `reproduce-paper` on the shipped smoke manifest (4 μ_p × 4 I, ~10 s on 2 cores): every stage
//! runs and every equation group of the paper is actually fitted, not skipped. The physics
//! checks are coarse on purpose (a tiny, soft cell): they catch sign and ordering errors, not
//! percent-level disagreement with the paper.

use super::support::{run, temp_dir, text};
use std::path::Path;

fn param(fits: &toml::Table, group: &str, label: &str, name: &str) -> f64 {
    fits[group][label]["params"][name]["value"]
        .as_float()
        .unwrap_or_else(|| panic!("{group}.{label}.{name} has a value"))
}

#[test]
fn smoke_reproduction_fits_every_equation_group() {
    let dir = temp_dir("smoke");
    let manifest = Path::new(env!("CARGO_MANIFEST_DIR")).join("../manifests/smoke.toml");
    let o = run(&[
        "reproduce-paper",
        manifest.to_str().unwrap(),
        "--results",
        dir.to_str().unwrap(),
        "-j",
        "2",
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    assert_no_infinite_floats(&dir);
    let fits: toml::Table = std::fs::read_to_string(dir.join("smoke/report/fits.toml"))
        .unwrap()
        .parse()
        .unwrap();
    for g in granrheo_pipeline::report::REQUIRED_GROUPS.map(|g| g.name()) {
        assert_eq!(
            fits[g]["status"].as_str(),
            Some("fitted"),
            "group {g} was not fitted: {}",
            fits[g]
        );
    }
    // Eq. 1 converges for every μ_p of the sweep.
    for mu in ["0.001", "0.03", "0.1", "0.4"] {
        let label = format!("mu_p={mu}");
        let status = fits["mu_of_I"][label.as_str()]["status"].as_str().unwrap();
        assert_eq!(status, "converged", "mu_of_I {label}");
    }
    // Friction raises the quasi-static friction coefficient, and μ_s stays physical.
    let low = param(&fits, "mu_of_I", "mu_p=0.001", "mu_s");
    let high = param(&fits, "mu_of_I", "mu_p=0.4", "mu_s");
    assert!(
        low > 0.05 && high < 0.6 && high > low + 0.1,
        "mu_s(0.001) = {low}, mu_s(0.4) = {high}"
    );

    // Issue 9's interface: smoke chains and stops adaptively, and its rows say so.
    let t = granrheo_pipeline::parquet_io::read_table(&dir.join("smoke/observed.parquet")).unwrap();
    let (ids, start) = (
        t.strings("case_id").unwrap(),
        t.strings("start_from").unwrap(),
    );
    let (sampled, reason) = (
        t.f64s("strain_sampled").unwrap(),
        t.strings("stop_reason").unwrap(),
    );
    let chained = start.iter().filter(|s| *s != "packing").count();
    assert_eq!(
        chained, 16,
        "four chains of five, each from I = 0.3: {start:?}"
    );
    for i in 0..ids.len() {
        if start[i] != "packing" {
            assert!(
                ids.contains(&start[i]),
                "{}: unknown upstream {}",
                ids[i],
                start[i]
            );
        }
        assert!(
            ["target_met", "cap_reached", "drifting_at_cap"].contains(&reason[i].as_str()),
            "{}: {}",
            ids[i],
            reason[i]
        );
        // Stopped at a check (every 0.5 past the discard, the first at 0.5) or at the cap of 6.
        assert!(
            sampled[i] > 0.4 && sampled[i] < 6.01,
            "{}: {}",
            ids[i],
            sampled[i]
        );
    }
    assert!(
        reason.iter().any(|r| r == "target_met"),
        "no case stopped early: {reason:?}"
    );

    // Issue 12's interface on the same results: export, import elsewhere, verify, and a run
    // there computes nothing; the Slurm script is a job array.
    let bundle = dir.join("b.bundle");
    let other = temp_dir("smoke-import");
    let m = manifest.to_str().unwrap();
    let (d, b, c) = (
        dir.to_str().unwrap(),
        bundle.to_str().unwrap(),
        other.to_str().unwrap(),
    );
    for args in [
        vec!["export", m, "--results", d, "-o", b],
        vec!["import", b, "--results", c],
        vec!["verify", "--results", c],
    ] {
        let o = run(&args);
        assert!(o.status.success(), "{args:?}: {}", text(&o));
    }
    let o = run(&["run", m, "--results", c, "-j", "2"]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("0 computed, 43 cached"),
        "{}",
        text(&o)
    );
    let script = other.join("job.sh");
    let o = run(&["slurm", m, "--results", d, "-o", script.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o));
    // Every case cached: one task per chain (smoke's four μ_p chains), each verifying.
    assert!(std::fs::read_to_string(&script)
        .unwrap()
        .contains("--array=0-3%8"));
    let _ = std::fs::remove_dir_all(&other);
}

/// Issue 14 item 15: no artifact holds a non-finite float. "No data" is a Parquet null (read
/// back as NaN by the pipeline's reader, never stored as one), so every value read that is not
/// NaN must be finite, and a stored NaN is impossible by construction of the writer.
fn assert_no_infinite_floats(results: &Path) {
    let mut stack = vec![results.to_path_buf()];
    let mut checked = 0usize;
    while let Some(dir) = stack.pop() {
        for entry in std::fs::read_dir(&dir).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                stack.push(path);
            } else if path.extension().is_some_and(|e| e == "parquet") {
                let table = granrheo_pipeline::parquet_io::read_table(&path).unwrap();
                for name in table.names() {
                    if let Ok(values) = table.f64s(name) {
                        if let Some(bad) = values.iter().find(|v| v.is_infinite()) {
                            panic!("{}: column {name} holds {bad}", path.display());
                        }
                    }
                }
                checked += 1;
            }
        }
    }
    assert!(checked > 50, "only {checked} Parquet files");
}
