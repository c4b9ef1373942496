//! The `granrheo` command line: a small hand-rolled parser (no dependency) with usage texts.

use std::path::PathBuf;

/// Default results directory.
pub const DEFAULT_RESULTS: &str = "results";
/// Default manifest of `reproduce-paper`.
pub const DEFAULT_MANIFEST: &str = "manifests/quick.toml";

/// Top-level usage.
pub const USAGE: &str = "\
granrheo — cached, verifiable reproduction of friction-dependent granular rheology

Usage:
  granrheo run MANIFEST [--results DIR] [-j N] [--threads N] [--spheres-per-thread N] [--quiet]
               [--force STAGE|CASE]... [--case ID]... | [--shard i/n]
  granrheo reproduce-paper [MANIFEST] [--results DIR] [-j N] [--threads N] [--spheres-per-thread N]
               [--quiet]
  granrheo plan MANIFEST [--results DIR] [-j N] [--force STAGE|CASE]...
  granrheo status [MANIFEST] [--results DIR] [--why]
  granrheo verify [--results DIR]
  granrheo verify MANIFEST --recompute N [--seed S] [--results DIR]
  granrheo export MANIFEST [--results DIR] -o FILE [--stages pack,shear,observe,fit,report]
  granrheo import FILE [--results DIR]
  granrheo lammps export MANIFEST CASE_ID [--results DIR] -o OUT
  granrheo lammps import MANIFEST CASE_ID [--results DIR] -o DIR
  granrheo snapshot export MANIFEST CASE_ID [--results DIR] -o OUT
  granrheo slurm MANIFEST [--results SHARED_DIR] -o job.sh [--threads N] [--max-parallel K]
  granrheo gc [--results DIR] [--dry-run]          (alias: clean)
  granrheo bench engine [--threads N] [--steps N] [--tile NXxNY] [--json]
  granrheo bench plan MANIFEST [--json]
  granrheo bench lammps [--rounds N] [--steps N]
  granrheo bench skips [--threads N] [--steps N] [--rounds N] [--variant NAME]
  granrheo help | --help | --version

