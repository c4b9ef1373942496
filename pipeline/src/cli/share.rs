//! Sharing and scale-out: `export` (a checksum-verified bundle), `import` (verified before
//! anything enters the cache), `verify --recompute` (recomputation proves the bytes) and
//! `slurm` (a job-array script over the pending cases).

use std::fmt::Write as _;
use std::path::Path;

use granrheo_pipeline::cache::bundle::{import_bundle, write_bundle};
use granrheo_pipeline::cache::{CacheStore, EntryMeta};
use granrheo_pipeline::dag::exec::Silent;
use granrheo_pipeline::dag::{execute, plan, Dag, Force, Node, NodeState, Stage};
use granrheo_pipeline::error::{Error, Result};
use granrheo_pipeline::manifest::{load_campaign, Campaign};
use granrheo_pipeline::parquet_io::{read_table, Table};
use granrheo_pipeline::stages::{campaign_dag, CampaignRunner, Job};

use super::commands::out;

/// `granrheo export MANIFEST --results DIR -o FILE [--stages LIST]`.
pub fn export_cmd(manifest: &Path, results: &Path, output: &Path, stages: &[String]) -> Result<()> {
    let campaign = load_campaign(manifest)?;
    let mut wanted: Vec<Stage> = Vec::new();
    for s in stages {
        match Stage::from_name(s) {
            Some(stage) => wanted.push(stage),
            None => {
                return Err(Error::Usage(format!(
                    "--stages {s}: not a stage (pack, shear, observe, fit, report)"
                )))
            }
        }
    }
    if wanted.is_empty() {
        wanted.extend(Stage::ALL);
    }
    let Some(store) = CacheStore::open_existing(results)? else {
        return Err(Error::Input {
            path: results.to_path_buf(),
            message: "no cache here: run the campaign first".into(),
        });
    };
    let dag = campaign_dag(&campaign);
    let states = plan(&dag, Some(&store), &Force::default());
    let missing: Vec<String> = dag
        .nodes
        .iter()
        .zip(&states)
        .filter(|(n, s)| wanted.contains(&n.stage) && matches!(s, NodeState::Dirty(_)))
        .map(|(n, s)| format!("{} {} ({})", n.stage.name(), n.label, state_word(s)))
        .collect();
    if !missing.is_empty() {
        return Err(Error::Input {
            path: results.to_path_buf(),
            message: format!(
                "{} node(s) of campaign `{}` are not cached (first: {}); run `granrheo run {}` first",
                missing.len(),
                campaign.name,
                missing[0],
                manifest.display()
            ),
        });
    }
    let entries: Vec<(String, String)> = dag
        .nodes
        .iter()
        .filter(|n| wanted.contains(&n.stage))
        .map(|n| (n.stage.name().to_string(), n.key.clone()))
        .collect();
    let names: Vec<String> = wanted.iter().map(|s| s.name().to_string()).collect();
    let summary = write_bundle(&store, &campaign.name, &names, &entries, output)?;
    out(format!(
        "bundle {}: {} entries ({}), {} files, {} bytes; every file's blake3 recorded",
        output.display(),
        summary.entries,
        names.join(", "),
        summary.files,
        summary.bytes
    ));
    Ok(())
}

fn state_word(s: &NodeState) -> String {
    match s {
        NodeState::Cached => "cached".into(),
        NodeState::Dirty(r) => r.to_string(),
    }
}

/// `granrheo import FILE --results DIR`.
pub fn import_cmd(bundle: &Path, results: &Path) -> Result<()> {
    // Not a bundle at all: refused before a cache is made for it.
    granrheo_pipeline::cache::bundle::check_magic(bundle)?;
    let store = CacheStore::open(results)?;
    let summary = import_bundle(bundle, &store)?;
    out(format!(
        "imported {}: campaign {}, {} entries added, {} already present with the same bytes; every checksum and key verified",
        bundle.display(),
        summary.campaign,
        summary.added,
        summary.already_present
    ));
    Ok(())
}

