//! Run time against error: a campaign that sweeps the dt fraction gets
//! `report/cost_vs_error.{md,csv,svg}` beside its report (the finest dt as the reference, one
//! row per setting, a recommendation per error budget), outside the checksum record of the
//! export; a campaign without a numerics sweep gets none.

use super::support::*;

#[test]
fn a_dt_sweep_reports_its_run_time_against_error() {
    let m = temp_dir("cost-manifest");
    let manifest = edited_tiny(&m, |t| {
        t.replace("dt_fraction = 0.2 ", "# dt swept below ")
            .replace(
                "base_seed = 1\n",
                "base_seed = 1\ndt_fraction = [0.1, 0.2]\n",
            )
    });
    let results = temp_dir("cost");
    let said = run_to_end(&manifest, &results, &[]);
    assert!(said.contains("run time against error: "), "{said}");
    let report = results.join("tiny/report");
    let md = std::fs::read_to_string(report.join("cost_vs_error.md")).unwrap();
    assert!(
        md.contains("| κ = 1e3, dt = 0.1 t_R (reference)")
            && md.contains("| κ = 1e3, dt = 0.2 t_R"),
        "{md}"
    );
    assert_eq!(md.matches("- within ").count(), 3, "{md}");
    let csv = std::fs::read_to_string(report.join("cost_vs_error.csv")).unwrap();
    assert_eq!(csv.lines().count(), 3, "{csv}");
    let svg = std::fs::read_to_string(report.join("cost_vs_error.svg")).unwrap();
    // A whole SVG document whose legend names the four observables and the front.
    assert!(
        svg.starts_with("<?xml version=\"1.0\"")
            && svg.contains("\n<svg xmlns=\"http://www.w3.org/2000/svg\"")
            && svg.trim_end().ends_with("</svg>"),
        "{svg}"
    );
    for label in [
        "μ_eff",
        "φ_s",
        "Z_c",
        "Θ",
        "Pareto front (worst observable)",
    ] {
        assert!(svg.contains(label), "{label} missing: {svg}");
    }
    // Measured times stay out of the export's checksum record: verify passes, and the record
    // does not name the files.
    let record = std::fs::read_to_string(results.join("tiny/export.toml")).unwrap();
    assert!(!record.contains("cost_vs_error"), "{record}");
    let v = run(&["verify", "--results", results.to_str().unwrap()]);
    assert_eq!(v.status.code(), Some(0), "{}", text(&v));

    // The plain tiny campaign (one setting) has no such files.
    let plain = temp_dir("cost-plain");
    run_tiny(&plain, &["--quiet"]);
    assert!(!plain.join("tiny/report/cost_vs_error.md").exists());
    for d in [m, results, plain] {
        std::fs::remove_dir_all(&d).unwrap();
    }
}