Options:
  --results DIR   results directory (cache in DIR/cache-v1, reports in DIR/<campaign>/report);
                  default ./results
  -j, --jobs N    independent nodes computed in parallel (default: the number of cores);
                  never changes a result
  --threads N     engine threads per shear run (default: the manifest's numerics.threads)
  --spheres-per-thread N
                  at most one engine thread per N spheres of a run (default 1000)
  --quiet, -q     no progress bars and no per-node lines
  --force X       recompute every node of stage X (pack, shear, observe, fit, report), or
                  every node of case X (a case id), or everything (all)

Exit codes: 0 success; 1 a node failed or verification found an altered file;
            2 usage error, invalid manifest or other error that stopped the command.
";

/// Default `-j`: one job per available core. Independent cases then run side by side, which
/// scales better than engine threads on small cells (docs/measurements.md); the result bytes do
/// not depend on it.
pub fn default_jobs() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

/// A parsed command.
#[derive(Clone, Debug, PartialEq)]
pub enum Command {
    /// `run`.
    Run(RunArgs),
    /// `reproduce-paper`.
    ReproducePaper(RunArgs),
    /// `plan`.
    Plan {
        /// Manifest.
        manifest: PathBuf,
        /// Results directory.
        results: PathBuf,
        /// `--force` values.
        force: Vec<String>,
        /// Parallel nodes assumed by the wall-time estimate.
        jobs: usize,
    },
    /// `status`.
    Status {
        /// Manifest, if given.
        manifest: Option<PathBuf>,
        /// Results directory.
        results: PathBuf,
    },
    /// `verify`.
    Verify {
        /// Results directory.
        results: PathBuf,
    },
    /// `gc` / `clean`.
    Gc {
        /// Results directory.
        results: PathBuf,
        /// Only list what would be removed.
        dry_run: bool,
    },
    /// `lammps export MANIFEST CASE_ID -o OUT`: the case as a LAMMPS data file and deck.
    LammpsExport {
        /// Manifest.
        manifest: PathBuf,
        /// Case id (as `plan` prints it).
        case: String,
        /// Results directory (the case's packing comes from its cache).
        results: PathBuf,
        /// Output directory.
        output: PathBuf,
    },
    /// `lammps import MANIFEST CASE_ID -o DIR`: a LAMMPS run of an exported case read back
    /// through our own observe stage, beside our run of the same case.
    LammpsImport {
        /// Manifest.
        manifest: PathBuf,
        /// Case id.
        case: String,
        /// Results directory (our run of the case).
        results: PathBuf,
        /// The directory `lammps export` wrote and LAMMPS ran in (its `samples.txt`).
        dir: PathBuf,
    },
    /// `snapshot export MANIFEST CASE_ID -o OUT`: the case's snapshots as XYZ and VTK files.
    SnapshotExport {
        /// Manifest.
        manifest: PathBuf,
        /// Case id.
        case: String,
        /// Results directory.
        results: PathBuf,
        /// Output directory.
        output: PathBuf,
    },
    /// `verify MANIFEST --recompute N [--seed S]`: recompute N chosen cases and compare bytes.
    Recompute {
        /// Manifest.
        manifest: PathBuf,
        /// Results directory.
        results: PathBuf,
        /// Cases to recompute.
        cases: usize,
        /// Seed of the choice.
        seed: u64,
    },
    /// `export MANIFEST -o FILE`: a checksum-verified bundle of the campaign's cache entries.
    Export {
        /// Manifest.
        manifest: PathBuf,
        /// Results directory.
        results: PathBuf,
        /// Bundle file to write.
        output: PathBuf,
        /// Stages to include (all when empty).
        stages: Vec<String>,
    },
    /// `import FILE`: verify a bundle and add its entries to the cache.
    Import {
        /// Bundle file.
        bundle: PathBuf,
        /// Results directory.
        results: PathBuf,
    },
    /// `slurm MANIFEST -o job.sh`: an sbatch job-array script for the pending cases.
    Slurm {
        /// Manifest.
        manifest: PathBuf,
        /// Shared results directory.
        results: PathBuf,
        /// Script to write.
        output: PathBuf,
        /// Engine threads per task (`--cpus-per-task`).
        threads: Option<usize>,
        /// Array throttle: tasks running at once.
        max_parallel: Option<usize>,
    },
    /// `bench plan MANIFEST`: times expansion, DAG building and planning.
    BenchPlan {
        /// Manifest.
        manifest: PathBuf,
        /// JSON output.
        json: bool,
    },
    /// `bench skips`: what each skip of the engine saves, variants alternated.
    BenchSkips {
        /// Engine threads.
        threads: Option<usize>,
        /// Steps per timed run.
        steps: Option<u64>,
        /// Rounds.
        rounds: usize,
        /// Only this variant.
        variant: Option<String>,
    },
    /// `bench lammps`: granrheo and LAMMPS alternately on the reference cell.
    BenchLammps {
        /// Rounds.
        rounds: usize,
        /// Steps per timed run.
        steps: Option<u64>,
    },
    /// `bench engine`.
    Bench {
        /// Engine threads.
        threads: Option<usize>,
        /// Steps.
        steps: Option<u64>,
        /// The reference cell repeated (nx, ny) times.
        tile: (usize, usize),
        /// JSON output.
        json: bool,
    },
    /// `help`.
    Help,
    /// `<command> --help`: that command's usage and options.
    Usage(String),
    /// `--version`.
    Version,
}

/// Arguments of `run` and `reproduce-paper`.
#[derive(Clone, Debug, PartialEq)]
pub struct RunArgs {
    /// Manifest.
    pub manifest: PathBuf,
    /// Results directory.
    pub results: PathBuf,
    /// Parallel nodes.
    pub jobs: usize,
    /// Engine threads override.
    pub threads: Option<usize>,
    /// Fewest spheres per engine thread (`--spheres-per-thread`).
    pub spheres_per_thread: usize,
    /// No bars, no lines.
    pub quiet: bool,
    /// `--force` values.
    pub force: Vec<String>,
    /// Which cases' nodes to compute (`--case`, `--shard`); all, with fit and report, when
    /// empty.
    pub select: Selection,
}

/// `run --case ID…` or `run --shard i/n`: compute only these cases' pack, shear and observe
/// nodes (for job arrays and shell loops); the aggregates need a run of the whole campaign.
#[derive(Clone, Debug, PartialEq, Default)]
pub enum Selection {
    /// Every node.
    #[default]
    All,
    /// The named cases.
    Cases(Vec<String>),
    /// Cases i, i + n, i + 2n, … in manifest order.
    Shard {
        /// This shard, 0-based.
        index: usize,
        /// Shards in all.
        count: usize,
    },
}

/// Options seen on the command line (before checking which the command accepts).
#[derive(Default)]
struct Options {
    positional: Vec<String>,
    results: Option<PathBuf>,
    jobs: Option<usize>,
    threads: Option<usize>,
    spheres_per_thread: Option<usize>,
    steps: Option<u64>,
    quiet: bool,
    json: bool,
    dry_run: bool,
    force: Vec<String>,
    output: Option<PathBuf>,
    stages: Option<String>,
    cases: Vec<String>,
    shard: Option<(usize, usize)>,
    max_parallel: Option<usize>,
    recompute: Option<usize>,
    seed: Option<u64>,
    rounds: Option<usize>,
    variant: Option<String>,
    tile: Option<(usize, usize)>,
    seen: Vec<&'static str>,
}

fn usage_error(command: &str, message: impl std::fmt::Display) -> String {
    format!("granrheo {command}: {message}\n\nRun `granrheo help` for usage.")
}

fn number<T: std::str::FromStr + PartialOrd + std::fmt::Display>(
    command: &str,
    option: &str,
    value: &str,
    min: T,
    max: T,
) -> Result<T, String> {
    match value.parse::<T>() {
        Ok(v) if v >= min && v <= max => Ok(v),
        _ => Err(usage_error(
            command,
            format!("{option} expects an integer from {min} to {max}, got {value:?}"),
        )),
    }
}

/// `<command> export MANIFEST CASE_ID -o OUT` (lammps, snapshot): manifest, case id, output.
fn case_export(command: &str, o: &Options) -> Result<(PathBuf, String, PathBuf), String> {
    case_action(command, o, &["export"]).map(|(_, m, c, out)| (m, c, out))
}

/// `<command> ACTION MANIFEST CASE_ID -o DIR` with ACTION one of `actions`.
fn case_action(
    command: &str,
    o: &Options,
    actions: &[&str],
) -> Result<(String, PathBuf, String, PathBuf), String> {
    only(command, o, &["--results", "-o"])?;
    positionals(
        command,
        o,
        3,
        3,
        &format!(
            "ACTION MANIFEST CASE_ID ({command} {} MANIFEST CASE_ID -o DIR)",
            actions.join("|")
        ),
    )?;
    if !actions.contains(&o.positional[0].as_str()) {
        return Err(usage_error(
            command,
            format!(
                "unknown {command} action `{}` (known: {})",
                o.positional[0],
                actions.join(", ")
            ),
        ));
    }
    let Some(output) = o.output.clone() else {
        return Err(usage_error(
            command,
            "-o OUT (the directory to write) is required",
        ));
    };
    Ok((
        o.positional[0].clone(),
        PathBuf::from(&o.positional[1]),
        o.positional[2].clone(),
        output,
    ))
}

/// `--shard i/n`: 0 ≤ i < n ≤ 100 000.
fn shard(command: &str, value: &str) -> Result<(usize, usize), String> {
    let parsed = value
        .split_once('/')
        .and_then(|(i, n)| Some((i.parse::<usize>().ok()?, n.parse::<usize>().ok()?)));
    match parsed {
        Some((i, n)) if (1..=100_000).contains(&n) && i < n => Ok((i, n)),
        _ => Err(usage_error(
            command,
            format!("--shard expects i/n with 0 ≤ i < n ≤ 100000 (e.g. 0/4), got {value:?}"),
        )),
    }
}

/// Most engine threads per run (the engine's own bound, `numerics.threads`).
pub const MAX_THREADS: usize = 256;
/// Most nodes computed side by side.
pub const MAX_JOBS: usize = 256;

/// The options of `run`; `reproduce-paper` takes the first [`REPRODUCE_OPTIONS`] of them (the
/// case selections are `run`'s alone).
const RUN_OPTIONS: [&str; 8] = [
    "--results",
    "-j",
    "--threads",
    "--spheres-per-thread",
    "--quiet",
    "--force",
    "--case",
    "--shard",
];
/// See [`RUN_OPTIONS`].
const REPRODUCE_OPTIONS: usize = 6;

/// One option's line in the per-command help, as in [`USAGE`].
fn option_help(option: &str) -> &'static str {
    match option {
        "--results" => "  --results DIR   results directory (cache in DIR/cache-v1, reports in DIR/<campaign>/);\n                  default ./results",
        "-j" => "  -j, --jobs N    independent nodes computed in parallel, 1 to 256 (default: the number\n                  of cores); never changes a result",
        "--threads" => "  --threads N     engine threads per run, 1 to 256 (default: the manifest's numerics.threads);\n                  never changes a result",
        "--spheres-per-thread" => "  --spheres-per-thread N  at most one engine thread per N spheres of a run, 1 to 1e9\n                  (default 1000: fewer is slower on small cells); never changes a result",
        "--quiet" => "  --quiet, -q     no progress bars and no per-node lines",
        "--force" => "  --force X       recompute every node of stage X (pack, shear, observe, fit, report), of\n                  case X (a case id), or everything (all); may be repeated",
        "--why" => "  --why           accepted for habit: status always says why a node is missing",
        "--dry-run" => "  --dry-run       list what would be removed, remove nothing",
        "--steps" => "  --steps N       steps to time (default: the benchmark's own)",
        "--json" => "  --json          one JSON object instead of text",
        "--rounds" => "  --rounds N      alternated rounds of each code (default 3)",
        "--tile" => "  --tile NXxNY    time the reference cell repeated NX × NY times in x and y (the same\n                  local structure in a larger cell; default 1x1)",
        "--variant" => "  --variant NAME  run only this variant of `bench skips` (e.g. to count its instructions)",
        "-o" => "  -o FILE         the file to write",
        "--recompute" => "  --recompute N   recompute N cases (chosen by --seed) from their cached packings and\n                  confirm byte-identical shear and observe artifacts",
        "--seed" => "  --seed S        which cases --recompute picks (default 0)",
        "--stages" => "  --stages LIST   comma-separated stages to include (default: all); observe,fit,report makes\n                  a small bundle without the shear time series",
        "--case" => "  --case ID       compute only this case's pack, shear and observe nodes (repeatable)",
        "--shard" => "  --shard i/n     compute only cases i, i+n, i+2n, … (0-based, manifest order)",
        "--max-parallel" => "  --max-parallel K  array tasks running at once (the `%K` throttle; default 8)",
        _ => "",
    }
}

