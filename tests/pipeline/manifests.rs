//! Manifests and stage keys: every bad fixture fails with its stated message, every good
//! manifest loads, golden keys are pinned, and keys react to exactly the inputs of their stage.

use std::path::{Path, PathBuf};

use granrheo_pipeline::dag::Stage;
use granrheo_pipeline::key::{self, campaign_keys, CampaignKeys, StageKey};
use granrheo_pipeline::manifest::{load_campaign, parse_campaign, Campaign, ShearTarget};

fn tests_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn fixtures(kind: &str) -> Vec<PathBuf> {
    let dir = tests_dir().join("fixtures/manifests").join(kind);
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|entry| entry.expect("directory entry").path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    files.sort();
    files
}

fn read(path: &Path) -> String {
    std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

fn parse(text: &str) -> Campaign {
    parse_campaign(text, Path::new("test.toml")).unwrap_or_else(|e| panic!("{e}"))
}

fn minimal() -> String {
    read(&tests_dir().join("fixtures/manifests/good/minimal.toml"))
}

/// `text` with `old` replaced once; fails if `old` is absent, so no edit silently does nothing.
fn edit(text: &str, old: &str, new: &str) -> String {
    assert!(text.contains(old), "`{old}` not in the manifest");
    text.replacen(old, new, 1)
}

/// The manifest a bad fixture stands for. A fixture that starts (after its description line)
/// with `#@ overlay on good/<base>.toml` holds only what differs from that base:
/// - `[section]` then `key = value` lines: set the key (its line replaced, or added after the
///   section's last key; a section the base lacks is appended);
/// - `#- section.key` removes a key's line, `#- [section]` the whole section;
/// - `#+ section: line` adds the line verbatim after the section's last key (a duplicate key).
///
/// The description replaces the base's first line, so positions in the messages (`line:col`)
/// are those of the composed manifest. Any other fixture is a whole manifest.
fn compose_fixture(text: &str) -> String {
    let mut overlay = text.lines();
    let description = overlay.next().unwrap_or("");
    let Some(base) = text
        .lines()
        .nth(1)
        .and_then(|l| l.strip_prefix("#@ overlay on "))
        .and_then(|l| l.split(':').next())
    else {
        return text.to_string();
    };
    let base_text = read(&tests_dir().join("fixtures/manifests").join(base));
    let mut lines: Vec<String> = base_text.lines().map(str::to_string).collect();
    lines[0] = description.to_string();
    let key_of = |l: &str| -> Option<String> {
        let l = l.trim_start();
        let (k, _) = l.split_once('=')?;
        let k = k.trim();
        (!k.is_empty() && !l.starts_with('#') && !l.starts_with('[')).then(|| k.to_string())
    };
    // (header index, end) of a section; end is the next header or the end of the text.
    let span = |lines: &[String], name: &str| -> Option<(usize, usize)> {
        let h = lines.iter().position(|l| l.trim() == format!("[{name}]"))?;
        let e = lines[h + 1..]
            .iter()
            .position(|l| l.starts_with('['))
            .map_or(lines.len(), |k| h + 1 + k);
        Some((h, e))
    };
    let last_key = |lines: &[String], (h, e): (usize, usize)| {
        (h + 1..e)
            .rev()
            .find(|&i| key_of(&lines[i]).is_some())
            .unwrap_or(h)
    };
    let mut section = String::new();
    for l in overlay.skip(1) {
        if let Some(target) = l.strip_prefix("#- ") {
            if let Some(name) = target.strip_prefix('[').and_then(|t| t.strip_suffix(']')) {
                let (h, e) = span(&lines, name).unwrap_or_else(|| panic!("no [{name}] in {base}"));
                lines.drain(h..e);
            } else {
                let (name, key) = target.split_once('.').expect("#- section.key");
                let (h, e) = span(&lines, name).unwrap_or_else(|| panic!("no [{name}] in {base}"));
                let i = (h + 1..e)
                    .find(|&i| key_of(&lines[i]).as_deref() == Some(key))
                    .unwrap_or_else(|| panic!("no {target} in {base}"));
                lines.remove(i);
            }
        } else if let Some(rest) = l.strip_prefix("#+ ") {
            let (name, raw) = rest.split_once(": ").expect("#+ section: line");
            let at = last_key(&lines, span(&lines, name).expect("#+ section exists")) + 1;
            lines.insert(at, raw.to_string());
        } else if ["#-", "#+", "#@"].iter().any(|d| l.starts_with(d)) {
            panic!("malformed overlay directive in a fixture: `{l}`");
        } else if l.starts_with('#') || l.trim().is_empty() {
            continue;
        } else if let Some(name) = l
            .strip_prefix('[')
            .and_then(|t| t.trim_end().strip_suffix(']'))
        {
            section = name.to_string();
            if span(&lines, name).is_none() {
                lines.push(String::new());
                lines.push(l.to_string());
            }
        } else {
            let key = key_of(l).unwrap_or_else(|| panic!("overlay line without a key: {l}"));
            let (h, e) = span(&lines, &section).expect("a key follows its [section]");
            match (h + 1..e).find(|&i| key_of(&lines[i]).as_deref() == Some(key.as_str())) {
                Some(i) => lines[i] = l.to_string(),
                None => {
                    let at = last_key(&lines, (h, e)) + 1;
                    lines.insert(at, l.to_string());
                }
            }
        }
    }
    lines.join("\n") + "\n"
}

#[test]
fn overlays_compose_onto_their_base() {
    let overlay = "# Bad: test.\n#@ overlay on good/minimal.toml: only differences\n\
                   [material]\nalpha = 2.3\n[numerics]\ndt_fraction = 0.3\n\
                   #- sweep.sigma_n_pa\n#+ numerics: skin_m = 1.0e-4\n[extras]\nx = 1\n#^ x\n";
    let composed = compose_fixture(overlay);
    let base = minimal();
    assert!(composed.starts_with("# Bad: test.\n[campaign]"));
    assert!(composed.contains("poisson = 0.2\nalpha = 2.3\n"));
    assert!(composed.contains("dt_fraction = 0.3\nskin_m = 2.5e-4\nskin_m = 1.0e-4\n"));
    assert!(!composed.contains("sigma_n_pa"));
    assert!(composed.ends_with("\n[extras]\nx = 1\n"));
    assert_eq!(
        composed.lines().count(),
        base.lines().count() + 1 + 1 - 1 + 3,
        "{composed}"
    );
    // A whole manifest passes through unchanged.
    assert_eq!(compose_fixture(&base), base);
}

#[test]
fn bad_fixtures_fail_with_their_stated_messages() {
    let files = fixtures("bad");
    assert!(files.len() >= 10, "only {} bad fixtures", files.len());
    let composed_dir = std::env::temp_dir().join(format!("granrheo-bad-{}", std::process::id()));
    std::fs::create_dir_all(&composed_dir).unwrap();
    let mut problems = Vec::new();
    for fixture in &files {
        let text = read(fixture);
        // The composed manifest, under the fixture's own name (messages start with it).
        let path = &composed_dir.join(fixture.file_name().unwrap());
        std::fs::write(path, compose_fixture(&text)).unwrap();
        let expected: Vec<&str> = text
            .lines()
            .filter_map(|l| l.strip_prefix("#^ "))
            .map(str::trim_end)
            .collect();
        if expected.is_empty() {
            problems.push(format!("{}: no `#^` expectation line", path.display()));
            continue;
        }
        match load_campaign(path) {
            Ok(c) => problems.push(format!(
                "{}: accepted ({} cases) but must fail",
                path.display(),
                c.cases.len()
            )),
            Err(err) => {
                let shown = err.to_string();
                if !shown.starts_with(&path.display().to_string()) {
                    problems.push(format!(
                        "{}: message does not start with the file: {shown}",
                        path.display()
                    ));
                }
                for fragment in &expected {
                    if !shown.contains(fragment) {
                        problems.push(format!(
                            "{}:\n    expected fragment: {fragment}\n    actual message:    {shown}",
                            path.display()
                        ));
                    }
                }
            }
        }
    }
    // Kept on failure, so that the composed manifests named in the messages can be read.
    assert!(
        problems.is_empty(),
        "{} problem(s) (composed manifests in {}):\n{}",
        problems.len(),
        composed_dir.display(),
        problems.join("\n")
    );
    let _ = std::fs::remove_dir_all(&composed_dir);
}

#[test]
fn an_unreadable_file_is_a_typed_error() {
    let path = tests_dir().join("fixtures/manifests/does-not-exist.toml");
    let err = load_campaign(&path).unwrap_err();
    assert_eq!(err.file, path);
    assert!(err.key.is_empty() && err.line_col.is_none());
    assert!(
        err.to_string().contains("cannot read the manifest"),
        "{err}"
    );
}

#[test]
fn every_good_fixture_and_shipped_manifest_loads() {
    let mut files = fixtures("good");
    let shipped = tests_dir().join("../manifests");
    let mut names: Vec<_> = std::fs::read_dir(&shipped)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    names.sort();
    assert!(names.len() >= 20, "{names:?}");
    files.extend(names);
    for path in &files {
        let campaign = load_campaign(path).unwrap_or_else(|e| panic!("{e}"));
        assert!(!campaign.cases.is_empty(), "{}", path.display());
        let mut ids: Vec<&str> = campaign.cases.iter().map(|c| c.id.as_str()).collect();
        ids.sort_unstable();
        ids.dedup();
        assert_eq!(
            ids.len(),
            campaign.cases.len(),
            "{}: case ids not unique",
            path.display()
        );
        // Keys are computable for every shipped campaign and distinct per case.
        let keys = campaign_keys(&campaign);
        // Equal pack labels ⇔ equal pack keys.
        for (a, ka) in campaign.cases.iter().zip(&keys.cases) {
            for (b, kb) in campaign.cases.iter().zip(&keys.cases) {
                assert_eq!(
                    a.pack_label == b.pack_label,
                    ka.pack == kb.pack,
                    "{} / {}",
                    a.id,
                    b.id
                );
            }
        }
        let mut shear: Vec<StageKey> = keys.cases.iter().map(|k| k.shear).collect();
        shear.sort_unstable();
        shear.dedup();
        assert_eq!(shear.len(), campaign.cases.len(), "{}", path.display());
    }
}

#[test]
fn shipped_manifests_promise_what_the_issue_asks() {
    let load = |name: &str| {
        load_campaign(&tests_dir().join(format!("../manifests/{name}.toml")))
            .unwrap_or_else(|e| panic!("{e}"))
    };
    let distinct = |c: &Campaign| {
        let mut mu: Vec<f64> = c.cases.iter().map(|k| k.mu_p).collect();
        mu.sort_by(f64::total_cmp);
        mu.dedup();
        let mut i: Vec<f64> = c
            .cases
            .iter()
            .filter_map(|k| match k.target {
                ShearTarget::InertialNumber(i) => Some(i),
                ShearTarget::WallSpeed { .. } => None,
            })
            .collect();
        i.sort_by(f64::total_cmp);
        i.dedup();
        (mu, i)
    };
    let smoke = load("smoke");
    let (mu, i) = distinct(&smoke);
    assert!(mu.len() >= 3 && i.len() >= 3, "smoke: {mu:?} × {i:?}");
    assert!(smoke.cases.iter().all(|c| c.pack.cell.n_mobile <= 250));

    let standard = load("standard");
    let (mu, i) = distinct(&standard);
    assert!(mu.len() >= 6 && i.len() >= 6, "standard: {mu:?} × {i:?}");
    assert!(
        mu[0] <= 1e-5 * (1.0 + 1e-12) && *mu.last().unwrap() >= 0.4,
        "{mu:?}"
    );
    assert!(
        i[0] <= 3e-3 * (1.0 + 1e-12) && *i.last().unwrap() >= 1.0 - 1e-12,
        "{i:?}"
    );
    assert!(
        standard.cases.iter().all(|c| c.kappa >= 1e4),
        "standard runs in the rigid limit"
    );
    let c = &standard.cases[0];
    assert_eq!(
        (c.pack.cell.lx_m, c.pack.cell.ly_m),
        (0.0583, 0.030),
        "the paper's box"
    );

    let paper = load("paper");
    let (mu, i) = distinct(&paper);
    assert!(mu.len() >= 6 && i.len() >= 6);
    assert!(paper
        .cases
        .iter()
        .all(|c| c.pack.contact.material.youngs_pa == 29e9));
    let quick = load("quick");
    let (mu, i) = distinct(&quick);
    assert!(mu.len() >= 4 && i.len() >= 4, "quick: {mu:?} × {i:?}");
    // Its sampled strain is given per I (a list parallel to sweep.inertial_number): every
    // case at the lowest I samples 3 strains, every case at I ≥ 0.06 samples 5.
    for c in &quick.cases {
        let ShearTarget::InertialNumber(i) = c.target else {
            panic!("quick sweeps I")
        };
        let expected = if i < 0.02 {
            3.0
        } else if i < 0.05 {
            4.0
        } else {
            5.0
        };
        assert_eq!(c.protocol.strain_sample, expected, "{}", c.id);
    }
}

// ---- golden keys -------------------------------------------------------------------------

fn golden_text(name: &str, campaign: &Campaign, keys: &CampaignKeys) -> String {
    let mut out = format!(
        "[{name}]\nfit = \"{}\"\nreport = \"{}\"\n",
        keys.fit, keys.report
    );
    for (case, k) in campaign.cases.iter().zip(&keys.cases) {
        out.push_str(&format!(
            "\n[{name}.cases.\"{}\"]\npack = \"{}\"\nshear = \"{}\"\nobserve = \"{}\"\n",
            case.id, k.pack, k.shear, k.observe
        ));
    }
    out
}

/// Keys of two fixed fixtures, pinned in tests/golden/manifest_keys.toml. A change means that
/// every cached result of every user would be recomputed: bump a physics revision on purpose,
/// or fix the accidental change. After an intended change, regenerate the file with
/// `GRANRHEO_BLESS_KEYS=1 cargo test --release -p granrheo-tests --test pipeline golden`.
#[test]
fn golden_keys_are_pinned() {
    let mut actual = String::from(
        "# Golden stage keys of tests/fixtures/manifests/good/{minimal,pairs}.toml.\n\
         # Regenerate only for an intended key change (see tests/pipeline/manifests.rs).\n",
    );
    for name in ["minimal", "pairs"] {
        let path = tests_dir().join(format!("fixtures/manifests/good/{name}.toml"));
        let campaign = load_campaign(&path).unwrap_or_else(|e| panic!("{e}"));
        actual.push('\n');
        actual.push_str(&golden_text(name, &campaign, &campaign_keys(&campaign)));
    }
    let golden = tests_dir().join("golden/manifest_keys.toml");
    if std::env::var_os("GRANRHEO_BLESS_KEYS").is_some() {
        std::fs::write(&golden, &actual).expect("write golden keys");
        return;
    }
    let expected = read(&golden);
    if expected != actual {
        let diff: Vec<String> = expected
            .lines()
            .zip(actual.lines())
            .filter(|(e, a)| e != a)
            .take(6)
            .map(|(e, a)| format!("  golden: {e}\n  now:    {a}"))
            .collect();
        panic!(
            "stage keys changed (first differences):\n{}",
            diff.join("\n")
        );
    }
}

// ---- keys react to exactly their stage's inputs ------------------------------------------

fn keys_of(text: &str) -> (Campaign, CampaignKeys) {
    let c = parse(text);
    let k = campaign_keys(&c);
    (c, k)
}

#[test]
fn analysis_settings_change_observe_fit_report_but_no_simulation() {
    let base = minimal();
    let (_, k0) = keys_of(&base);
    let (_, k1) = keys_of(&format!("{base}\n[analysis]\nprofile_bin_d = 0.25\n"));
    for (a, b) in k0.cases.iter().zip(&k1.cases) {
        assert_eq!(a.pack, b.pack);
        assert_eq!(a.shear, b.shear);
        assert_ne!(a.observe, b.observe);
    }
    assert_ne!(k0.fit, k1.fit);
    assert_ne!(k0.report, k1.report);
    // Writing a default explicitly is no change at all.
    let (_, k2) = keys_of(&format!(
        "{base}\n[analysis]\nprofile_bin_d = 0.5\nmu_fl = 0.1\n"
    ));
    assert_eq!(k0, k2);
}

#[test]
fn checkpoint_settings_change_no_key() {
    let base = minimal();
    let (_, k0) = keys_of(&base);
    let (c1, k1) = keys_of(&edit(
        &base,
        "[protocol]\n",
        "[protocol]\ncheckpoint_every_strain = 0.3\ncheckpoint_every_minutes = 1.5\n",
    ));
    assert_eq!(
        c1.cases[0].protocol.checkpoint.every_strain,
        Some(0.3),
        "the edit took"
    );
    assert_eq!(k0, k1);
    let (c2, k2) = keys_of(&edit(
        &base,
        "[protocol]\n",
        "[protocol]\ncheckpoint_every_minutes = 0\n",
    ));
    assert_eq!(c2.cases[0].protocol.checkpoint.every_minutes, None);
    assert_eq!(k0, k2);
}

#[test]
fn fit_settings_change_only_fit_and_report() {
    let base = minimal();
    let (_, k0) = keys_of(&base);
    let (_, k1) = keys_of(&format!("{base}\n[fit]\nverdict_tolerance_sigma = 3.0\n"));
    assert_eq!(k0.cases, k1.cases);
    assert_ne!(k0.fit, k1.fit);
    assert_ne!(k0.report, k1.report);
}

#[test]
fn changing_mu_p_rebuilds_no_packing() {
    let base = minimal();
    let (c0, k0) = keys_of(&base);
    let (c1, k1) = keys_of(&edit(&base, "mu_p = [0.1, 0.4]", "mu_p = [0.2, 0.4]"));
    // All cases share one packing (one σ_n, one replica), before and after.
    assert!(k0
        .cases
        .iter()
        .chain(&k1.cases)
        .all(|k| k.pack == k0.cases[0].pack));
    // The cases with μ_p = 0.1 → 0.2 get new shear keys; those with 0.4 keep theirs.
    for ((a, b), (ca, cb)) in k0
        .cases
        .iter()
        .zip(&k1.cases)
        .zip(c0.cases.iter().zip(&c1.cases))
    {
        if ca.mu_p == cb.mu_p {
            assert_eq!(a.shear, b.shear, "{}", ca.id);
            assert_eq!(a.observe, b.observe, "{}", ca.id);
        } else {
            assert_ne!(a.shear, b.shear, "{}", ca.id);
        }
    }
    // The pack stage's own μ_p is a pack input.
    let (_, k2) = keys_of(&edit(&base, "pack_mu_p = 0.0", "pack_mu_p = 0.1"));
    assert_ne!(k0.cases[0].pack, k2.cases[0].pack);
}

#[test]
fn adding_a_case_leaves_every_other_case_alone() {
    let base = minimal();
    let (c0, k0) = keys_of(&base);
    let (c1, k1) = keys_of(&edit(
        &base,
        "inertial_number = [0.01, 0.1]",
        "inertial_number = [0.01, 0.03, 0.1]",
    ));
    assert_eq!(c1.cases.len(), c0.cases.len() + 2);
    for (case, k) in c0.cases.iter().zip(&k0.cases) {
        let j = c1
            .cases
            .iter()
            .position(|c| c.id == case.id)
            .expect("case kept");
        assert_eq!(k1.cases[j], *k, "{}", case.id);
    }
    assert_ne!(k0.fit, k1.fit, "the aggregate stages rerun");
    // Adding a μ_p, or a replica, is the same story.
    let (c2, k2) = keys_of(&edit(
        &base,
        "mu_p = [0.1, 0.4]",
        "mu_p = [0.1, 0.4, 1.0e-5]",
    ));
    let (c3, k3) = keys_of(&edit(
        &base,
        "sigma_n_pa = 100.0",
        "sigma_n_pa = 100.0\nreplicas = 2",
    ));
    for (c, k) in [(&c2, &k2), (&c3, &k3)] {
        for (case, key) in c0.cases.iter().zip(&k0.cases) {
            let j = c
                .cases
                .iter()
                .position(|x| x.id == case.id)
                .expect("case kept");
            assert_eq!(k.cases[j], *key, "{}", case.id);
        }
    }
}

#[test]
fn threads_paths_and_formatting_never_enter_keys() {
    let base = minimal();
    let (_, k0) = keys_of(&base);
    let threads = edit(&base, "skin_m = 2.5e-4", "skin_m = 2.5e-4\nthreads = 8");
    let (c1, k1) = keys_of(&threads);
    assert_eq!(c1.threads, 8);
    assert_eq!(k0, k1);
    // Same numbers spelled differently, comments, a description, output switches, another
    // file name.
    let respelled = edit(&base, "sigma_n_pa = 100.0", "sigma_n_pa = 1e2 # Pa");
    let respelled = edit(&respelled, "n_mobile = 1000", "n_mobile = 1_000");
    let respelled = edit(
        &respelled,
        "name = \"minimal\"",
        "name = \"minimal\"\ndescription = \"x\"",
    );
    let c2 = parse_campaign(&respelled, Path::new("/elsewhere/other.toml")).unwrap();
    assert_eq!(campaign_keys(&c2), k0);
}

#[test]
fn removed_output_keys_are_refused_with_the_reason() {
    for key in ["keep_snapshots", "keep_contacts"] {
        let text = format!("{}\n[outputs]\n{key} = false\n", minimal());
        let err = parse_campaign(&text, Path::new("m.toml"))
            .expect_err("removed key refused")
            .to_string();
        assert!(
            err.contains(&format!("key `outputs.{key}`"))
                && err.contains("was removed")
                && err.contains("observe stage reads them"),
            "{err}"
        );
    }
}

#[test]
fn every_pack_input_enters_the_pack_key() {
    let base = minimal();
    let (_, k0) = keys_of(&base);
    let edits = [
        ("sigma_n_pa = 100.0", "sigma_n_pa = 200.0"),
        ("sigma_n_pa = 100.0", "sigma_n_pa = 100.0\nbase_seed = 2"),
        ("n_mobile = 1000", "n_mobile = 1001"),
        ("lx_m = 0.03", "lx_m = 0.031"),
        ("d_max_m = 2.5e-3", "d_max_m = 2.4e-3"),
        ("poisson = 0.2", "poisson = 0.25"),
        ("poisson = 0.2", "poisson = 0.2\nalpha = 0.8"),
        ("poisson = 0.2", "poisson = 0.2\nnormal_floor = \"clamped\""),
        ("kappa = 1.0e4", "kappa = 2.0e4"),
        ("dt_fraction = 0.2", "dt_fraction = 0.1"),
        ("skin_m = 2.5e-4", "skin_m = 2.0e-4"),
        ("wall_damping_ratio = 0.5", "wall_damping_ratio = 0.4"),
        (
            "wall_damping_ratio = 0.5",
            "wall_damping_ratio = 0.5\nwall_contact_mass = \"glued_sphere\"",
        ),
        ("pack_ke_tolerance = 1.0e-6", "pack_ke_tolerance = 1.0e-7"),
        ("pack_max_steps = 1000000", "pack_max_steps = 1000001"),
        (
            "pack_max_steps = 1000000",
            "pack_max_steps = 1000000\npack_settle = \"fire\"",
        ),
        (
            "pack_max_steps = 1000000",
            "pack_max_steps = 1000000\npack_approach_overlap = 0.02",
        ),
    ];
    for (old, new) in edits {
        let (_, k) = keys_of(&edit(&base, old, new));
        assert_ne!(k.cases[0].pack, k0.cases[0].pack, "{new}");
        assert_ne!(
            k.cases[0].shear, k0.cases[0].shear,
            "{new} (shear follows its pack)"
        );
    }
    // Protocol keys of the shear stage only.
    for (old, new) in [
        ("strain_sample = 5.0", "strain_sample = 6.0"),
        ("sample_every_strain = 0.01", "sample_every_strain = 0.02"),
        ("snapshots = 20", "snapshots = 21"),
    ] {
        let (_, k) = keys_of(&edit(&base, old, new));
        assert_eq!(k.cases[0].pack, k0.cases[0].pack, "{new}");
        assert_ne!(k.cases[0].shear, k0.cases[0].shear, "{new}");
    }
}

#[test]
fn stage_key_functions_chain_upstream_keys() {
    let c = parse(&minimal());
    let case = &c.cases[0];
    let pack = key::pack_key(case);
    let shear = key::shear_key(case, &pack, None);
    let other = StageKey([7; 32]);
    assert_ne!(key::shear_key(case, &other, None), shear);
    assert_ne!(key::shear_key(case, &pack, Some(&other)), shear);
    let observe = key::observe_key(&c, case, &shear);
    assert_ne!(key::observe_key(&c, case, &other), observe);
    let fit = key::fit_key(&c, &[observe]);
    assert_ne!(key::fit_key(&c, &[observe, observe]), fit);
    assert_ne!(key::fit_key(&c, &[]), fit);
    assert_ne!(key::report_key(&c, &other), key::report_key(&c, &fit));
    // The canonical text is readable and carries no thread count.
    let text = key::pack_inputs(case).as_str().to_owned();
    assert!(
        text.starts_with("stage=s:4:pack\nphysics_revision=u:2\n"),
        "{text}"
    );
    assert!(text.contains("pack.sigma_n_pa=f:1e2\n"), "{text}");
    assert!(!text.contains("thread"), "{text}");
}

// ---- no input makes the loader panic -----------------------------------------------------

#[test]
fn no_edit_of_a_manifest_panics_the_loader() {
    // pairs.toml with α instead of a clamped-floor restitution: solving for α integrates the
    // collision ~40 times, too slow to repeat for every edit (the good fixture covers it).
    let base = edit(
        &read(&tests_dir().join("fixtures/manifests/good/pairs.toml")),
        "restitution = 0.4",
        "alpha = 0.5",
    );
    let junk = [
        "-1",
        "0",
        "nan",
        "-inf",
        "1e308",
        "\"x\"",
        "[]",
        "{}",
        "true",
        "18446744073709551616",
    ];
    let mut refused = 0;
    let lines: Vec<&str> = base.lines().collect();
    for (n, line) in lines.iter().enumerate() {
        let Some((key, _)) = line.split_once(" = ") else {
            continue;
        };
        for value in junk {
            let mut edited = lines.clone();
            let replaced = format!("{key} = {value}");
            edited[n] = &replaced;
            if parse_campaign(&edited.join("\n"), Path::new("fuzz.toml")).is_err() {
                refused += 1;
            }
        }
        let mut dropped = lines.clone();
        dropped.remove(n);
        let _ = parse_campaign(&dropped.join("\n"), Path::new("fuzz.toml"));
    }
    assert!(refused > 300, "only {refused} junk edits refused");
    // Every prefix of the file (cut at character boundaries).
    for (cut, _) in base.char_indices().step_by(7) {
        let _ = parse_campaign(&base[..cut], Path::new("fuzz.toml"));
    }
}

#[test]
fn campaign_names_that_the_tool_writes_itself_are_reserved() {
    let base = minimal();
    let name_line = "name = \"minimal\"";
    for reserved in [
        "cache-v1",
        "CACHE-V1",
        "Cache-v1",
        "cache-v0",
        "cache-v2",
        "cache-v10",
        "cache-vx",
        "README.md",
        "readme.md",
    ] {
        let text = edit(&base, name_line, &format!("name = \"{reserved}\""));
        let err = parse_campaign(&text, Path::new("m.toml"))
            .err()
            .unwrap_or_else(|| panic!("{reserved} accepted"))
            .to_string();
        assert!(
            err.contains("key `campaign.name`") && err.contains("is reserved"),
            "{reserved}: {err}"
        );
    }
    for free in ["cache", "cachev1", "my-cache-v1", "cache_v1", "readme"] {
        parse(&edit(&base, name_line, &format!("name = \"{free}\"")));
    }
}

#[test]
fn wall_contact_mass_defaults_to_the_wall_body() {
    let base = minimal();
    let (_, k0) = keys_of(&base);
    let explicit = edit(
        &base,
        "wall_damping_ratio = 0.5",
        "wall_damping_ratio = 0.5\nwall_contact_mass = \"body\"",
    );
    assert_eq!(keys_of(&explicit).1, k0);
    let unknown = edit(
        &base,
        "wall_damping_ratio = 0.5",
        "wall_damping_ratio = 0.5\nwall_contact_mass = \"sphere\"",
    );
    let err = parse_campaign(&unknown, Path::new("m.toml"))
        .expect_err("unknown variant refused")
        .to_string();
    assert!(err.contains("wall_contact_mass"), "{err}");
}

/// The first line of `text` that starts with `prefix`.
fn line_starting(text: &str, prefix: &str) -> String {
    text.lines()
        .find(|l| l.starts_with(prefix))
        .unwrap_or_else(|| panic!("no line starts with `{prefix}`"))
        .to_owned()
}

#[test]
fn negative_zero_friction_is_the_same_case_as_zero() {
    let base = minimal();
    let line = line_starting(&base, "mu_p = ");
    let (c_pos, k_pos) = keys_of(&edit(&base, &line, "mu_p = [0.0]"));
    let (c_neg, k_neg) = keys_of(&edit(&base, &line, "mu_p = [-0.0]"));
    assert_eq!(c_neg.cases[0].id, c_pos.cases[0].id);
    assert_eq!(k_neg, k_pos);
    let err = parse_campaign(
        &edit(&base, &line, "mu_p = [0.0, -0.0]"),
        Path::new("m.toml"),
    )
    .expect_err("duplicates refused")
    .to_string();
    assert!(
        err.contains("sweep.mu_p[1]") && err.contains("repeats sweep.mu_p[0]"),
        "{err}"
    );
}

#[test]
fn sweeps_are_capped_before_they_are_expanded() {
    let base = minimal();
    let line = line_starting(&base, "mu_p = ");
    let many: Vec<String> = (1..=30_000)
        .map(|k| format!("{}", k as f64 * 1e-4))
        .collect();
    let err = parse_campaign(
        &edit(&base, &line, &format!("mu_p = [{}]", many.join(", "))),
        Path::new("m.toml"),
    )
    .expect_err("too long a list")
    .to_string();
    assert!(
        err.contains("sweep.mu_p.len") && err.contains("[1, 20000]"),
        "{err}"
    );
    let some: Vec<String> = (1..=200).map(|k| format!("{}", k as f64 * 1e-3)).collect();
    let text = edit(&base, &line, &format!("mu_p = [{}]", some.join(", ")));
    let i_line = line_starting(&text, "inertial_number = ");
    let is: Vec<String> = (1..=101).map(|k| format!("{}", k as f64 * 1e-3)).collect();
    let err = parse_campaign(
        &edit(
            &text,
            &i_line,
            &format!("inertial_number = [{}]", is.join(", ")),
        ),
        Path::new("m.toml"),
    )
    .expect_err("too many cases")
    .to_string();
    assert!(err.contains("= 20200 cases, more than 20000"), "{err}");
}

/// minimal with three state points per μ_p, chained.
fn chained() -> String {
    edit(
        &edit(
            &minimal(),
            "inertial_number = [0.01, 0.1]",
            "inertial_number = [0.01, 0.03, 0.1]",
        ),
        "snapshots = 20\n",
        "snapshots = 20\nstart = \"chain\"\nchain_strain_discard = 0.5\n",
    )
}

#[test]
fn a_chain_runs_high_to_low_and_each_case_starts_from_the_previous() {
    use granrheo_pipeline::manifest::CaseStart;
    let c = parse(&chained());
    let id = |i: usize| c.cases[i].id.as_str();
    // Case order is the manifest's (μ_p outer, I inner); the chain goes 0.1 → 0.03 → 0.01.
    for base in [0, 3] {
        assert_eq!(
            c.cases[base + 2].start,
            CaseStart::Packing,
            "{}",
            id(base + 2)
        );
        assert_eq!(
            c.cases[base + 1].start,
            CaseStart::Chain { upstream: base + 2 }
        );
        assert_eq!(c.cases[base].start, CaseStart::Chain { upstream: base + 1 });
        assert_eq!(c.cases[base + 2].protocol.strain_discard, 2.0);
        assert_eq!(c.cases[base + 1].protocol.strain_discard, 0.5);
        assert!(c.cases[base + 2].protocol.final_state && c.cases[base + 1].protocol.final_state);
        assert!(
            !c.cases[base].protocol.final_state,
            "the chain's end keeps no state"
        );
    }
    // The DAG has the edge: the chained shear node depends on its upstream shear node.
    let dag = granrheo_pipeline::stages::campaign_dag(&c);
    let shear_node = |label: &str| {
        dag.nodes
            .iter()
            .position(|n| n.stage == Stage::Shear && n.label == label)
            .unwrap()
    };
    let down = shear_node(id(0));
    assert_eq!(dag.nodes[down].deps.len(), 2);
    assert_eq!(dag.nodes[down].deps[1], shear_node(id(1)));
    // low_to_high reverses it.
    let c2 = parse(&edit(
        &chained(),
        "start = \"chain\"\n",
        "start = \"chain\"\nchain_order = \"low_to_high\"\n",
    ));
    assert_eq!(c2.cases[0].start, CaseStart::Packing);
    assert_eq!(c2.cases[2].start, CaseStart::Chain { upstream: 1 });
}

#[test]
fn a_change_in_the_middle_of_a_chain_reruns_that_case_and_those_below_it() {
    let (c0, k0) = keys_of(&chained());
    // The middle state point (I = 0.03) samples longer: the head (I = 0.1) is untouched, the
    // middle and the end (I = 0.01, started from the middle) change; the other μ_p is untouched.
    let (c1, k1) = keys_of(&edit(
        &chained(),
        "strain_sample = 5.0",
        "strain_sample = [5.0, 6.0, 5.0]",
    ));
    assert_eq!(c0.cases.len(), 6);
    for i in 0..6 {
        assert_eq!(k0.cases[i].pack, k1.cases[i].pack);
    }
    for mu in [0, 3] {
        assert_eq!(
            k0.cases[mu + 2].shear,
            k1.cases[mu + 2].shear,
            "{}",
            c1.cases[mu + 2].id
        );
        assert_ne!(k0.cases[mu + 1].shear, k1.cases[mu + 1].shear);
        assert_ne!(
            k0.cases[mu].shear, k1.cases[mu].shear,
            "downstream of the change"
        );
    }
    // From the packing instead, the same edit changes only the middle case.
    let unchained = |t: &str| t.replace("start = \"chain\"\nchain_strain_discard = 0.5\n", "");
    let (_, u0) = keys_of(&unchained(&chained()));
    let (_, u1) = keys_of(&unchained(&edit(
        &chained(),
        "strain_sample = 5.0",
        "strain_sample = [5.0, 6.0, 5.0]",
    )));
    assert_eq!(u0.cases[0].shear, u1.cases[0].shear);
    assert_ne!(u0.cases[1].shear, u1.cases[1].shear);
}

#[test]
fn adaptive_sampling_and_chaining_change_shear_keys_only_when_asked() {
    let (_, k0) = keys_of(&minimal());
    let (_, k1) = keys_of(&edit(
        &minimal(),
        "snapshots = 20\n",
        "snapshots = 20\nstart = \"packing\"\n",
    ));
    assert_eq!(k0, k1, "the default start written out is no change");
    let (_, k2) = keys_of(&edit(
        &minimal(),
        "snapshots = 20\n",
        "snapshots = 20\ntarget_mu_rel_se = 0.01\n",
    ));
    for (a, b) in k0.cases.iter().zip(&k2.cases) {
        assert_eq!(a.pack, b.pack);
        assert_ne!(a.shear, b.shear);
    }
}

#[test]
fn the_wall_layer_is_a_pack_input_and_its_default_changes_nothing() {
    let (_, k0) = keys_of(&minimal());
    let named = |layer: &str| {
        edit(
            &minimal(),
            "wall_damping_ratio = 0.5\n",
            &format!("wall_damping_ratio = 0.5\nwall_layer = {layer}\n"),
        )
    };
    let (_, k1) = keys_of(&named("\"no_passable_holes\""));
    assert_eq!(k0, k1, "the default layer named is no change");
    let (_, k2) = keys_of(&named(
        "{ hole_fill_fraction = 1.0, sizes = \"distribution\" }",
    ));
    assert_eq!(k0, k2, "the default layer spelt out is no change");
    let (c3, k3) = keys_of(&named("\"dense\""));
    assert_eq!(c3.cases[0].pack.wall.layer.hole_fill_fraction, 0.85);
    for (a, b) in k0.cases.iter().zip(&k3.cases) {
        assert_ne!(a.pack, b.pack);
        assert_ne!(a.shear, b.shear);
    }
    let (c4, k4) = keys_of(&named("{ sizes = \"mean\", rsa_attempts_per_disk = 80.0 }"));
    assert!(c4.cases[0].pack.wall.layer.monodisperse);
    assert_ne!(k4.cases[0].pack, k3.cases[0].pack);
}

#[test]
fn the_settling_and_approach_defaults_named_change_nothing() {
    let (_, k0) = keys_of(&minimal());
    let (c1, k1) = keys_of(&edit(
        &minimal(),
        "pack_max_steps = 1000000",
        "pack_max_steps = 1000000\npack_settle = \"inertial\"\npack_approach_overlap = 0.005",
    ));
    assert_eq!(k0, k1, "the defaults named are no change");
    assert_eq!(
        c1.cases[0].pack.settle,
        granrheo_sim::SettleDynamics::Inertial
    );
    assert_eq!(
        c1.cases[0].pack.approach_overlap_fraction,
        granrheo_sim::pack::APPROACH_OVERLAP_FRACTION
    );
}
