//! The `granrheo` commands, each a thin layer over the library: load the manifest, build the
//! DAG, consult or fill the cache, print what happened.

use std::io::Write;
use std::path::Path;
use std::time::Instant;

use granrheo_pipeline::cache::checkpoint::CheckpointDir;
use granrheo_pipeline::cache::verify::{gc, verify_all};
use granrheo_pipeline::cache::{CacheStore, Entry};
use granrheo_pipeline::dag::Dag;
use granrheo_pipeline::dag::{execute, plan, DirtyReason, Force, Node, NodeState, Stage};
use granrheo_pipeline::error::{short_key, Error, Result};
use granrheo_pipeline::manifest::{load_campaign, Campaign};
use granrheo_pipeline::progress::{Progress, NON_ENGINE_WEIGHT};
use granrheo_pipeline::stages::{campaign_dag, report, CampaignRunner, Job};
use granrheo_pipeline::work::{
    calibrate, estimated_wall_s, human_duration, node_work, sci, speed_from_cache,
    total_particle_steps, Work,
};

use super::args::{RunArgs, Selection};

/// Writes a line to stdout; a closed pipe (`granrheo plan … | head`) ends the process quietly.
pub fn out(text: impl AsRef<str>) {
    let mut stdout = std::io::stdout().lock();
    if let Err(e) = writeln!(stdout, "{}", text.as_ref()) {
        if e.kind() == std::io::ErrorKind::BrokenPipe {
            std::process::exit(0);
        }
    }
}

fn resolve_force(campaign: &Campaign, values: &[String]) -> Result<Force> {
    let mut force = Force::default();
    for v in values {
        if v == "all" {
            force.stages.extend(Stage::ALL);
        } else if let Some(stage) = Stage::from_name(v) {
            force.stages.push(stage);
        } else if campaign.case(v).is_some() {
            force.labels.push(v.clone());
        } else {
            let ids: Vec<&str> = campaign
                .cases
                .iter()
                .map(|c| c.id.as_str())
                .take(6)
                .collect();
            return Err(Error::Usage(format!(
                "--force {v}: neither a stage (pack, shear, observe, fit, report, all) nor a case of campaign `{}` (cases: {}{})",
                campaign.name,
                ids.join(", "),
                if campaign.cases.len() > ids.len() { ", …" } else { "" }
            )));
        }
    }
    Ok(force)
}

fn reason_kind(r: &DirtyReason) -> &'static str {
    match r {
        DirtyReason::New => "new",
        DirtyReason::InputChanged { .. }
        | DirtyReason::UpstreamChanged { .. }
        | DirtyReason::KeyChanged => "input changed",
        DirtyReason::RevisionBumped { .. } => "revision bumped",
        DirtyReason::ArtifactMissing => "artifact missing",
        DirtyReason::ChecksumMismatch { .. } => "checksum mismatch",
        DirtyReason::EntryInvalid { .. } => "invalid entry",
        DirtyReason::Forced => "forced",
    }
}

fn count_summary(states: &[NodeState]) -> String {
    let cached = states.iter().filter(|s| !s.is_dirty()).count();
    let mut kinds: std::collections::BTreeMap<&str, usize> = std::collections::BTreeMap::new();
    for s in states {
        if let NodeState::Dirty(r) = s {
            *kinds.entry(reason_kind(r)).or_default() += 1;
        }
    }
    let dirty: usize = kinds.values().sum();
    let detail: Vec<String> = kinds.iter().map(|(k, n)| format!("{n} {k}")).collect();
    if dirty == 0 {
        format!("{} nodes, all cached", states.len())
    } else {
        format!(
            "{} nodes: {cached} cached, {dirty} to run ({})",
            states.len(),
            detail.join(", ")
        )
    }
}

/// The work of a plan: per node, the total and what is left to run.
struct PlanWork {
    per_node: Vec<Option<Work>>,
    total: u64,
    to_run: u64,
}

fn plan_work(campaign: &Campaign, dag: &Dag<Job>, states: &[NodeState]) -> PlanWork {
    let per_node = node_work(campaign, dag);
    let total = total_particle_steps(&per_node, |_| true);
    let to_run = total_particle_steps(&per_node, |i| states[i].is_dirty());
    PlanWork {
        per_node,
        total,
        to_run,
    }
}

