//! Sharing and scale-out: `export` (a checksum-verified bundle), `import` (verified before
//! anything enters the cache) and `slurm` (a job-array script over the pending cases).

use std::fmt::Write as _;
use std::path::Path;

use granrheo_pipeline::cache::bundle::{import_bundle, write_bundle};
use granrheo_pipeline::cache::CacheStore;
use granrheo_pipeline::dag::{plan, Force, NodeState, Stage};
use granrheo_pipeline::error::{Error, Result};
use granrheo_pipeline::manifest::load_campaign;
use granrheo_pipeline::stages::{campaign_dag, Job};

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
    let _ = writeln!(s, "  --wrap 'set -e; CASES=($CASE_LIST); \"$GRANRHEO\" run \"$MANIFEST\" --results \"$RESULTS\" --case \"${{CASES[$SLURM_ARRAY_TASK_ID]}}\" --threads {threads} -j 1 --quiet')");
    let _ = writeln!(
        s,
        "sbatch --parsable --job-name={name}-report --dependency=afterok:\"$ARRAY\" --cpus-per-task={threads} \\"
    );
    let _ = writeln!(s, "  --output=\"$RESULTS/slurm-logs/report-%j.out\" \\");
    let _ = writeln!(
        s,
        "  --wrap \"$GRANRHEO run $MANIFEST --results $RESULTS --threads {threads} -j 1 --quiet\""
    );
    let _ = writeln!(
        s,
        "echo \"submitted array $ARRAY ({} tasks) and its aggregation job\"",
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
