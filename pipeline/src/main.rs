//! `granrheo`: the command-line front door (see `granrheo help`).
//!
//! Exit codes: 0 success; 1 a node failed or `verify` found an altered file; 2 usage error,
//! invalid manifest, or any other error that stopped the command.

mod cli;

use cli::args::{parse, Command, USAGE};
use cli::commands;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let command = match parse(&args) {
        Ok(c) => c,
        Err(message) => {
            eprintln!("{message}");
            std::process::exit(2);
        }
    };
    let result = match &command {
        Command::Help => {
            commands::out(USAGE);
            Ok(())
        }
        Command::Usage(text) => {
            commands::out(text.trim_end());
            Ok(())
        }
        Command::Version => {
            commands::out(format!("granrheo {}", env!("CARGO_PKG_VERSION")));
            Ok(())
        }
        Command::Run(a) => commands::run(a).map(|_| ()),
        Command::ReproducePaper(a) => commands::reproduce_paper(a),
        Command::Plan {
            manifest,
            results,
            force,
            jobs,
        } => commands::plan_cmd(manifest, results, force, *jobs),
        Command::Status { manifest, results } => commands::status(manifest.as_deref(), results),
        Command::Verify { results } => commands::verify(results),
        Command::Export {
            manifest,
            results,
            output,
            stages,
        } => cli::share::export_cmd(manifest, results, output, stages),
        Command::Import { bundle, results } => cli::share::import_cmd(bundle, results),
        Command::BenchSkips {
            threads,
            steps,
            rounds,
            variant,
        } => commands::bench_skips(*threads, *steps, *rounds, variant.as_deref()),
        Command::BenchLammps { rounds, steps } => cli::bench_lammps::bench_lammps(
            *rounds,
            steps.unwrap_or(granrheo_pipeline::bench::DEFAULT_STEPS),
        ),
        Command::SnapshotExport {
            manifest,
            case,
            results,
            output,
        } => cli::share::snapshot_export(manifest, case, results, output),
        Command::LammpsExport {
            manifest,
            case,
            results,
            output,
        } => cli::share::lammps_export(manifest, case, results, output),
        Command::LammpsImport {
            manifest,
            case,
            results,
            dir,
        } => cli::share::lammps_import(manifest, case, results, dir),
        Command::Recompute {
            manifest,
            results,
            cases,
            seed,
        } => cli::share::verify_recompute(manifest, results, *cases, *seed),
        Command::Slurm {
            manifest,
            results,
            output,
            threads,
            max_parallel,
        } => cli::share::slurm_cmd(manifest, results, output, *threads, *max_parallel),
        Command::Gc { results, dry_run } => commands::gc_cmd(results, *dry_run),
        Command::Bench {
            threads,
            steps,
            tile,
            json,
        } => commands::bench(*threads, *steps, *tile, *json),
        Command::BenchPlan { manifest, json } => commands::bench_plan(manifest, *json),
    };
    if let Err(e) = result {
        let mut text = format!("granrheo: error: {e}");
        let mut source = std::error::Error::source(&e);
        while let Some(s) = source {
            let s_text = s.to_string();
            if !text.contains(&s_text) {
                text.push_str(&format!("\n  caused by: {s_text}"));
            }
            source = s.source();
        }
        eprintln!("{text}");
        std::process::exit(e.exit_code());
    }
}