/// The task list for `pending` case ids: each chained case replaced by the last case of its
/// chain, duplicates dropped, order kept.
fn chain_tasks(campaign: &Campaign, pending: &[&str]) -> Vec<String> {
    let mut next = vec![None; campaign.cases.len()];
    for (i, c) in campaign.cases.iter().enumerate() {
        if let granrheo_pipeline::manifest::CaseStart::Chain { upstream } = c.start {
            next[upstream] = Some(i);
        }
    }
    let mut out: Vec<String> = Vec::new();
    for id in pending {
        let Some(mut at) = campaign.cases.iter().position(|c| c.id == *id) else {
            continue;
        };
        while let Some(n) = next[at] {
            at = n;
        }
        let last = campaign.cases[at].id.clone();
        if !out.contains(&last) {
            out.push(last);
        }
    }
    out
}

/// Default array throttle.
pub const DEFAULT_MAX_PARALLEL: usize = 8;

/// `granrheo slurm MANIFEST --results SHARED -o job.sh`: one array task per case whose shear
/// or observe node is not cached yet, each `granrheo run MANIFEST --case ID`, and an
/// aggregation job that depends on the array (`afterok`) and runs the whole campaign (fit,
/// figures, report; every case is cached by then). Tasks are idempotent: a task whose nodes
/// are cached and verify computes nothing.
pub fn slurm_cmd(
    manifest: &Path,
    results: &Path,
    output: &Path,
    threads: Option<usize>,
    max_parallel: Option<usize>,
) -> Result<()> {
    let campaign = load_campaign(manifest)?;
    let dag = campaign_dag(&campaign);
    let store = CacheStore::open_existing(results)?;
    let states = plan(&dag, store.as_ref(), &Force::default());
    let mut pending: Vec<&str> = Vec::new();
    for (node, state) in dag.nodes.iter().zip(&states) {
        if let (Job::Shear { case } | Job::Observe { case }, NodeState::Dirty(_)) =
            (node.job, state)
        {
            let id = campaign.cases[case].id.as_str();
            if !pending.contains(&id) {
                pending.push(id);
            }
        }
    }
    // With every case cached the array covers them all: each task then verifies its case's
    // entries and computes nothing, and the aggregation still runs after it.
    let all_cached = pending.is_empty();
    if all_cached {
        pending = campaign.cases.iter().map(|c| c.id.as_str()).collect();
    }
    // A chain is one task: its last case (`--case LAST` runs the whole chain, in order), so
    // that no two tasks compute the same chained case.
    let pending = chain_tasks(&campaign, &pending);
    let pending: Vec<&str> = pending.iter().map(String::as_str).collect();
    let threads = threads.unwrap_or(campaign.threads).max(1);
    let throttle = max_parallel.unwrap_or(DEFAULT_MAX_PARALLEL);
    let exe = std::env::current_exe()
        .ok()
        .and_then(|p| p.canonicalize().ok())
        .map_or_else(|| "granrheo".to_string(), |p| p.display().to_string());
    let abs = |p: &Path| {
        p.canonicalize()
            .unwrap_or_else(|_| std::env::current_dir().unwrap_or_default().join(p))
            .display()
            .to_string()
    };
    let manifest_abs = abs(manifest);
    let results_abs = abs(results);
    let name = &campaign.name;
    let mut s = String::new();
    let _ = writeln!(s, "#!/usr/bin/env bash");
    let _ = writeln!(
        s,
        "# Written by `granrheo slurm` for campaign `{name}`: {} {} case(s) of {}.",
        pending.len(),
        if all_cached {
            "(all cached)"
        } else {
            "pending"
        },
        campaign.cases.len()
    );
    let _ = writeln!(
        s,
        "# Submit with `bash {}` (it calls sbatch twice: the array, then the aggregation).",
        output.display()
    );
    let _ = writeln!(
        s,
        "# Every task shares the results directory; per-key locks keep two tasks from computing"
    );
    let _ = writeln!(
        s,
        "# one packing twice, and a task whose nodes are cached computes nothing."
    );
    let _ = writeln!(s, "set -euo pipefail");
    let _ = writeln!(s, "GRANRHEO={}", shell_quote(&exe));
    let _ = writeln!(s, "MANIFEST={}", shell_quote(&manifest_abs));
    let _ = writeln!(s, "RESULTS={}", shell_quote(&results_abs));
    let _ = writeln!(s, "mkdir -p \"$RESULTS/slurm-logs\"");
    let _ = writeln!(s, "CASES=(");
    for id in &pending {
        let _ = writeln!(s, "  {}", shell_quote(id));
    }
    let _ = writeln!(s, ")");
    let last = pending.len() - 1;
    let _ = writeln!(s, "ARRAY=$(sbatch --parsable --job-name={name}-cases \\");
    let _ = writeln!(
        s,
        "  --array=0-{last}%{throttle} --cpus-per-task={threads} \\"
    );
    let _ = writeln!(s, "  --output=\"$RESULTS/slurm-logs/case-%A_%a.out\" \\");
    let _ = writeln!(
        s,
        "  --export=ALL,GRANRHEO=\"$GRANRHEO\",MANIFEST=\"$MANIFEST\",RESULTS=\"$RESULTS\",CASE_LIST=\"${{CASES[*]}}\" \\"
    );
    // The wrapped script runs under /bin/sh (dash on Debian): no bash arrays. Case ids hold no
    // spaces or glob characters, so the list splits into positional parameters safely.
    let _ = writeln!(s, "  --wrap 'set -e; set -- $CASE_LIST; shift \"$SLURM_ARRAY_TASK_ID\"; \"$GRANRHEO\" run \"$MANIFEST\" --results \"$RESULTS\" --case \"$1\" --threads {threads} -j 1 --quiet')");
    let _ = writeln!(
        s,
        "REPORT=$(sbatch --parsable --job-name={name}-report --dependency=afterok:\"$ARRAY\" --cpus-per-task={threads} \\"
    );
    let _ = writeln!(s, "  --output=\"$RESULTS/slurm-logs/report-%j.out\" \\");
    let _ = writeln!(
        s,
        "  --wrap \"$GRANRHEO run $MANIFEST --results $RESULTS --threads {threads} -j 1 --quiet\")"
    );
    let _ = writeln!(
        s,
        "echo \"submitted array $ARRAY ({} tasks) and its aggregation job $REPORT\"",
        pending.len()
    );
    write_script(output, &s)?;
    out(format!(
        "wrote {}: --array=0-{last}%{throttle} over {} {} case(s), --cpus-per-task={threads}, then an afterok aggregation job",
        output.display(),
        pending.len(),
        if all_cached { "(all cached, so each task only verifies)" } else { "pending" }
    ));
    Ok(())
}