impl PlanWork {
    /// `work 2.79e9 particle-steps in all, 2.79e9 to run` (the total first: scripts read it).
    fn summary(&self) -> String {
        format!(
            "work {} particle-steps in all, {} to run",
            sci(self.total as f64),
            sci(self.to_run as f64)
        )
    }

    /// The estimated wall time of the nodes left to run, with the speed it assumes: measured
    /// from this campaign's cached engine entries, or else by a short calibration run.
    fn estimate_line(
        &self,
        campaign: &Campaign,
        dag: &Dag<Job>,
        states: &[NodeState],
        store: Option<&CacheStore>,
        jobs: usize,
    ) -> String {
        let remaining: Vec<Work> = self
            .per_node
            .iter()
            .zip(states)
            .filter(|(_, s)| s.is_dirty())
            .filter_map(|(w, _)| *w)
            .collect();
        if remaining.is_empty() {
            return "estimate: no engine work left to run".to_string();
        }
        let speed = match store.and_then(|st| speed_from_cache(dag, &self.per_node, st)) {
            Some(speed) => Ok(speed),
            None => match campaign.cases.first() {
                Some(case) => calibrate(case),
                None => Err("no cases".to_string()),
            },
        };
        match speed {
            Ok(speed) => format!(
                "estimate: ≈ {} wall at -j {jobs} ({})",
                human_duration(estimated_wall_s(&remaining, jobs, &speed)),
                speed.describe()
            ),
            Err(e) => format!("estimate: none (the calibration run failed: {e})"),
        }
    }
}

/// What a finished run produced.
pub struct RunResult {
    /// Path of the exported index.html.
    pub index_html: std::path::PathBuf,
    /// The fit entry.
    pub fit: Entry,
}

/// Engine threads for each of `packs` pack runs when `jobs` runs of `threads` threads share the
/// machine: the packings run before any shear, so the cores are split among them.
fn pack_threads(jobs: usize, threads: usize, packs: usize) -> usize {
    (jobs * threads / packs.clamp(1, jobs.max(1)))
        .max(threads)
        .max(1)
}

/// The per-case nodes of the selected cases (`--case`, `--shard`), or `None` for all.
fn selected_cases(campaign: &Campaign, select: &Selection) -> Result<Option<Vec<bool>>> {
    match select {
        Selection::All => Ok(None),
        Selection::Shard { index, count } => Ok(Some(
            (0..campaign.cases.len())
                .map(|c| c % count == *index)
                .collect(),
        )),
        Selection::Cases(ids) => {
            let mut keep = vec![false; campaign.cases.len()];
            for id in ids {
                match campaign.cases.iter().position(|c| &c.id == id) {
                    Some(c) => keep[c] = true,
                    None => {
                        return Err(Error::Usage(format!(
                        "--case {id}: not a case of campaign `{}` (`granrheo plan {}` lists them)",
                        campaign.name,
                        campaign.source.display()
                    )))
                    }
                }
            }
            Ok(Some(keep))
        }
    }
}

/// The campaign's DAG, or only the selected cases' nodes and their packings.
fn selected_dag(campaign: &Campaign, select: &Selection) -> Result<Dag<Job>> {
    let dag = campaign_dag(campaign);
    let Some(cases) = selected_cases(campaign, select)? else {
        return Ok(dag);
    };
    let keep: Vec<bool> = dag
        .nodes
        .iter()
        .map(|n| match n.job {
            Job::Shear { case } | Job::Observe { case } => cases[case],
            _ => false,
        })
        .collect();
    Ok(dag.subset(&keep))
}

