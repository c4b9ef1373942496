//! Chained, adaptively stopped campaigns through the real binary: the same bytes at any job and
//! thread count, SIGKILL at any moment recovers exactly, and `plan` shows the chain.

use std::path::{Path, PathBuf};

use super::support::*;

/// The tiny campaign chained from I = 0.3 down, each chained case discarding 0.25 strain,
/// stopping adaptively (checks every 0.25 strain, target 5 %).
fn chained_tiny(dir: &Path) -> PathBuf {
    edited_tiny(dir, |t| {
        t.replace(
            "bulk_stress = true\n",
            "bulk_stress = true\nstart = \"chain\"\nchain_strain_discard = 0.25\ntarget_mu_rel_se = 0.05\ncheck_every_strain = 0.25\n",
        )
    })
}

fn run_chain(manifest: &Path, results: &Path, extra: &[&str]) -> std::process::Output {
    let mut args = vec![
        "run",
        manifest.to_str().unwrap(),
        "--results",
        results.to_str().unwrap(),
        "--quiet",
    ];
    args.extend_from_slice(extra);
    let o = run(&args);
    assert!(o.status.success(), "{}", text(&o));
    o
}

#[test]
fn a_chained_campaign_is_the_same_bytes_at_any_job_and_thread_count_and_survives_sigkill() {
    let m = temp_dir("chain-manifest");
    let manifest = chained_tiny(&m);
    let one = temp_dir("chain-j1");
    run_chain(&manifest, &one, &["-j", "1", "--threads", "1"]);
    let reference = artifact_digests(&one);
    // Two final states (the heads and middles of two chains of two: I = 0.3 → 0.15), so
    // chaining really ran.
    let finals = reference
        .keys()
        .filter(|k| k.ends_with("final_state.parquet"))
        .count();
    assert_eq!(finals, 2, "{reference:?}");
    let two = temp_dir("chain-j2");
    let mut args = vec!["-j", "2"];
    args.extend(TWO_ENGINE_THREADS);
    run_chain(&manifest, &two, &args);
    assert_two_engine_threads(&two);
    assert_eq!(
        artifact_digests(&two),
        reference,
        "-j 2, two engine threads"
    );

    // During the pack, and in the middle of the chains.
    for (entries, delay_ms) in [(0usize, 60u64), (3, 0)] {
        let dir = temp_dir(&format!("chain-kill{entries}"));
        let present = kill_run_after(&manifest, &dir, entries, delay_ms);
        assert!(present < TINY_NODES, "the kill left a complete cache");
        let rerun = run(&[
            "run",
            manifest.to_str().unwrap(),
            "--results",
            dir.to_str().unwrap(),
        ]);
        assert!(rerun.status.success(), "{}", text(&rerun));
        assert_eq!(
            computed_nodes(&rerun).len(),
            TINY_NODES - present,
            "kill at {entries} entries + {delay_ms} ms left {present} entries; the rerun computes only the rest: {}",
            text(&rerun)
        );
        assert_eq!(entry_count(&dir), TINY_NODES);
        assert_eq!(
            artifact_digests(&dir),
            reference,
            "kill at {entries} entries + {delay_ms} ms"
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }
    for d in [m, one, two] {
        std::fs::remove_dir_all(&d).unwrap();
    }
}

#[test]
fn plan_shows_the_chain_and_a_change_reruns_only_that_case_and_below() {
    let m = temp_dir("chain-plan-manifest");
    let manifest = chained_tiny(&m);
    let results = temp_dir("chain-plan");
    let lines = plan_lines(&manifest, &results);
    let chained: Vec<&String> = lines
        .iter()
        .filter(|l| l.starts_with("shear") && l.contains("[starts from "))
        .collect();
    assert_eq!(chained.len(), 2, "{lines:#?}");
    assert!(
        chained[0].contains("mu0.01_I0.15_r0")
            && chained[0].contains("[starts from mu0.01_I0.3_r0's final state]"),
        "{}",
        chained[0]
    );
    run_chain(&manifest, &results, &[]);
    // The chain's head samples longer: it and the case chained from it rerun, with the reason.
    let longer = m.join("longer.toml");
    std::fs::write(
        &longer,
        std::fs::read_to_string(&manifest)
            .unwrap()
            .replace("strain_sample = 1.0", "strain_sample = [1.0, 1.25]"),
    )
    .unwrap();
    let lines = plan_lines(&longer, &results);
    let dirty: Vec<&String> = lines
        .iter()
        .filter(|l| l.starts_with("shear") && l.contains("run:"))
        .collect();
    assert_eq!(
        dirty.len(),
        4,
        "both heads (I = 0.3) and both chained cases: {lines:#?}"
    );
    assert!(
        lines.iter().any(|l| l.starts_with("shear")
            && l.contains("mu0.4_I0.15_r0")
            && l.contains("upstream shear mu0.4_I0.3_r0 artifact changed")),
        "{lines:#?}"
    );
    for d in [m, results] {
        std::fs::remove_dir_all(&d).unwrap();
    }
}

#[test]
fn lammps_export_of_a_chained_case_starts_from_its_upstream_final_state() {
    let m = temp_dir("chain-lammps-manifest");
    let manifest = chained_tiny(&m);
    let results = temp_dir("chain-lammps");
    let out = results.join("lmp");
    let export = || {
        run(&[
            "lammps",
            "export",
            manifest.to_str().unwrap(),
            "mu0.4_I0.15_r0",
            "--results",
            results.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
        ])
    };
    // Before the chain ran: a clear error naming the upstream case and the command.
    let o = export();
    assert!(!o.status.success());
    let msg = text(&o);
    assert!(
        msg.contains("starts from case mu0.4_I0.3_r0's final state")
            && msg.contains("--case mu0.4_I0.3_r0"),
        "{msg}"
    );
    run_chain(&manifest, &results, &[]);
    let o = export();
    assert!(o.status.success(), "{}", text(&o));
    let readme = std::fs::read_to_string(out.join("README.md")).unwrap();
    assert!(readme.contains("## Chained start"), "{readme}");
    // The data file holds the upstream's final state, not the packing the chain's head
    // (exported beside it) starts from: the same atoms, other positions.
    let head = results.join("lmp-head");
    let o = run(&[
        "lammps",
        "export",
        manifest.to_str().unwrap(),
        "mu0.4_I0.3_r0",
        "--results",
        results.to_str().unwrap(),
        "-o",
        head.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let atoms = |d: &Path| {
        let t = std::fs::read_to_string(d.join("data.lammps")).unwrap();
        let n = t
            .lines()
            .find(|l| l.ends_with(" atoms"))
            .unwrap()
            .to_string();
        (n, t)
    };
    let (n_chained, chained) = atoms(&out);
    let (n_head, head_text) = atoms(&head);
    assert_eq!(n_chained, n_head);
    assert_ne!(chained, head_text);
    for d in [m, results] {
        std::fs::remove_dir_all(&d).unwrap();
    }
}

#[test]
fn slurm_runs_each_chain_as_one_task() {
    let m = temp_dir("chain-slurm-manifest");
    let manifest = chained_tiny(&m);
    let results = temp_dir("chain-slurm");
    let script = results.join("job.sh");
    let o = run(&[
        "slurm",
        manifest.to_str().unwrap(),
        "--results",
        results.to_str().unwrap(),
        "-o",
        script.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let job = std::fs::read_to_string(&script).unwrap();
    // Two chains (I = 0.3 → 0.15 for each μ_p): two tasks, each the chain's last case.
    assert!(job.contains("--array=0-1%8"), "{job}");
    assert!(
        job.contains("'mu0.01_I0.15_r0'") && job.contains("'mu0.4_I0.15_r0'"),
        "{job}"
    );
    assert!(
        !job.contains("'mu0.01_I0.3_r0'"),
        "a chain head is no task of its own: {job}"
    );
    for d in [m, results] {
        std::fs::remove_dir_all(&d).unwrap();
    }
}