/// Single-quoted for bash.
fn shell_quote(s: &str) -> String {
    format!("'{}'", s.replace('\'', "'\\''"))
}

fn write_script(path: &Path, text: &str) -> Result<()> {
    granrheo_pipeline::cache::store::write_atomic(path, text.as_bytes())?;
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        let _ = std::fs::set_permissions(path, std::fs::Permissions::from_mode(0o755));
    }
    Ok(())
}

/// The cases `verify --recompute N --seed S` checks: the N whose blake3(seed, case id) sort
/// first — a choice anyone can repeat from the manifest and the seed.
pub fn recompute_choice(campaign: &Campaign, n: usize, seed: u64) -> Vec<usize> {
    let mut order: Vec<(String, usize)> = campaign
        .cases
        .iter()
        .enumerate()
        .map(|(i, c)| {
            let mut h = blake3::Hasher::new();
            h.update(&seed.to_le_bytes());
            h.update(c.id.as_bytes());
            (h.finalize().to_hex().to_string(), i)
        })
        .collect();
    order.sort();
    let mut chosen: Vec<usize> = order.into_iter().take(n).map(|(_, i)| i).collect();
    chosen.sort_unstable();
    chosen
}

/// The first column (in file order) whose values differ between two tables, comparing floats
/// bit for bit (a null reads back as NaN on both sides).
fn first_differing_column(a: &Table, b: &Table) -> Option<String> {
    use granrheo_pipeline::parquet_io::ColumnValues;
    if a.n_rows() != b.n_rows() {
        return Some(format!("(row count {} vs {})", a.n_rows(), b.n_rows()));
    }
    for col in &a.columns {
        let same = match (&col.values, b.column(&col.name)) {
            (ColumnValues::F64(x), Some(ColumnValues::F64(y))) => {
                x.len() == y.len() && x.iter().zip(y).all(|(p, q)| p.to_bits() == q.to_bits())
            }
            (x, Some(y)) => x == y,
            (_, None) => false,
        };
        if !same {
            return Some(format!("column `{}`", col.name));
        }
    }
    if a.metadata != b.metadata {
        return Some("(file metadata)".to_string());
    }
    None
}