/// `granrheo run`.
pub fn run(args: &RunArgs) -> Result<Option<RunResult>> {
    let started = Instant::now();
    let campaign = load_campaign(&args.manifest)?;
    let force = resolve_force(&campaign, &args.force)?;
    let dag = selected_dag(&campaign, &args.select)?;
    let store = CacheStore::open(&args.results)?;
    let states = plan(&dag, Some(&store), &force);
    let threads = args.threads.unwrap_or(campaign.threads).max(1);
    let packs = dag
        .nodes
        .iter()
        .filter(|n| matches!(n.job, Job::Pack { .. }))
        .count();
    let pack_threads = pack_threads(args.jobs, threads, packs);
    let work = plan_work(&campaign, &dag, &states);
    let weights: Vec<u64> = states
        .iter()
        .zip(&work.per_node)
        .map(|(s, w)| match (s.is_dirty(), w) {
            (false, _) => 0,
            (true, Some(w)) => w.particle_steps().max(1),
            (true, None) => NON_ENGINE_WEIGHT,
        })
        .collect();
    let progress = Progress::new(weights, args.quiet);
    progress.line(&format!(
        "campaign {} ({} cases) in {}: {}; {}; -j {}, {} engine thread(s) per shear run, {} per pack run",
        campaign.name,
        campaign.cases.len(),
        args.results.display(),
        count_summary(&states),
        work.summary(),
        args.jobs,
        threads,
        pack_threads
    ));
    if work.to_run > 0 && !args.quiet {
        progress.line(&work.estimate_line(&campaign, &dag, &states, Some(&store), args.jobs));
    }
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    if args.jobs * threads > cores {
        progress.line(&format!(
            "note: -j {} × {threads} engine thread(s) exceeds the {cores} available core(s); results are the same, only slower",
            args.jobs
        ));
    }
    for (node, state) in dag.nodes.iter().zip(&states) {
        if let NodeState::Dirty(r) = state {
            if *r != DirtyReason::New {
                progress.line(&format!("{:>7} {}: {r}", node.stage.name(), node.label));
            }
        }
    }
    let forced: Vec<bool> = dag.nodes.iter().map(|n| force.forces(n)).collect();
    let runner = CampaignRunner {
        campaign: &campaign,
        threads,
        pack_threads,
        spheres_per_thread: args.spheres_per_thread,
    };
    let report_exec = execute(&dag, &store, &forced, args.jobs, &runner, &progress);
    progress.finish();
    let (failed, skipped) = report_exec.failures();
    let computed = report_exec.computed();
    progress.line(&format!(
        "{computed} computed, {} cached, {failed} failed, {skipped} skipped in {:.1} s",
        dag.nodes.len() - computed - failed - skipped,
        started.elapsed().as_secs_f64()
    ));
    report_exec.ok()?;
    if args.select != Selection::All {
        progress.line(&format!(
            "selected cases done; `granrheo run {}` (without --case/--shard) fits and reports once every case is cached",
            args.manifest.display()
        ));
        return Ok(None);
    }
    let find = |job: Job| -> &Entry {
        let i = dag
            .nodes
            .iter()
            .position(|n| n.job == job)
            .expect("every campaign DAG has fit and report nodes");
        report_exec.entries[i]
            .as_ref()
            .expect("completed nodes have entries")
    };
    let fit = find(Job::Fit).clone();
    let index = granrheo_pipeline::stages::artifact_index(&dag, &campaign);
    let exported = report::export(
        &args.results,
        &campaign.name,
        find(Job::Report),
        &fit,
        &index,
    )?;
    for problem in &exported.restored {
        // Said even under --quiet: the user's files were changed.
        eprintln!("restored from the cache: {problem}");
    }
    let index_html = exported.index_html;
    progress.line(&format!("report: {}", index_html.display()));
    let report_dir = index_html.parent().unwrap_or(&args.results);
    if let Some(cost) =
        report::export_cost_vs_error(&campaign, &dag, &report_exec.entries, &fit, report_dir)?
    {
        progress.line(&format!("run time against error: {}", cost.display()));
    }
    Ok(Some(RunResult { index_html, fit }))
}

/// `granrheo reproduce-paper`: run, then the report path and the paper-vs-ours table on stdout.
pub fn reproduce_paper(args: &RunArgs) -> Result<()> {
    let Some(result) = run(args)? else {
        return Ok(());
    };
    let fits = granrheo_pipeline::stages::fit::fits_from_table(
        &result
            .fit
            .read_table(granrheo_pipeline::stages::fit::FITS_FILE)?,
    )?;
    let paper = granrheo_pipeline::reference::PaperReference::embedded();
    out(format!("Report: {}", result.index_html.display()));
    out(format!(
        "Fits:   {}",
        result.index_html.with_file_name("fits.toml").display()
    ));
    out("");
    out(granrheo_pipeline::report::terminal_table(&fits, &paper));
    Ok(())
}

