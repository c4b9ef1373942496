//! The work budget (`granrheo plan`'s particle-steps): exact for the shipped manifests, close
//! to what the engine really runs, and quick within its 3e9 budget.

use std::path::Path;

use granrheo_pipeline::cache::EntryMeta;
use granrheo_pipeline::manifest::load_campaign;
use granrheo_pipeline::stages::{campaign_dag, Job};
use granrheo_pipeline::work::{node_work, shear_steps, total_particle_steps};

use super::support::{plan_lines, run_tiny, temp_dir, text, tiny};

fn manifest(name: &str) -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../manifests")
        .join(name)
}

fn plan_last_line(manifest: &Path, results: &Path) -> String {
    plan_lines(manifest, results).pop().unwrap()
}

/// The number before ` particle-steps` on a line.
fn particle_steps(line: &str) -> f64 {
    let head = line.split(" particle-steps").next().unwrap();
    head.rsplit(' ').next().unwrap().parse().unwrap()
}

#[test]
fn work_of_the_shipped_manifests_is_exact_and_quick_is_within_budget() {
    let smoke = load_campaign(&manifest("smoke.toml")).unwrap();
    let dag = campaign_dag(&smoke);
    let work = node_work(&smoke, &dag);
    // Deterministic from the manifest: one packing of 278 spheres (200 mobile + 78 wall), 20
    // shear runs of those 278 spheres.
    let shear_total: u64 = dag
        .nodes
        .iter()
        .zip(&work)
        .filter(|(n, _)| matches!(n.job, Job::Shear { .. }))
        .map(|(n, w)| {
            let w = w.unwrap();
            assert_eq!(w.spheres, 278, "{}", n.label);
            let Job::Shear { case } = n.job else {
                unreachable!()
            };
            assert_eq!(w.steps, shear_steps(&smoke.cases[case]));
            w.particle_steps()
        })
        .sum();
    assert_eq!(shear_total, SMOKE_SHEAR_PARTICLE_STEPS);
    assert_eq!(
        total_particle_steps(&work, |_| true),
        SMOKE_TOTAL_PARTICLE_STEPS
    );
    let quick = load_campaign(&manifest("quick.toml")).unwrap();
    let qdag = campaign_dag(&quick);
    let quick_total = total_particle_steps(&node_work(&quick, &qdag), |_| true);
    assert!(quick_total <= 3_000_000_000, "quick: {quick_total}");
    // `plan` prints the same totals as its last line, on an empty results directory.
    let empty = temp_dir("work-plan");
    let line = plan_last_line(&manifest("quick.toml"), &empty);
    let printed = particle_steps(&line);
    assert!(
        (printed / quick_total as f64 - 1.0).abs() < 0.005,
        "{line} vs {quick_total}"
    );
    let line = plan_last_line(&manifest("smoke.toml"), &empty);
    assert!(line.contains("43 to run"), "{line}");
    assert!(
        (particle_steps(&line) / SMOKE_TOTAL_PARTICLE_STEPS as f64 - 1.0).abs() < 0.005,
        "{line}"
    );
    let _ = std::fs::remove_dir_all(&empty);
}

/// smoke's shear work: Σ over its 20 cases of 278 × ⌈strain_total / (γ̇ dt)⌉ (the chained cases
/// discard 0.5 strain, the chain heads 1.5; an adaptive run counts its cap).
const SMOKE_SHEAR_PARTICLE_STEPS: u64 = 202_075_976;
/// smoke's total work: the shear work and the packing's estimate (278 × its estimated steps).
const SMOKE_TOTAL_PARTICLE_STEPS: u64 = 209_916_688;

/// What the engine really ran: the shear stage's recorded steps and the packing's sphere count
/// agree with the plan's estimate (steps within 1 %: the engine's dt and γ̇ use the packing's
/// own smallest and mean sphere, not the distribution's d_min and d̄).
#[test]
fn planned_work_matches_what_the_engine_ran() {
    let dir = temp_dir("work-ran");
    let o = run_tiny(&dir, &[]);
    assert!(o.status.success(), "{}", text(&o));
    let campaign = load_campaign(&tiny()).unwrap();
    let dag = campaign_dag(&campaign);
    let work = node_work(&campaign, &dag);
    let mut checked = 0;
    for (node, w) in dag.nodes.iter().zip(&work) {
        let Some(w) = w else { continue };
        let meta = EntryMeta::read(
            &dir.join("cache-v1")
                .join(node.stage.name())
                .join(&node.key)
                .join("meta.toml"),
        )
        .unwrap();
        let steps: f64 = meta.summary["steps"].parse().unwrap();
        match node.job {
            Job::Pack { .. } => {
                let spheres: u64 = meta.summary["spheres"].parse().unwrap();
                assert_eq!(w.spheres, spheres, "{}", node.label);
            }
            Job::Shear { .. } => {
                let rel = w.steps as f64 / steps - 1.0;
                assert!(
                    rel.abs() < 0.01,
                    "{}: planned {} steps, ran {steps}",
                    node.label,
                    w.steps
                );
                checked += 1;
            }
            _ => {}
        }
    }
    assert_eq!(checked, 4);
    let _ = std::fs::remove_dir_all(&dir);
}