/// `granrheo verify MANIFEST --recompute N [--seed S]`: recomputes the shear and observe nodes
/// of N chosen cases from their cached packings in a scratch cache and confirms that every
/// artifact is byte-identical to the cached one. A mismatch names the case, the entry, the
/// first differing file and its first differing column; the exit code is then 1.
pub fn verify_recompute(manifest: &Path, results: &Path, n: usize, seed: u64) -> Result<()> {
    let campaign = load_campaign(manifest)?;
    let Some(store) = CacheStore::open_existing(results)? else {
        return Err(Error::Input {
            path: results.to_path_buf(),
            message: "no cache here: nothing to recompute".into(),
        });
    };
    let dag = campaign_dag(&campaign);
    let states = plan(&dag, Some(&store), &Force::default());
    let scratch_root = store
        .root()
        .join(granrheo_pipeline::cache::store::TMP_DIR)
        .join(format!("recompute-{}", std::process::id()));
    let _cleanup = RemoveDir(scratch_root.clone());
    let chosen = recompute_choice(&campaign, n, seed);
    let mut mismatches = Vec::new();
    for &case in &chosen {
        let id = &campaign.cases[case].id;
        let keep: Vec<bool> = dag
            .nodes
            .iter()
            .map(|node| matches!(node.job, Job::Shear { case: c } | Job::Observe { case: c } if c == case))
            .collect();
        let sub = dag.subset(&keep);
        for node in &sub.nodes {
            let i = dag
                .find(node.stage, &node.key)
                .expect("subset nodes come from the DAG");
            if states[i] != NodeState::Cached {
                return Err(Error::Input {
                    path: results.to_path_buf(),
                    message: format!(
                        "case {id}: its {} node is not cached ({}); run the campaign first",
                        node.stage.name(),
                        state_word(&states[i])
                    ),
                });
            }
        }
        // A scratch cache that holds only the case's packing: the shear and observe nodes are
        // then computed afresh from it.
        let scratch_results = scratch_root.join(id);
        let scratch = CacheStore::open(&scratch_results)?;
        for node in sub.nodes.iter().filter(|n| n.stage == Stage::Pack) {
            let from = store.entry_dir(node.stage.name(), &node.key);
            let to = scratch.entry_dir(node.stage.name(), &node.key);
            copy_dir(&from, &to)?;
        }
        let runner = CampaignRunner::new(&campaign, campaign.threads);
        let forced = vec![false; sub.nodes.len()];
        let report = execute(&sub, &scratch, &forced, 1, &runner, &Silent);
        report.ok()?;
        for node in sub.nodes.iter().filter(|n| n.stage != Stage::Pack) {
            let a = store.entry_dir(node.stage.name(), &node.key);
            let b = scratch.entry_dir(node.stage.name(), &node.key);
            let meta_a = EntryMeta::read(&a.join("meta.toml"))?;
            let meta_b = EntryMeta::read(&b.join("meta.toml"))?;
            let differing = meta_a
                .files
                .iter()
                .find(|(name, d)| meta_b.files.get(*name) != Some(d))
                .map(|(name, _)| name.clone());
            if let Some(file) = differing {
                let column = if file.ends_with(".parquet") {
                    match (read_table(&a.join(&file)), read_table(&b.join(&file))) {
                        (Ok(x), Ok(y)) => {
                            first_differing_column(&x, &y).unwrap_or_else(|| "(bytes only)".into())
                        }
                        _ => "(unreadable)".into(),
                    }
                } else {
                    "(bytes)".into()
                };
                mismatches.push(format!(
                    "case {id}: {} entry {} differs on recomputation: first in {file}, {column}",
                    node.stage.name(),
                    a.display()
                ));
            }
        }
        out(format!(
            "recomputed case {id}: shear and observe artifacts {}",
            if mismatches.is_empty() {
                "byte-identical to the cache"
            } else {
                "checked"
            }
        ));
    }
    if mismatches.is_empty() {
        out(format!(
            "reproducible: {} case(s) recomputed (seed {seed}), every artifact byte-identical",
            chosen.len()
        ));
        Ok(())
    } else {
        Err(Error::VerifyFailed {
            problems: mismatches,
        })
    }
}

