//! Sharing and scale-out on the tiny campaign: a bundle round trip that computes nothing
//! afterwards, refusal of a changed byte anywhere (nothing partial left behind), refusal to
//! overwrite a different entry, `run --case` / `--shard`, and the Slurm script.

use std::path::Path;

use super::support::{
    artifact_digests, computed_nodes, edited_tiny, entry_count, run, run_manifest, run_tiny,
    temp_dir, text, tiny, walk_files, TINY_NODES,
};

fn export(results: &Path, bundle: &Path, extra: &[&str]) -> std::process::Output {
    let mut args: Vec<String> = vec![
        "export".into(),
        tiny().to_str().unwrap().to_owned(),
        "--results".into(),
        results.to_str().unwrap().to_owned(),
        "-o".into(),
        bundle.to_str().unwrap().to_owned(),
    ];
    args.extend(extra.iter().map(|s| s.to_string()));
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    run(&args)
}

fn import(bundle: &Path, results: &Path) -> std::process::Output {
    run(&[
        "import",
        bundle.to_str().unwrap(),
        "--results",
        results.to_str().unwrap(),
    ])
}

#[test]
fn a_bundle_round_trip_computes_nothing_and_any_changed_byte_is_refused() {
    let a = temp_dir("share-a");
    run_tiny(&a, &[]);
    let bundle = a.join("tiny.bundle");
    let o = export(&a, &bundle, &[]);
    assert!(o.status.success(), "{}", text(&o));

    let c = temp_dir("share-c");
    let o = import(&bundle, &c);
    assert!(o.status.success(), "{}", text(&o));
    assert!(String::from_utf8_lossy(&o.stdout).contains(&format!("{TINY_NODES} entries added")));
    let v = run(&["verify", "--results", c.to_str().unwrap()]);
    assert_eq!(v.status.code(), Some(0), "{}", text(&v));
    // gc before any run here keeps every imported entry (the import recorded their nodes).
    let imports = || {
        walk_files(&c.join("cache-v1/imports"))
            .iter()
            .filter(|p| p.extension().is_some_and(|e| e == "toml"))
            .count()
    };
    assert_eq!(imports(), TINY_NODES);
    let gc = run(&["gc", "--results", c.to_str().unwrap()]);
    assert!(gc.status.success(), "{}", text(&gc));
    assert_eq!(
        entry_count(&c),
        TINY_NODES,
        "gc kept the imported entries: {}",
        text(&gc)
    );
    let rerun = run_tiny(&c, &[]);
    assert!(computed_nodes(&rerun).is_empty(), "{}", text(&rerun));
    assert_eq!(artifact_digests(&c), artifact_digests(&a), "the same bytes");
    // The run recorded its own nodes, which removed their import records; gc keeps the
    // entries, referenced by the run's records now.
    assert_eq!(imports(), 0, "{}", text(&rerun));
    let gc = run(&["gc", "--results", c.to_str().unwrap()]);
    assert!(gc.status.success(), "{}", text(&gc));
    assert_eq!(entry_count(&c), TINY_NODES);
    // Records of an earlier run here of another version of the campaign (same name, another
    // analysis setting: other observe, fit and report keys) do not unroot a later import:
    // gc keeps both versions' entries.
    let c3 = temp_dir("share-c3");
    let other = edited_tiny(&c3, |t| t.replace("wall_band_d = 1.0", "wall_band_d = 1.5"));
    run_manifest(&other, &c3, &["--quiet"]);
    assert_eq!(entry_count(&c3), TINY_NODES);
    assert!(import(&bundle, &c3).status.success());
    // Pack and shears shared; the imported observes, fit and report added.
    assert_eq!(entry_count(&c3), TINY_NODES + 6);
    let gc = run(&["gc", "--results", c3.to_str().unwrap()]);
    assert!(gc.status.success(), "{}", text(&gc));
    assert_eq!(entry_count(&c3), TINY_NODES + 6, "{}", text(&gc));
    let _ = std::fs::remove_dir_all(&c3);
    // A second import finds everything present with the same bytes.
    let o = import(&bundle, &c);
    assert!(o.status.success(), "{}", text(&o));
    assert!(String::from_utf8_lossy(&o.stdout)
        .contains(&format!("0 entries added, {TINY_NODES} already present")));

    // One changed byte anywhere (envelope, tar headers, file data, padding, the end blocks):
    // refused with a non-zero exit, and nothing enters the cache.
    let good = std::fs::read(&bundle).unwrap();
    let n = good.len();
    for pos in [0, 19, 40, 90, 700, 1500, n / 3, n / 2, n - 700, n - 1] {
        let mut bad = good.clone();
        bad[pos] ^= 0x20;
        let path = a.join("bad.bundle");
        std::fs::write(&path, &bad).unwrap();
        let d = temp_dir("share-d");
        let o = import(&path, &d);
        assert_ne!(o.status.code(), Some(0), "byte {pos}: {}", text(&o));
        assert!(
            String::from_utf8_lossy(&o.stderr).contains("bad.bundle"),
            "byte {pos}: {}",
            text(&o)
        );
        assert_eq!(entry_count(&d), 0, "byte {pos}: nothing imported");
        let _ = std::fs::remove_dir_all(&d);
    }
    // A file that is no bundle at all: refused before any cache is made for it.
    let d = temp_dir("share-not");
    let not_bundle = tiny();
    let o = import(&not_bundle, &d.join("r"));
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(!d.join("r").exists(), "a cache was made for a non-bundle");
    let _ = std::fs::remove_dir_all(&d);
    // A truncated bundle too.
    let path = a.join("short.bundle");
    std::fs::write(&path, &good[..n / 2]).unwrap();
    let d = temp_dir("share-e");
    assert_ne!(import(&path, &d).status.code(), Some(0));
    assert_eq!(entry_count(&d), 0);
    let _ = std::fs::remove_dir_all(&d);

    // An entry the cache holds with other bytes (consistently re-recorded) is never
    // overwritten: the import is refused, naming the entry.
    let c2 = temp_dir("share-c2");
    assert!(import(&bundle, &c2).status.success());
    let fit_dir = std::fs::read_dir(c2.join("cache-v1/fit"))
        .unwrap()
        .next()
        .unwrap()
        .unwrap()
        .path();
    let fits = fit_dir.join("fits.parquet");
    let mut bytes = std::fs::read(&fits).unwrap();
    bytes.push(0);
    std::fs::write(&fits, &bytes).unwrap();
    let meta_path = fit_dir.join("meta.toml");
    let mut meta: toml::Table = std::fs::read_to_string(&meta_path)
        .unwrap()
        .parse()
        .unwrap();
    let entry = meta["files"]["fits.parquet"].as_table().unwrap().clone();
    let mut entry = entry;
    entry.insert(
        "blake3".into(),
        blake3::hash(&bytes).to_hex().to_string().into(),
    );
    entry.insert("bytes".into(), (bytes.len() as i64).into());
    meta["files"]
        .as_table_mut()
        .unwrap()
        .insert("fits.parquet".into(), entry.into());
    std::fs::write(&meta_path, toml::to_string(&meta).unwrap()).unwrap();
    let o = import(&bundle, &c2);
    assert_ne!(o.status.code(), Some(0), "{}", text(&o));
    assert!(
        String::from_utf8_lossy(&o.stderr)
            .contains("different bytes (first differing file: fits.parquet)"),
        "{}",
        text(&o)
    );

    // --stages observe,fit,report: a small bundle without the shear time series.
    let small = a.join("small.bundle");
    let o = export(&a, &small, &["--stages", "observe,fit,report"]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(std::fs::metadata(&small).unwrap().len() < good.len() as u64);
    let index = granrheo_pipeline::cache::bundle::read_index(&small).unwrap();
    assert!(index
        .entries
        .iter()
        .all(|e| e.stage != "shear" && e.stage != "pack"));
    for d in [a, c, c2] {
        let _ = std::fs::remove_dir_all(d);
    }
}

#[test]
fn run_case_and_shard_compute_only_their_cases_and_slurm_writes_an_array() {
    let dir = temp_dir("shard");
    let campaign = granrheo_pipeline::manifest::load_campaign(&tiny()).unwrap();
    let ids: Vec<String> = campaign.cases.iter().map(|c| c.id.clone()).collect();
    let o = run_tiny(&dir, &["--case", &ids[1]]);
    let computed = computed_nodes(&o);
    // The shared packing, then that case's shear and observe.
    let stages: Vec<&str> = computed.iter().map(|(s, _)| s.as_str()).collect();
    assert_eq!(stages, ["pack", "shear", "observe"], "{}", text(&o));
    let o = run_tiny(&dir, &["--shard", "0/2"]);
    let stages: Vec<String> = computed_nodes(&o).into_iter().map(|(s, _)| s).collect();
    assert_eq!(
        stages.iter().filter(|s| *s == "shear").count(),
        ids.len().div_ceil(2),
        "{}",
        text(&o)
    );
    assert!(!stages.iter().any(|s| s == "fit" || s == "report"));

    let script = dir.join("job.sh");
    let o = run(&[
        "slurm",
        tiny().to_str().unwrap(),
        "--results",
        dir.to_str().unwrap(),
        "-o",
        script.to_str().unwrap(),
        "--threads",
        "2",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let text_of = std::fs::read_to_string(&script).unwrap();
    // Case 1 and shard 0 (cases 0 and 2 of 4) are cached: case 3 is the one pending.
    assert!(text_of.contains("--array=0-0%8"), "{text_of}");
    assert!(text_of.contains(&format!("'{}'", ids[3])), "{text_of}");
    assert!(text_of.contains("--cpus-per-task=2"));
    assert!(text_of.contains("--dependency=afterok:"));
    // POSIX sh inside --wrap (Slurm runs it with /bin/sh): no bash arrays there.
    assert!(text_of.contains("set -- $CASE_LIST; shift \"$SLURM_ARRAY_TASK_ID\""));
    assert!(text_of.contains("--case \"$1\""));
    let syntax = std::process::Command::new("bash")
        .arg("-n")
        .arg(&script)
        .output()
        .unwrap();
    assert!(
        syntax.status.success(),
        "bash -n: {}",
        String::from_utf8_lossy(&syntax.stderr)
    );
    let bad = run(&[
        "run",
        tiny().to_str().unwrap(),
        "--results",
        dir.to_str().unwrap(),
        "--case",
        "nope",
    ]);
    assert_eq!(bad.status.code(), Some(2));
    let bad = run(&["run", tiny().to_str().unwrap(), "--shard", "2/2"]);
    assert_eq!(bad.status.code(), Some(2));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn verify_recompute_confirms_the_bytes_and_names_the_first_differing_column() {
    let dir = temp_dir("recompute");
    run_tiny(&dir, &[]);
    let m = tiny();
    let (m, d) = (m.to_str().unwrap(), dir.to_str().unwrap());
    let o = run(&[
        "verify",
        m,
        "--results",
        d,
        "--recompute",
        "2",
        "--seed",
        "7",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let out = String::from_utf8_lossy(&o.stdout);
    assert_eq!(
        out.matches("byte-identical to the cache").count(),
        2,
        "{out}"
    );
    assert!(
        out.contains("reproducible: 2 case(s) recomputed (seed 7)"),
        "{out}"
    );

    // Alter one sample of every cached shear run consistently (file and its recorded digest):
    // plain `verify` cannot tell, recomputation can, and names the file and column.
    for item in std::fs::read_dir(dir.join("cache-v1/shear")).unwrap() {
        let entry = item.unwrap().path();
        let path = entry.join("timeseries.parquet");
        let mut table = granrheo_pipeline::parquet_io::read_table(&path).unwrap();
        let col = table
            .columns
            .iter_mut()
            .find(|c| c.name == "height_m")
            .expect("height column");
        if let granrheo_pipeline::parquet_io::ColumnValues::F64(v) = &mut col.values {
            v[3] *= 1.0 + 1e-12;
        }
        granrheo_pipeline::parquet_io::write_table(&path, &table).unwrap();
        let bytes = std::fs::read(&path).unwrap();
        let meta_path = entry.join("meta.toml");
        let mut meta: toml::Table = std::fs::read_to_string(&meta_path)
            .unwrap()
            .parse()
            .unwrap();
        let files = meta["files"].as_table_mut().unwrap();
        let digest = files["timeseries.parquet"].as_table_mut().unwrap();
        digest.insert(
            "blake3".into(),
            blake3::hash(&bytes).to_hex().to_string().into(),
        );
        digest.insert("bytes".into(), (bytes.len() as i64).into());
        std::fs::write(&meta_path, toml::to_string(&meta).unwrap()).unwrap();
    }
    assert_eq!(run(&["verify", "--results", d]).status.code(), Some(0));
    let o = run(&["verify", m, "--results", d, "--recompute", "1"]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("differs on recomputation: first in timeseries.parquet, column `height_m`"),
        "{err}"
    );
    // No scratch cache is left behind.
    assert_eq!(
        std::fs::read_dir(dir.join("cache-v1/tmp")).map_or(0, |r| r.count()),
        0
    );
    let _ = std::fs::remove_dir_all(&dir);
}