/// `granrheo <command> --help`: what the command does, its usage line and its options.
pub fn command_help(command: &str) -> Option<String> {
    let (what, usage, options): (&str, &str, &[&str]) = match command {
        "run" => (
            "Runs a campaign: every node that is not cached, then exports its report.",
            "granrheo run MANIFEST [--results DIR] [-j N] [--threads N] [--spheres-per-thread N] [--quiet] [--force X]... [--case ID]... | [--shard i/n]",
            &RUN_OPTIONS,
        ),
        "reproduce-paper" => (
            "Runs a campaign (default manifests/quick.toml) and prints the paper-vs-ours table.",
            "granrheo reproduce-paper [MANIFEST] [--results DIR] [-j N] [--threads N] [--spheres-per-thread N] [--quiet] [--force X]...",
            &RUN_OPTIONS[..REPRODUCE_OPTIONS],
        ),
        "plan" => (
            "Dry run: every node, why it would run or that it is cached, and its work in particle-steps;\nthe export's state; an estimated wall time (speed from the cached entries, or a short\ncalibration run); last, the node counts and the total work.",
            "granrheo plan MANIFEST [--results DIR] [-j N] [--force X]...",
            &["--results", "-j", "--force"],
        ),
        "status" => (
            "What the cache holds: for a manifest, each node's state; without, the cache's entries.",
            "granrheo status [MANIFEST] [--results DIR] [--why]",
            &["--results", "--why"],
        ),
        "export" => (
            "Writes one bundle file of the campaign's cache entries (every file's blake3, every key's\ncanonical config, the granrheo version), for `granrheo import` elsewhere.",
            "granrheo export MANIFEST [--results DIR] -o FILE [--stages LIST]",
            &["--results", "-o", "--stages"],
        ),
        "import" => (
            "Verifies a bundle completely (checksums, keys against their configs, version) and only\nthen adds its entries to the cache; a changed byte anywhere is refused.",
            "granrheo import FILE [--results DIR]",
            &["--results"],
        ),
        "snapshot" => (
            "Writes a case's recorded snapshots as extended XYZ (OVITO) and legacy VTK PolyData\n(ParaView), one file each: radius, velocity, ω, kind and contact count per sphere.",
            "granrheo snapshot export MANIFEST CASE_ID [--results DIR] -o OUT",
            &["--results", "-o"],
        ),
        "lammps" => (
            "Writes a case's starting state (data.lammps) and a deck that shears it as granrheo does\n(in.granrheo, run length `-var nsteps N`), with a README of the remaining convention differences.",
            "granrheo lammps export MANIFEST CASE_ID [--results DIR] -o OUT\n  granrheo lammps import MANIFEST CASE_ID [--results DIR] -o DIR   (DIR: where LAMMPS ran the exported deck)",
            &["--results", "-o"],
        ),
        "slurm" => (
            "Writes an sbatch job-array script: one task per pending case (`run --case ID`) and an\naggregation job (fit, figures, report) that runs after the array succeeds.",
            "granrheo slurm MANIFEST [--results SHARED_DIR] -o job.sh [--threads N] [--max-parallel K]",
            &["--results", "-o", "--threads", "--max-parallel"],
        ),
        "verify" => (
            "Re-hashes every cached artifact and every exported file; exit 1 naming each altered one.",
            "granrheo verify [--results DIR] | granrheo verify MANIFEST --recompute N [--seed S] [--results DIR]",
            &["--results", "--recompute", "--seed"],
        ),
        "gc" | "clean" => (
            "Removes leftovers of killed runs, stale locks, old cache layouts and unreferenced entries.",
            "granrheo gc [--results DIR] [--dry-run]          (alias: clean)",
            &["--results", "--dry-run"],
        ),
        "bench" => (
            "Times the engine on the reference cell (particle-steps per second and more), or the\nexpansion, DAG and plan of a manifest (seconds per stage, to check they grow linearly).",
            "granrheo bench engine [--threads N] [--steps N] [--tile NXxNY] [--json]\n  granrheo bench plan MANIFEST [--json]\n  granrheo bench lammps [--rounds N] [--steps N]\n  granrheo bench skips [--threads N] [--steps N] [--rounds N] [--variant NAME]   (what each skip saves)",
            &["--threads", "--steps", "--tile", "--json", "--rounds", "--variant"],
        ),
        _ => return None,
    };
    let mut text = format!("{what}\n\nUsage:\n  {usage}\n\nOptions:\n");
    for option in options {
        text.push_str(option_help(option));
        text.push('\n');
    }
    text.push_str("  -h, --help      this text\n");
    Some(text)
}