fn copy_dir(from: &Path, to: &Path) -> Result<()> {
    std::fs::create_dir_all(to).map_err(|e| Error::io(to, "create", e))?;
    let read = std::fs::read_dir(from).map_err(|e| Error::io(from, "list", e))?;
    for item in read {
        let item = item.map_err(|e| Error::io(from, "list", e))?;
        let target = to.join(item.file_name());
        std::fs::copy(item.path(), &target).map_err(|e| Error::io(&target, "copy", e))?;
    }
    Ok(())
}

/// Removes the scratch directory however `verify --recompute` ends.
struct RemoveDir(std::path::PathBuf);
impl Drop for RemoveDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// `granrheo lammps export MANIFEST CASE_ID --results DIR -o OUT`: the case's starting state
/// (its packing, computed into the cache first if missing) as `OUT/data.lammps`, the deck
/// `OUT/in.granrheo` and `OUT/README.md`.
pub fn lammps_export(manifest: &Path, case_id: &str, results: &Path, output: &Path) -> Result<()> {
    use granrheo_pipeline::lammps::{data_file, deck, deck_parameters, readme};
    let campaign = load_campaign(manifest)?;
    let index = case_index(&campaign, case_id, manifest, "lammps export")?;
    let case = &campaign.cases[index];
    let dag = campaign_dag(&campaign);
    let store = CacheStore::open(results)?;
    let start = case_start(&campaign, &dag, &store, index, manifest, results)?;
    let packing = &start.packing;
    let params = deck_parameters(case, packing).map_err(|message| Error::Input {
        path: manifest.to_path_buf(),
        message: format!("case {case_id}: {message}"),
    })?;
    let spec = case.shear_spec(packing);
    std::fs::create_dir_all(output).map_err(|e| Error::io(output, "create", e))?;
    let write = |name: &str, text: &str| {
        granrheo_pipeline::cache::store::write_atomic(&output.join(name), text.as_bytes())
    };
    let label = format!("case {case_id}");
    write(
        "data.lammps",
        &data_file(&label, packing, &spec, start.wall_speed_m_s),
    )?;
    write("in.granrheo", &deck(&label, &params))?;
    let mut notes = readme(&label, &params);
    if let granrheo_pipeline::manifest::CaseStart::Chain { upstream } = case.start {
        notes.push_str(&format!(
            "\n## Chained start\n\nThis case starts from case {}'s final state (positions, velocities with the\nprofile swapped for this case's U_w, wall positions). granrheo carries its {}\ntangential springs into the run; LAMMPS starts them at zero: expect a short transient\ndifference (the springs rebuild within a fraction of a strain).\n",
            campaign.cases[upstream].id,
            start.springs.len()
        ));
    }
    write("README.md", &notes)?;
    out(format!(
        "wrote {}/{{data.lammps, in.granrheo, README.md}}: {} spheres, {} steps of {:e} s (lmp -in in.granrheo -var nsteps N)",
        output.display(),
        packing.spheres.len(),
        params.steps,
        params.dt_s
    ));
    Ok(())
}

/// The shear node of case `index`.
fn shear_node_of(dag: &Dag<Job>, index: usize) -> &Node<Job> {
    dag.nodes
        .iter()
        .find(|n| matches!(n.job, Job::Shear { case } if case == index))
        .expect("every case has a shear node")
}