/// `granrheo plan`: every node's state and work, the export's state, a wall-time estimate,
/// and last the node counts with the total work.
pub fn plan_cmd(manifest: &Path, results: &Path, force: &[String], jobs: usize) -> Result<()> {
    let campaign = load_campaign(manifest)?;
    let force = resolve_force(&campaign, force)?;
    let dag = campaign_dag(&campaign);
    let store = CacheStore::open_existing(results)?;
    let states = plan(&dag, store.as_ref(), &force);
    let work = plan_work(&campaign, &dag, &states);
    out(campaign_line(&campaign, results));
    for ((node, state), w) in dag.nodes.iter().zip(&states).zip(&work.per_node) {
        // A chained case's shear node: deps = [pack, upstream shear] (stages::campaign_dag).
        let chained = match (node.job, node.deps.get(1)) {
            (Job::Shear { .. }, Some(&up)) => {
                format!("  [starts from {}'s final state]", dag.nodes[up].label)
            }
            _ => String::new(),
        };
        // A killed run's checkpoint: the rerun resumes there.
        let resumes = match (state, &store) {
            (NodeState::Dirty(_), Some(store)) => {
                CheckpointDir::new(store.root(), node.stage.name(), &node.key)
                    .index()
                    .map(|i| format!("  [resumes from its checkpoint at strain {:.3}]", i.strain))
                    .unwrap_or_default()
            }
            _ => String::new(),
        };
        let what = match (state, w) {
            (NodeState::Cached, _) => "cached".to_string(),
            (NodeState::Dirty(r), Some(w)) => format!(
                "run: {r}  ({} particle-steps: {} spheres × {} steps)",
                sci(w.particle_steps() as f64),
                w.spheres,
                w.steps
            ),
            (NodeState::Dirty(r), None) => format!("run: {r}"),
        };
        out(node_line(node, &format!("{what}{chained}{resumes}")));
    }
    out(export_line(results, &campaign.name)?);
    out(work.estimate_line(&campaign, &dag, &states, store.as_ref(), jobs));
    out(format!("{}; {}", count_summary(&states), work.summary()));
    Ok(())
}

/// The state of the campaign's exported files, for `plan` and `status`.
fn export_line(results: &Path, campaign: &str) -> Result<String> {
    let dir = results.join(campaign);
    let state = match granrheo_pipeline::cache::exported::check(&dir)? {
        None => "not exported yet (the next run writes it)".to_string(),
        Some(problems) if problems.is_empty() => "matches its export record".to_string(),
        Some(problems) => {
            let names: Vec<String> = problems.iter().map(|p| p.to_string()).collect();
            format!(
                "{} file(s) to restore from the cache on the next run: {}",
                problems.len(),
                names.join("; ")
            )
        }
    };
    Ok(format!("export   {}  {state}", dir.display()))
}

/// The first line of `plan` and `status`: the campaign, its case count and the results directory.
fn campaign_line(campaign: &Campaign, results: &Path) -> String {
    format!(
        "campaign {} ({} cases), results {}",
        campaign.name,
        campaign.cases.len(),
        results.display()
    )
}

/// One node's line in `plan` and `status`: stage, label, short key, then `state`.
fn node_line<J>(node: &Node<J>, state: &str) -> String {
    format!(
        "{:<8} {:<28} {}  {state}",
        node.stage.name(),
        node.label,
        short_key(&node.key)
    )
}

