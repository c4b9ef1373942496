//! What reruns after a manifest edit, and why (`granrheo plan`).

use super::support::*;

fn lines_of<'a>(lines: &'a [String], stage: &str) -> Vec<&'a String> {
    lines
        .iter()
        .filter(|l| l.starts_with(&format!("{stage} ")))
        .collect()
}

#[test]
fn edits_rerun_exactly_the_dependent_stages_and_say_why() {
    let dir = temp_dir("edits");
    run_tiny(&dir, &[]);
    assert!(plan_lines(&tiny(), &dir)
        .last()
        .unwrap()
        .contains("all cached"));

    // An analysis setting: only observe and the aggregates rerun, no simulation.
    let m = edited_tiny(&dir, |t| {
        t.replace("wall_band_d = 1.0", "wall_band_d = 1.5")
    });
    let lines = plan_lines(&m, &dir);
    assert_eq!(lines_of(&lines, "pack").len(), 1, "{lines:?}");
    assert_eq!(lines_of(&lines, "shear").len(), 4, "{lines:?}");
    assert_eq!(lines_of(&lines, "observe").len(), 4, "{lines:?}");
    for l in lines_of(&lines, "pack")
        .iter()
        .chain(&lines_of(&lines, "shear"))
    {
        assert!(l.ends_with("cached"), "{l}");
    }
    for l in lines_of(&lines, "observe") {
        assert!(
            l.contains("run: input changed: `analysis.wall_band_d` 1 → 1.5"),
            "{l}"
        );
    }
    // The first upstream whose key moved is named, with its label.
    let fit = &lines_of(&lines, "fit")[0];
    assert!(
        fit.contains("run: input changed: upstream observe mu0.01_I0.15_r0 artifact changed"),
        "{fit}"
    );

    // A μ_p value: its shears rerun, the packing is not rebuilt.
    let m = edited_tiny(&dir, |t| {
        t.replace("mu_p = [0.01, 0.4]", "mu_p = [0.02, 0.4]")
    });
    let lines = plan_lines(&m, &dir);
    assert!(lines_of(&lines, "pack")[0].ends_with("cached"));
    let shear = lines_of(&lines, "shear");
    assert_eq!(
        shear.iter().filter(|l| l.ends_with("cached")).count(),
        2,
        "{shear:?}"
    );
    assert_eq!(
        shear.iter().filter(|l| l.contains("run: new")).count(),
        2,
        "{shear:?}"
    );

    // A new case: only it and the aggregates run.
    let m = edited_tiny(&dir, |t| {
        t.replace(
            "inertial_number = [0.15, 0.3]",
            "inertial_number = [0.15, 0.3, 0.5]",
        )
    });
    let lines = plan_lines(&m, &dir);
    let summary = lines.last().unwrap();
    // 2 new shears + 2 new observes + fit + report.
    assert!(summary.contains("6 to run"), "{summary}");

    // A physics-relevant shared input: the packing changes and everything downstream reruns.
    let m = edited_tiny(&dir, |t| t.replace("base_seed = 1", "base_seed = 2"));
    let lines = plan_lines(&m, &dir);
    assert!(
        lines
            .last()
            .unwrap()
            .contains(&format!("{TINY_NODES} to run")),
        "{lines:?}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}