/// Where case `index`'s shear run starts: its packing (computed into the cache now if it is
/// missing, the pack node alone, exactly as `run` would), or for a chained case its upstream
/// case's final state, which must be in the cache.
fn case_start(
    campaign: &Campaign,
    dag: &Dag<Job>,
    store: &CacheStore,
    index: usize,
    manifest: &Path,
    results: &Path,
) -> Result<granrheo_sim::ShearStart> {
    let case = &campaign.cases[index];
    let shear_node = |c: usize| shear_node_of(dag, c);
    if let granrheo_pipeline::manifest::CaseStart::Chain { upstream } = case.start {
        let up_id = &campaign.cases[upstream].id;
        return match store.lookup("shear", &shear_node(upstream).key) {
            granrheo_pipeline::cache::Lookup::Hit(entry) => {
                Ok(granrheo_pipeline::stages::shear::start_from_entry(&entry)?)
            }
            _ => Err(Error::Input {
                path: manifest.to_path_buf(),
                message: format!(
                    "case {} starts from case {up_id}'s final state, which is not in {}: run `granrheo run {} --results {} --case {up_id}` first",
                    case.id,
                    results.display(),
                    manifest.display(),
                    results.display()
                ),
            }),
        };
    }
    let pack = &dag.nodes[shear_node(index).deps[0]];
    let pack_index = dag
        .find(Stage::Pack, &pack.key)
        .expect("the pack node is in the DAG");
    let mut keep = vec![false; dag.nodes.len()];
    keep[pack_index] = true;
    let sub = dag.subset(&keep);
    let runner = CampaignRunner::new(campaign, campaign.threads);
    execute(&sub, store, &[false], 1, &runner, &Silent).ok()?;
    let packing_path = store.entry_dir("pack", &pack.key);
    granrheo_pipeline::cache::store::verify_entry(&packing_path, Some(("pack", &pack.key)))?;
    let table = read_table(&packing_path.join(granrheo_pipeline::stages::pack::PACKING_FILE))?;
    Ok(granrheo_sim::ShearStart::from_packing(
        granrheo_pipeline::stages::pack::packing_from_table(&table)?,
    ))
}