/// `granrheo status`.
pub fn status(manifest: Option<&Path>, results: &Path) -> Result<()> {
    let store = CacheStore::open_existing(results)?;
    if let Some(manifest) = manifest {
        let campaign = load_campaign(manifest)?;
        let dag = campaign_dag(&campaign);
        let states = plan(&dag, store.as_ref(), &Force::default());
        out(campaign_line(&campaign, results));
        for (node, state) in dag.nodes.iter().zip(&states) {
            let detail = match (state, &store) {
                (NodeState::Cached, Some(store)) => {
                    let dir = store.entry_dir(node.stage.name(), &node.key);
                    match granrheo_pipeline::cache::EntryMeta::read(&dir.join("meta.toml")) {
                        Ok(meta) => {
                            let facts: Vec<String> = meta
                                .summary
                                .iter()
                                .map(|(k, v)| format!("{k}={v}"))
                                .collect();
                            format!("cached ({:.1} s) {}", meta.wall_time_s, facts.join(" "))
                        }
                        Err(_) => "cached".into(),
                    }
                }
                (NodeState::Cached, None) => "cached".into(),
                (NodeState::Dirty(r), _) => format!("missing: {r}"),
            };
            out(node_line(node, &detail));
        }
        out(export_line(results, &campaign.name)?);
        out(count_summary(&states));
        let report = results
            .join(&campaign.name)
            .join("report")
            .join("index.html");
        if report.is_file() {
            out(format!("report: {}", report.display()));
        }
        return Ok(());
    }
    let Some(store) = store else {
        out(format!(
            "no cache in {} (run `granrheo run MANIFEST --results {}` first)",
            results.display(),
            results.display()
        ));
        return Ok(());
    };
    let entries = store.entries()?;
    out(format!(
        "cache {}: {} entries",
        store.root().display(),
        entries.len()
    ));
    for stage in Stage::ALL {
        let keys: Vec<&(String, String)> =
            entries.iter().filter(|(s, _)| s == stage.name()).collect();
        if keys.is_empty() {
            continue;
        }
        let mut bytes = 0u64;
        let mut wall = 0.0;
        for (s, k) in &keys {
            if let Ok(meta) =
                granrheo_pipeline::cache::EntryMeta::read(&store.entry_dir(s, k).join("meta.toml"))
            {
                bytes += meta.files.values().map(|d| d.bytes).sum::<u64>();
                wall += meta.wall_time_s;
            }
        }
        out(format!(
            "{:<8} {:>4} entries  {:>10} bytes  {:>9.1} s computing",
            stage.name(),
            keys.len(),
            bytes,
            wall
        ));
    }
    let mut campaigns: Vec<String> = Vec::new();
    for name in granrheo_pipeline::cache::store::sorted_dir_names(store.results_dir())? {
        if store
            .results_dir()
            .join(&name)
            .join("report")
            .join("index.html")
            .is_file()
        {
            campaigns.push(name);
        }
    }
    for c in campaigns {
        out(format!(
            "report: {}",
            store
                .results_dir()
                .join(c)
                .join("report")
                .join("index.html")
                .display()
        ));
    }
    Ok(())
}

/// `granrheo verify`.
pub fn verify(results: &Path) -> Result<()> {
    let Some(store) = CacheStore::open_existing(results)? else {
        return Err(Error::Input {
            path: results.to_path_buf(),
            message: "no cache here (expected a cache-v1 directory); nothing to verify".into(),
        });
    };
    let report = verify_all(&store)?;
    if report.is_sound() {
        out(format!(
            "sound: {} entries, {} files, {} bytes re-hashed in {}; {} exported files of {} campaign(s) match their export records",
            report.entries,
            report.files,
            report.bytes,
            store.root().display(),
            report.export_files,
            report.exports
        ));
    }
    report.into_result().map(|_| ())
}

/// `granrheo gc` / `clean`.
pub fn gc_cmd(results: &Path, dry_run: bool) -> Result<()> {
    let Some(store) = CacheStore::open_existing(results)? else {
        out(format!(
            "no cache in {}; nothing to remove",
            results.display()
        ));
        return Ok(());
    };
    let report = gc(&store, dry_run)?;
    for p in &report.removed {
        out(format!(
            "{} {}",
            if dry_run { "would remove" } else { "removed" },
            p.display()
        ));
    }
    out(format!(
        "{} path(s) {}, {} entries kept",
        report.removed.len(),
        if dry_run { "to remove" } else { "removed" },
        report.kept_entries
    ));
    Ok(())
}

/// `granrheo bench engine`: particle-steps per second of the engine on the reference cell.
pub fn bench(
    threads: Option<usize>,
    steps: Option<u64>,
    tile: (usize, usize),
    json: bool,
) -> Result<()> {
    use granrheo_pipeline::bench::{engine_bench_tiled, DEFAULT_STEPS};
    let threads = threads.unwrap_or(1);
    let steps = steps.unwrap_or(DEFAULT_STEPS);
    let report = engine_bench_tiled(threads, steps, 0.4, tile).map_err(|message| Error::Stage {
        stage: "bench".into(),
        label: format!(
            "engine, {threads} thread(s), {steps} steps, tile {}x{}",
            tile.0, tile.1
        ),
        key: String::new(),
        source: message.into(),
    })?;
    out(if json {
        report.to_json()
    } else {
        report.to_text()
    });
    Ok(())
}