fn parse_options(command: &str, args: &[String]) -> Result<Options, String> {
    let mut o = Options::default();
    let mut i = 0;
    while i < args.len() {
        let arg = args[i].as_str();
        // `--opt=value` and `-jN` forms.
        let (name, inline): (&str, Option<&str>) =
            if let Some((n, v)) = arg.split_once('=').filter(|_| arg.starts_with("--")) {
                (n, Some(v))
            } else if arg.starts_with("-j") && arg.len() > 2 && !arg.starts_with("--") {
                ("-j", Some(&arg[2..]))
            } else {
                (arg, None)
            };
        let mut value = |flag: &str| -> Result<String, String> {
            if let Some(v) = inline {
                return Ok(v.to_string());
            }
            i += 1;
            args.get(i)
                .cloned()
                .ok_or_else(|| usage_error(command, format!("{flag} needs a value")))
        };
        match name {
            "--results" => o.results = Some(PathBuf::from(value("--results")?)),
            "-j" | "--jobs" => {
                let v = value("-j")?;
                o.jobs = Some(number(command, "-j", &v, 1usize, MAX_JOBS)?);
                o.seen.push("-j");
            }
            "--threads" => {
                let v = value("--threads")?;
                o.threads = Some(number(command, "--threads", &v, 1usize, MAX_THREADS)?);
                o.seen.push("--threads");
            }
            "--spheres-per-thread" => {
                let v = value("--spheres-per-thread")?;
                o.spheres_per_thread = Some(number(
                    command,
                    "--spheres-per-thread",
                    &v,
                    1usize,
                    1_000_000_000,
                )?);
                o.seen.push("--spheres-per-thread");
            }
            "--steps" => {
                let v = value("--steps")?;
                o.steps = Some(number(command, "--steps", &v, 1u64, 1_000_000_000_000)?);
                o.seen.push("--steps");
            }
            "--force" => {
                o.force.push(value("--force")?);
                o.seen.push("--force");
            }
            "--quiet" | "-q" => {
                o.quiet = true;
                o.seen.push("--quiet");
            }
            "--json" => {
                o.json = true;
                o.seen.push("--json");
            }
            // `status --why`: status always says why a node is missing; accepted for habit.
            "--why" => o.seen.push("--why"),
            "--dry-run" => {
                o.dry_run = true;
                o.seen.push("--dry-run");
            }
            "-o" | "--output" => {
                o.output = Some(PathBuf::from(value("-o")?));
                o.seen.push("-o");
            }
            "--stages" => {
                o.stages = Some(value("--stages")?);
                o.seen.push("--stages");
            }
            "--case" => {
                o.cases.push(value("--case")?);
                o.seen.push("--case");
            }
            "--shard" => {
                let v = value("--shard")?;
                o.shard = Some(shard(command, &v)?);
                o.seen.push("--shard");
            }
            "--tile" => {
                let v = value("--tile")?;
                let bad = || {
                    usage_error(
                        command,
                        format!("--tile `{v}`: expected NXxNY with NX, NY in [1, 16] (e.g. 2x3)"),
                    )
                };
                let (nx, ny) = v.split_once('x').ok_or_else(bad)?;
                let (nx, ny): (usize, usize) = (
                    nx.parse().map_err(|_| bad())?,
                    ny.parse().map_err(|_| bad())?,
                );
                if !(1..=16).contains(&nx) || !(1..=16).contains(&ny) {
                    return Err(bad());
                }
                o.tile = Some((nx, ny));
                o.seen.push("--tile");
            }
            "--variant" => {
                o.variant = Some(value("--variant")?);
                o.seen.push("--variant");
            }
            "--rounds" => {
                let v = value("--rounds")?;
                o.rounds = Some(number(command, "--rounds", &v, 1usize, 100)?);
                o.seen.push("--rounds");
            }
            "--recompute" => {
                let v = value("--recompute")?;
                o.recompute = Some(number(command, "--recompute", &v, 1usize, 100_000)?);
                o.seen.push("--recompute");
            }
            "--seed" => {
                let v = value("--seed")?;
                o.seed = Some(number(command, "--seed", &v, 0u64, u64::MAX)?);
                o.seen.push("--seed");
            }
            "--max-parallel" => {
                let v = value("--max-parallel")?;
                o.max_parallel = Some(number(command, "--max-parallel", &v, 1usize, 100_000)?);
                o.seen.push("--max-parallel");
            }
            "--" => {
                o.positional.extend(args[i + 1..].iter().cloned());
                break;
            }
            _ if name.starts_with('-') && name.len() > 1 => {
                return Err(usage_error(command, format!("unknown option `{name}`")));
            }
            _ => o.positional.push(arg.to_string()),
        }
        i += 1;
    }
    if o.results.is_some() {
        o.seen.push("--results");
    }
    Ok(o)
}