/// `granrheo lammps import MANIFEST CASE_ID --results DIR -o LXDIR`: the LAMMPS run in LXDIR
/// (its `samples.txt`) and our cached run of the same case read by one estimator — our observe
/// stage's wall part, with both series' z forces from the bottom wall — side by side, printed
/// and written to LXDIR/crosscheck.toml.
pub fn lammps_import(manifest: &Path, case_id: &str, results: &Path, dir: &Path) -> Result<()> {
    use granrheo_pipeline::lammps::{
        comparable_series, dump_frames, samples_series, DumpGeometry, SAMPLES_FILE, SNAPSHOTS_DUMP,
    };
    use granrheo_pipeline::stages::shear::{snapshot_frames, FrameParts};
    let campaign = load_campaign(manifest)?;
    let index = case_index(&campaign, case_id, manifest, "lammps import")?;
    let case = &campaign.cases[index];
    let dag = campaign_dag(&campaign);
    let store = CacheStore::open(results)?;
    let start = case_start(&campaign, &dag, &store, index, manifest, results)?;
    let spec = case.shear_spec(&start.packing);
    let samples_path = dir.join(SAMPLES_FILE);
    let text =
        std::fs::read_to_string(&samples_path).map_err(|e| Error::io(&samples_path, "read", e))?;
    let lammps = samples_series(&text, spec.wall_speed_m_s).map_err(|message| Error::Input {
        path: samples_path.clone(),
        message,
    })?;
    // The snapshots too when the deck dumped them: φ_s and Θ from both codes' particles.
    let dump_path = dir.join(SNAPSHOTS_DUMP);
    let with_frames = dump_path.is_file();
    let parts = FrameParts {
        spheres: true,
        contacts: false,
    };
    let shear = shear_node_of(&dag, index);
    let (ours, our_frames) = match store.lookup("shear", &shear.key) {
        granrheo_pipeline::cache::Lookup::Hit(entry) => {
            let t = entry.read_table(granrheo_pipeline::stages::shear::TIMESERIES_FILE)?;
            let frames = if with_frames {
                snapshot_frames(&entry, parts)?
            } else {
                Vec::new()
            };
            (
                comparable_series(granrheo_pipeline::stages::shear::wall_series(&t)?),
                frames,
            )
        }
        _ => {
            return Err(Error::Input {
                path: manifest.to_path_buf(),
                message: format!(
                    "case {case_id} has not run in {}: run `granrheo run {} --results {} --case {case_id}` first",
                    results.display(),
                    manifest.display(),
                    results.display()
                ),
            })
        }
    };
    let lammps_frames = if with_frames {
        let text =
            std::fs::read_to_string(&dump_path).map_err(|e| Error::io(&dump_path, "read", e))?;
        let dt_s = granrheo_sim::shear_system(&start.packing, &spec)
            .map_err(|e| Error::Input {
                path: manifest.to_path_buf(),
                message: format!("case {case_id}: {e}"),
            })?
            .0
            .dt_s();
        let geometry = DumpGeometry::of(&start.packing, spec.wall_speed_m_s, dt_s);
        dump_frames(&text, &geometry).map_err(|message| Error::Input {
            path: dump_path.clone(),
            message,
        })?
    } else {
        Vec::new()
    };
    let mut settings = granrheo_pipeline::stages::observe::observe_settings(&campaign, case);
    settings.wanted = granrheo_analysis::Wanted {
        solid_fraction: with_frames,
        temperature: with_frames,
        ..granrheo_analysis::Wanted::WALLS_ONLY
    };
    let meta = granrheo_pipeline::stages::observe::case_meta(
        case,
        spec.wall_speed_m_s,
        start.packing.lx_m,
        start.packing.ly_m,
    );
    let observe = |s: &granrheo_analysis::WallSeries,
                   frames: &[granrheo_analysis::records::SnapshotFrame],
                   who: &str| {
        granrheo_analysis::observe_case(s, frames, &meta, &settings).map_err(|e| Error::Input {
            path: if who == "LAMMPS" {
                samples_path.clone()
            } else {
                results.to_path_buf()
            },
            message: if who == "LAMMPS" {
                format!(
                    "LAMMPS's run of case {case_id} ({} and {}): {e}",
                    samples_path.display(),
                    dump_path.display()
                )
            } else {
                format!("{who}'s series of case {case_id}: {e}")
            },
        })
    };
    let (l, g) = (
        observe(&lammps, &lammps_frames, "LAMMPS")?,
        observe(&ours, &our_frames, "granrheo")?,
    );
    let mean_h = |s: &granrheo_analysis::WallSeries, from: usize| {
        let h = &s.height_m[from..];
        h.iter().sum::<f64>() / h.len() as f64
    };
    let mut rows = vec![
        ("mu_eff", l.row.mu_eff, g.row.mu_eff),
        ("sigma_n_pa", l.row.sigma_n_pa, g.row.sigma_n_pa),
        ("tau_pa", l.row.tau_pa, g.row.tau_pa),
        (
            "inertial_number",
            l.row.inertial_number,
            g.row.inertial_number,
        ),
    ];
    if with_frames {
        rows.extend([
            ("phi_s", l.row.phi_s, g.row.phi_s),
            ("phi_gap", l.row.phi_gap, g.row.phi_gap),
            ("theta", l.row.theta, g.row.theta),
        ]);
    }
    let mut toml = format!(
        "# granrheo lammps import: case {case_id}, LAMMPS ({}) and granrheo ({}) read by one\n# estimator (the observe stage's wall part, z forces from the bottom wall in both).\n",
        samples_path.display(),
        results.display()
    );
    out(format!(
        "case {case_id}: LAMMPS against granrheo, one estimator"
    ));
    out("| quantity | LAMMPS | granrheo | LAMMPS − granrheo | in σ |");
    out("|---|---|---|---|---|");
    for (name, a, b) in rows {
        let d = a.mean - b.mean;
        let sigma = (a.se * a.se + b.se * b.se).sqrt();
        out(format!(
            "| {name} | {:.5} ± {:.5} | {:.5} ± {:.5} | {d:+.5} | {:+.2} |",
            a.mean,
            a.se,
            b.mean,
            b.se,
            d / sigma
        ));
        toml.push_str(&format!(
            "\n[{name}]\nlammps = {:?}\nlammps_se = {:?}\ngranrheo = {:?}\ngranrheo_se = {:?}\n",
            a.mean, a.se, b.mean, b.se
        ));
    }
    let (hl, hg) = (
        mean_h(&lammps, l.steady.onset_index),
        mean_h(&ours, g.steady.onset_index),
    );
    out(format!(
        "| height_m (steady mean) | {hl:.6} | {hg:.6} | {:+.6} | |",
        hl - hg
    ));
    out(format!(
        "onset strain {:.2} (LAMMPS) / {:.2} (granrheo); trusted {} / {}",
        l.steady.onset_strain, g.steady.onset_strain, l.row.trusted, g.row.trusted
    ));
    toml.push_str(&format!(
        "\n[height_m]\nlammps = {hl:?}\ngranrheo = {hg:?}\n\n[onset_strain]\nlammps = {:?}\ngranrheo = {:?}\n",
        l.steady.onset_strain, g.steady.onset_strain
    ));
    granrheo_pipeline::cache::store::write_atomic(&dir.join("crosscheck.toml"), toml.as_bytes())?;
    out(format!("wrote {}", dir.join("crosscheck.toml").display()));
    Ok(())
}