/// `granrheo bench skips`: what each skip of the engine saves, as ratios to the bare engine
/// measured in one invocation (variants alternated round by round).
pub fn bench_skips(
    threads: Option<usize>,
    steps: Option<u64>,
    rounds: usize,
    variant: Option<&str>,
) -> Result<()> {
    use granrheo_pipeline::bench::skip_bench;
    let threads = threads.unwrap_or(1);
    let steps = steps.unwrap_or(4000);
    // An unknown variant is a usage error (exit 2), found before the cell is prepared.
    if let Some(name) = variant {
        let known: Vec<&str> = granrheo_pipeline::bench::skip_variants(steps, 1.0)
            .iter()
            .map(|v| v.name)
            .collect();
        if !known.contains(&name) {
            return Err(Error::Usage(format!(
                "granrheo bench skips: unknown --variant `{name}` (known: {})",
                known.join(", ")
            )));
        }
    }
    let rows = skip_bench(threads, steps, rounds, variant).map_err(|message| Error::Stage {
        stage: "bench".into(),
        label: format!("skips, {threads} thread(s), {steps} steps"),
        key: String::new(),
        source: message.into(),
    })?;
    // Without the bare run (one --variant) there is no ratio to print: NaN shows as NaN.
    let bare = rows
        .iter()
        .find(|r| r.variant.name == "bare")
        .map_or(f64::NAN, |r| r.seconds);
    println!(
        "reference cell, {threads} thread(s), {steps} steps per run, median of {rounds} alternated rounds"
    );
    println!(
        "{:<14} {:>9} {:>12} {:>8} {:>8} {:>9} {:>9}  what",
        "variant", "seconds", "p-steps/s", "× bare", "samples", "snapshots", "rebuilds"
    );
    for r in &rows {
        println!(
            "{:<14} {:>9.3} {:>12.3e} {:>8.3} {:>8} {:>9} {:>9}  {}",
            r.variant.name,
            r.seconds,
            r.particle_steps_per_s,
            r.seconds / bare,
            r.samples,
            r.snapshots,
            r.neighbour_rebuilds,
            r.variant.what
        );
    }
    let find = |name: &str| {
        rows.iter()
            .find(|r| r.variant.name == name)
            .map(|r| r.seconds)
    };
    if let (Some(zero), Some(tiny)) = (find("mu_p=0"), find("mu_p=1e-12")) {
        println!(
            "skips: μ_p = 0 path saves {:.1} % against the frictional path; samples at the standard's rate cost {:.1} %, with the bulk stress {:.1} %",
            100.0 * (1.0 - zero / tiny),
            100.0 * (find("samples").unwrap_or(bare) / bare - 1.0),
            100.0 * (find("samples+bulk").unwrap_or(bare) / bare - 1.0),
        );
    }
    Ok(())
}

/// `granrheo bench plan MANIFEST`: wall seconds of loading (parse, validate, expand), building
/// the DAG (keys included) and planning against an empty cache.
pub fn bench_plan(manifest: &Path, json: bool) -> Result<()> {
    let t0 = std::time::Instant::now();
    let campaign = load_campaign(manifest)?;
    let t1 = std::time::Instant::now();
    let dag = campaign_dag(&campaign);
    let t2 = std::time::Instant::now();
    let states = plan(&dag, None, &Force::default());
    let t3 = std::time::Instant::now();
    let (load_s, dag_s, plan_s) = (
        (t1 - t0).as_secs_f64(),
        (t2 - t1).as_secs_f64(),
        (t3 - t2).as_secs_f64(),
    );
    let cases = campaign.cases.len();
    out(if json {
        format!(
            "{{\"benchmark\":\"plan\",\"cases\":{cases},\"nodes\":{},\"load_s\":{load_s:.6},\"dag_s\":{dag_s:.6},\"plan_s\":{plan_s:.6},\"us_per_case\":{:.3}}}",
            states.len(),
            1e6 * (load_s + dag_s + plan_s) / cases.max(1) as f64
        )
    } else {
        format!(
            "{cases} cases, {} nodes: load {load_s:.3} s, DAG {dag_s:.3} s, plan {plan_s:.3} s ({:.1} µs per case)",
            states.len(),
            1e6 * (load_s + dag_s + plan_s) / cases.max(1) as f64
        )
    });
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::pack_threads;

    #[test]
    fn packings_share_the_cores_of_the_shear_runs() {
        assert_eq!(pack_threads(2, 1, 1), 2);
        assert_eq!(pack_threads(2, 1, 2), 1);
        assert_eq!(pack_threads(2, 1, 5), 1);
        assert_eq!(pack_threads(4, 2, 2), 4);
        assert_eq!(pack_threads(1, 1, 1), 1);
        assert_eq!(pack_threads(1, 3, 0), 3);
    }
}