fn only(command: &str, o: &Options, allowed: &[&str]) -> Result<(), String> {
    if let Some(bad) = o.seen.iter().find(|s| !allowed.contains(s)) {
        return Err(usage_error(
            command,
            format!("option `{bad}` does not apply here"),
        ));
    }
    Ok(())
}

fn positionals(
    command: &str,
    o: &Options,
    min: usize,
    max: usize,
    what: &str,
) -> Result<(), String> {
    let n = o.positional.len();
    if n < min {
        return Err(usage_error(command, format!("missing {what}")));
    }
    if n > max {
        return Err(usage_error(
            command,
            format!("unexpected argument `{}`", o.positional[max]),
        ));
    }
    Ok(())
}

/// Parses `args` (without the program name).
pub fn parse(args: &[String]) -> Result<Command, String> {
    let Some(command) = args.first().map(String::as_str) else {
        return Err(format!("granrheo: no command given\n\n{USAGE}"));
    };
    let rest = &args[1..];
    match command {
        "help" | "--help" | "-h" => return Ok(Command::Help),
        "--version" | "-V" | "version" => return Ok(Command::Version),
        _ => {}
    }
    if rest.iter().any(|a| a == "--help" || a == "-h") {
        if let Some(text) = command_help(command) {
            return Ok(Command::Usage(text));
        }
    }
    let o = parse_options(command, rest)?;
    let results = o
        .results
        .clone()
        .unwrap_or_else(|| PathBuf::from(DEFAULT_RESULTS));
    match command {
        "run" | "reproduce-paper" => {
            let allowed = if command == "run" {
                &RUN_OPTIONS[..]
            } else {
                &RUN_OPTIONS[..REPRODUCE_OPTIONS]
            };
            only(command, &o, allowed)?;
            if !o.cases.is_empty() && o.shard.is_some() {
                return Err(usage_error(command, "--case and --shard are alternatives"));
            }
            let manifest = if command == "run" {
                positionals(
                    command,
                    &o,
                    1,
                    1,
                    "MANIFEST (a campaign manifest, e.g. manifests/smoke.toml)",
                )?;
                PathBuf::from(&o.positional[0])
            } else {
                positionals(command, &o, 0, 1, "")?;
                PathBuf::from(
                    o.positional
                        .first()
                        .map_or(DEFAULT_MANIFEST, String::as_str),
                )
            };
            let args = RunArgs {
                manifest,
                results,
                jobs: o.jobs.unwrap_or_else(default_jobs),
                threads: o.threads,
                spheres_per_thread: o
                    .spheres_per_thread
                    .unwrap_or(granrheo_sim::parallel::MIN_SPHERES_PER_THREAD),
                quiet: o.quiet,
                force: o.force,
                select: match (o.shard, o.cases.is_empty()) {
                    (Some((index, count)), _) => Selection::Shard { index, count },
                    (None, false) => Selection::Cases(o.cases),
                    (None, true) => Selection::All,
                },
            };
            Ok(if command == "run" {
                Command::Run(args)
            } else {
                Command::ReproducePaper(args)
            })
        }
        "plan" => {
            only(command, &o, &["--results", "--force", "-j"])?;
            positionals(command, &o, 1, 1, "MANIFEST")?;
            Ok(Command::Plan {
                manifest: PathBuf::from(&o.positional[0]),
                results,
                force: o.force,
                jobs: o.jobs.unwrap_or_else(default_jobs),
            })
        }
        "status" => {
            only(command, &o, &["--results", "--why"])?;
            positionals(command, &o, 0, 1, "")?;
            Ok(Command::Status {
                manifest: o.positional.first().map(PathBuf::from),
                results,
            })
        }
        "export" => {
            only(command, &o, &["--results", "-o", "--stages"])?;
            positionals(command, &o, 1, 1, "MANIFEST")?;
            let Some(output) = o.output.clone() else {
                return Err(usage_error(
                    command,
                    "-o FILE (the bundle to write) is required",
                ));
            };
            let stages: Vec<String> = o
                .stages
                .as_deref()
                .map(|v| v.split(',').map(|s| s.trim().to_string()).collect())
                .unwrap_or_default();
            Ok(Command::Export {
                manifest: PathBuf::from(&o.positional[0]),
                results,
                output,
                stages,
            })
        }
        "import" => {
            only(command, &o, &["--results"])?;
            positionals(
                command,
                &o,
                1,
                1,
                "FILE (a bundle written by `granrheo export`)",
            )?;
            Ok(Command::Import {
                bundle: PathBuf::from(&o.positional[0]),
                results,
            })
        }
        "snapshot" => {
            let (manifest, case, output) = case_export(command, &o)?;
            Ok(Command::SnapshotExport {
                manifest,
                case,
                results,
                output,
            })
        }
        "lammps" => {
            let (action, manifest, case, output) = case_action(command, &o, &["export", "import"])?;
            Ok(if action == "import" {
                Command::LammpsImport {
                    manifest,
                    case,
                    results,
                    dir: output,
                }
            } else {
                Command::LammpsExport {
                    manifest,
                    case,
                    results,
                    output,
                }
            })
        }
        "slurm" => {
            only(
                command,
                &o,
                &["--results", "-o", "--threads", "--max-parallel"],
            )?;
            positionals(command, &o, 1, 1, "MANIFEST")?;
            let Some(output) = o.output.clone() else {
                return Err(usage_error(
                    command,
                    "-o FILE (the job script to write) is required",
                ));
            };
            Ok(Command::Slurm {
                manifest: PathBuf::from(&o.positional[0]),
                results,
                output,
                threads: o.threads,
                max_parallel: o.max_parallel,
            })
        }
        "verify" => {
            only(command, &o, &["--results", "--recompute", "--seed"])?;
            if let Some(n) = o.recompute {
                positionals(
                    command,
                    &o,
                    1,
                    1,
                    "MANIFEST (verify MANIFEST --recompute N: the cases to recompute come from it)",
                )?;
                return Ok(Command::Recompute {
                    manifest: PathBuf::from(&o.positional[0]),
                    results,
                    cases: n,
                    seed: o.seed.unwrap_or(0),
                });
            }
            if o.seed.is_some() {
                return Err(usage_error(
                    command,
                    "--seed applies only with --recompute N",
                ));
            }
            positionals(command, &o, 0, 0, "")?;
            Ok(Command::Verify { results })
        }
        "gc" | "clean" => {
            only(command, &o, &["--results", "--dry-run"])?;
            positionals(command, &o, 0, 0, "")?;
            Ok(Command::Gc {
                results,
                dry_run: o.dry_run,
            })
        }
        "bench" => {
            if o.positional.first().is_some_and(|p| p == "plan") {
                only(command, &o, &["--json"])?;
                positionals(command, &o, 2, 2, "MANIFEST (bench plan MANIFEST)")?;
                return Ok(Command::BenchPlan {
                    manifest: PathBuf::from(&o.positional[1]),
                    json: o.json,
                });
            }
            if o.positional.first().is_some_and(|p| p == "skips") {
                only(
                    command,
                    &o,
                    &["--threads", "--steps", "--rounds", "--variant"],
                )?;
                positionals(command, &o, 1, 1, "")?;
                return Ok(Command::BenchSkips {
                    threads: o.threads,
                    steps: o.steps,
                    rounds: o.rounds.unwrap_or(3),
                    variant: o.variant,
                });
            }
            if o.positional.first().is_some_and(|p| p == "lammps") {
                only(command, &o, &["--steps", "--rounds"])?;
                positionals(command, &o, 1, 1, "")?;
                return Ok(Command::BenchLammps {
                    rounds: o.rounds.unwrap_or(3),
                    steps: o.steps,
                });
            }
            only(command, &o, &["--threads", "--steps", "--tile", "--json"])?;
            positionals(
                command,
                &o,
                1,
                1,
                "what to benchmark (`engine`, `plan`, `lammps` or `skips`)",
            )?;
            if o.positional[0] != "engine" {
                return Err(usage_error(
                    command,
                    format!(
                        "unknown benchmark `{}` (known: engine, plan, lammps, skips)",
                        o.positional[0]
                    ),
                ));
            }
            Ok(Command::Bench {
                threads: o.threads,
                steps: o.steps,
                tile: o.tile.unwrap_or((1, 1)),
                json: o.json,
            })
        }
        other => Err(format!("granrheo: unknown command `{other}`\n\n{USAGE}")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn p(s: &str) -> Result<Command, String> {
        parse(&s.split_whitespace().map(String::from).collect::<Vec<_>>())
    }

    #[test]
    fn run_options_in_any_order_and_forms() {
        let c =
            p("run m.toml -j2 --results=out --threads 3 -q --force shear --force mu0.1_I0.01_r0")
                .unwrap();
        assert_eq!(
            c,
            Command::Run(RunArgs {
                manifest: "m.toml".into(),
                results: "out".into(),
                jobs: 2,
                threads: Some(3),
                spheres_per_thread: granrheo_sim::parallel::MIN_SPHERES_PER_THREAD,
                quiet: true,
                force: vec!["shear".into(), "mu0.1_I0.01_r0".into()],
                select: Selection::All,
            })
        );
        let c = p("reproduce-paper").unwrap();
        let Command::ReproducePaper(a) = c else {
            panic!()
        };
        assert_eq!(a.manifest, PathBuf::from(DEFAULT_MANIFEST));
        assert_eq!(a.results, PathBuf::from(DEFAULT_RESULTS));
        assert_eq!(a.jobs, default_jobs());
    }

    #[test]
    fn usage_errors_name_the_problem() {
        assert!(p("run").unwrap_err().contains("missing MANIFEST"));
        assert!(p("run a b")
            .unwrap_err()
            .contains("unexpected argument `b`"));
        assert!(p("run a -j 0")
            .unwrap_err()
            .contains("-j expects an integer from 1 to 256"));
        assert!(p("run a --frobnicate")
            .unwrap_err()
            .contains("unknown option `--frobnicate`"));
        assert!(p("verify --threads 2")
            .unwrap_err()
            .contains("`--threads` does not apply"));
        assert!(p("bench gpu")
            .unwrap_err()
            .contains("unknown benchmark `gpu`"));
        assert_eq!(
            p("bench skips --variant mu_p=0 --steps 10").unwrap(),
            Command::BenchSkips {
                threads: None,
                steps: Some(10),
                rounds: 3,
                variant: Some("mu_p=0".into()),
            }
        );
        assert!(p("bench engine --variant bare")
            .unwrap_err()
            .contains("`--variant` does not apply"));
        assert_eq!(
            p("bench engine --tile 2x3 --json").unwrap(),
            Command::Bench {
                threads: None,
                steps: None,
                tile: (2, 3),
                json: true
            }
        );
        for bad in ["2", "0x1", "2x17", "axb", "2x"] {
            let e = p(&format!("bench engine --tile {bad}")).unwrap_err();
            assert!(e.contains("expected NXxNY with NX, NY in [1, 16]"), "{e}");
        }
        assert!(p("bench skips --tile 2x2")
            .unwrap_err()
            .contains("`--tile` does not apply"));
        assert!(p("launch")
            .unwrap_err()
            .contains("unknown command `launch`"));
        assert!(p("run a --results")
            .unwrap_err()
            .contains("--results needs a value"));
        assert_eq!(
            p("clean --dry-run").unwrap(),
            Command::Gc {
                results: DEFAULT_RESULTS.into(),
                dry_run: true
            }
        );
    }
}