/// The index of case `case_id` in `campaign`, or a usage error naming the command.
fn case_index(campaign: &Campaign, case_id: &str, manifest: &Path, what: &str) -> Result<usize> {
    campaign
        .cases
        .iter()
        .position(|c| c.id == case_id)
        .ok_or_else(|| {
            Error::Usage(format!(
                "{what}: `{case_id}` is not a case of campaign `{}` (`granrheo plan {}` lists them)",
                campaign.name,
                manifest.display()
            ))
        })
}

/// `granrheo snapshot export MANIFEST CASE_ID --results DIR -o OUT`: every recorded snapshot
/// of the case's shear run as `OUT/<case>_<k>.xyz` and `OUT/<case>_<k>.vtk`.
pub fn snapshot_export(
    manifest: &Path,
    case_id: &str,
    results: &Path,
    output: &Path,
) -> Result<()> {
    use granrheo_pipeline::snapshot_export::{extended_xyz, vtk_polydata};
    use granrheo_pipeline::stages::shear::{snapshot_frames, FrameParts};
    let campaign = load_campaign(manifest)?;
    let index = case_index(&campaign, case_id, manifest, "snapshot export")?;
    let dag = campaign_dag(&campaign);
    let shear = dag
        .nodes
        .iter()
        .find(|n| n.job == Job::Shear { case: index })
        .expect("every case has a shear node");
    let not_cached = || {
        Error::Input {
        path: results.to_path_buf(),
        message: format!(
            "case {case_id} has no cached shear run here; compute it with `granrheo run {} --results {} --case {case_id}`",
            manifest.display(),
            results.display()
        ),
    }
    };
    let store = CacheStore::open_existing(results)?.ok_or_else(not_cached)?;
    let entry = match store.lookup("shear", &shear.key) {
        granrheo_pipeline::cache::Lookup::Hit(e) => e,
        granrheo_pipeline::cache::Lookup::Missing => return Err(not_cached()),
        granrheo_pipeline::cache::Lookup::Invalid(e) => return Err(e),
    };
    let frames = snapshot_frames(
        &entry,
        FrameParts {
            spheres: true,
            contacts: true,
        },
    )?;
    if frames.is_empty() {
        return Err(Error::Input {
            path: manifest.to_path_buf(),
            message: format!("case {case_id} recorded no snapshots (protocol.snapshots)"),
        });
    }
    let steps = entry
        .read_table(granrheo_pipeline::stages::shear::FRAMES_FILE)?
        .u64s("step")?
        .to_vec();
    std::fs::create_dir_all(output).map_err(|e| Error::io(output, "create", e))?;
    for (k, frame) in frames.iter().enumerate() {
        let step = steps.get(k).copied().unwrap_or(0);
        let stem = format!("{case_id}_{k:04}");
        granrheo_pipeline::cache::store::write_atomic(
            &output.join(format!("{stem}.xyz")),
            extended_xyz(frame, step).as_bytes(),
        )?;
        granrheo_pipeline::cache::store::write_atomic(
            &output.join(format!("{stem}.vtk")),
            vtk_polydata(frame, step).as_bytes(),
        )?;
    }
    out(format!(
        "wrote {} snapshot(s) of case {case_id} to {}: {case_id}_NNNN.xyz (OVITO) and .vtk (ParaView), {} spheres each",
        frames.len(),
        output.display(),
        frames[0].spheres.tag.len()
    ));
    Ok(())
}
