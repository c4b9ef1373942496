//! `granrheo bench lammps`: our engine and Debian's LAMMPS on the same reference cell, from the
//! same state, timed alternately in one invocation (this machine's speed drifts 2–3× between
//! days, so only ratios measured together mean anything).

use std::path::Path;
use std::process::Command;
use std::time::Instant;

use granrheo_pipeline::bench::{
    core_link_round_trip_ns, engine_bench, reference_cell, reference_shear_spec,
};
use granrheo_pipeline::error::{Error, Result};
use granrheo_pipeline::lammps::{data_file, deck, deck_parameters_for};

use super::commands::out;

fn bench_error(message: impl Into<String>) -> Error {
    Error::Stage {
        stage: "bench".into(),
        label: "lammps".into(),
        key: String::new(),
        source: message.into().into(),
    }
}

/// LAMMPS's throughput from its log: atoms × steps / loop seconds (the `Loop time of T on P
/// procs for S steps with A atoms` line).
pub fn lammps_particle_steps_per_s(log: &str) -> Option<f64> {
    let line = log.lines().find(|l| l.starts_with("Loop time of "))?;
    let w: Vec<&str> = line.split_whitespace().collect();
    let seconds: f64 = w.get(3)?.parse().ok()?;
    let steps: f64 = w.get(8)?.parse().ok()?;
    let atoms: f64 = w.get(11)?.parse().ok()?;
    (seconds > 0.0).then(|| atoms * steps / seconds)
}

fn run_lammps(dir: &Path, ranks: usize, steps: u64) -> Result<f64> {
    let steps_arg = steps.to_string();
    let mut cmd = if ranks == 1 {
        Command::new("lmp")
    } else {
        let mut c = Command::new("mpirun");
        c.args([
            "--allow-run-as-root",
            "--oversubscribe",
            "-np",
            &ranks.to_string(),
            "lmp",
        ]);
        c
    };
    cmd.args([
        "-in",
        "in.granrheo",
        "-var",
        "nsteps",
        &steps_arg,
        "-log",
        "none",
    ])
    .current_dir(dir);
    let output = cmd
        .output()
        .map_err(|e| bench_error(format!("could not start LAMMPS (`lmp`, `mpirun`): {e}; install it with `apt-get install lammps`")))?;
    let log = String::from_utf8_lossy(&output.stdout);
    if !output.status.success() {
        return Err(bench_error(format!(
            "LAMMPS failed at {ranks} rank(s): {}",
            log.lines().rev().take(5).collect::<Vec<_>>().join(" | ")
        )));
    }
    lammps_particle_steps_per_s(&log)
        .ok_or_else(|| bench_error("no `Loop time` line in the LAMMPS log"))
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n == 0 {
        f64::NAN
    } else if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

/// Trips of the cache-line round trip timed before and after each round (≈ 0.1 s in all).
const LINK_TRIPS: u64 = 50_000;

/// Alternates granrheo (1 and 2 threads) and LAMMPS (1 and 2 MPI ranks) for `rounds` rounds of
/// `steps` steps on the bench reference cell, then prints medians and the ratios.
pub fn bench_lammps(rounds: usize, steps: u64) -> Result<()> {
    let (cell, _) = reference_cell(1).map_err(bench_error)?;
    let spec = reference_shear_spec(1, 0.4, 1e3);
    let params = deck_parameters_for(&spec, &cell).map_err(bench_error)?;
    let dir = std::env::temp_dir().join(format!("granrheo-bench-lammps-{}", std::process::id()));
    std::fs::create_dir_all(&dir).map_err(|e| Error::io(&dir, "create", e))?;
    let label = "bench reference cell";
    std::fs::write(dir.join("data.lammps"), data_file(label, &cell, &spec, 0.0))
        .map_err(|e| Error::io(&dir, "write", e))?;
    std::fs::write(dir.join("in.granrheo"), deck(label, &params))
        .map_err(|e| Error::io(&dir, "write", e))?;
    out(format!(
        "reference cell: {} spheres, μ_p = 0.4, dt = {:e} s; {rounds} round(s) of {steps} steps, alternating",
        cell.spheres.len(),
        params.dt_s
    ));
    let (mut ours1, mut ours2, mut lmp1, mut lmp2) = (vec![], vec![], vec![], vec![]);
    let started = Instant::now();
    for round in 1..=rounds {
        let link_before = core_link_round_trip_ns(LINK_TRIPS);
        let a = engine_bench(1, steps)
            .map_err(bench_error)?
            .particle_steps_per_s;
        let b = run_lammps(&dir, 1, steps)?;
        let c = engine_bench(2, steps)
            .map_err(bench_error)?
            .particle_steps_per_s;
        let d = run_lammps(&dir, 2, steps)?;
        let link_after = core_link_round_trip_ns(LINK_TRIPS);
        out(format!(
            "round {round}: granrheo 1 thread {a:.3e}, 2 threads {c:.3e}; LAMMPS 1 rank {b:.3e}, 2 ranks {d:.3e} particle-steps/s; speed-up {:.2}× / {:.2}×; link round trip {link_before:.0} / {link_after:.0} ns",
            c / a,
            d / b
        ));
        ours1.push(a);
        lmp1.push(b);
        ours2.push(c);
        lmp2.push(d);
    }
    let _ = std::fs::remove_dir_all(&dir);
    let (o1, o2, l1, l2) = (median(ours1), median(ours2), median(lmp1), median(lmp2));
    out(format!(
        "medians: granrheo {o1:.3e} / {o2:.3e}, LAMMPS {l1:.3e} / {l2:.3e} particle-steps/s at 1 / 2; speed-up 2 vs 1: granrheo {:.2}×, LAMMPS {:.2}× ({:.0} s)",
        o2 / o1,
        l2 / l1,
        started.elapsed().as_secs_f64()
    ));
    out(format!(
        "ratio granrheo/LAMMPS: {:.2}× at 1 thread/rank, {:.2}× at 2",
        o1 / l1,
        o2 / l2
    ));
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lammps_loop_time_line_gives_particle_steps_per_s() {
        let log = "x\nLoop time of 2.5 on 1 procs for 20000 steps with 2544 atoms\n\ny";
        assert_eq!(
            lammps_particle_steps_per_s(log),
            Some(2544.0 * 20000.0 / 2.5)
        );
        assert_eq!(lammps_particle_steps_per_s("no loop line"), None);
    }
}
