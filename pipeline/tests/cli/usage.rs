//! Exit codes and messages scripts rely on; reproduce-paper's output.

use super::support::*;

#[test]
fn usage_and_input_errors_exit_2_with_a_message() {
    let o = run(&["run"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("missing MANIFEST"));
    let o = run(&["frobnicate"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("unknown command `frobnicate`"));
    let o = run(&["verify", "--results", "/nonexistent/granrheo/results"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    let o = run(&["run", "/nonexistent/manifest.toml"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(String::from_utf8_lossy(&o.stderr).contains("/nonexistent/manifest.toml"));
}

#[test]
fn plan_on_a_manifest_with_an_unknown_key_names_the_key() {
    let dir = temp_dir("unknown");
    let m = edited_tiny(&dir, |t| {
        t.replace("[numerics]\n", "[numerics]\nfrobnication_level = 3\n")
    });
    let o = run(&["plan", m.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("frobnication_level"),
        "{}",
        text(&o)
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn reproduce_paper_writes_the_report_and_prints_where_and_a_table() {
    let dir = temp_dir("repro");
    let o = run(&[
        "reproduce-paper",
        tiny().to_str().unwrap(),
        "--results",
        dir.to_str().unwrap(),
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(
        o.stderr.is_empty(),
        "--quiet prints nothing on stderr: {}",
        text(&o)
    );
    let stdout = String::from_utf8_lossy(&o.stdout);
    let report = dir.join("tiny/report");
    assert!(
        stdout.contains(&report.join("index.html").display().to_string()),
        "{stdout}"
    );
    for f in ["index.html", "report.md", "fits.toml"] {
        assert!(report.join(f).is_file(), "{f}");
    }
    let svgs = std::fs::read_dir(&report)
        .unwrap()
        .filter(|e| {
            e.as_ref()
                .unwrap()
                .path()
                .extension()
                .is_some_and(|x| x == "svg")
        })
        .count();
    assert!(svgs >= 10, "{svgs} figures");
    // The campaign's tables sit beside the report for users.
    assert!(dir.join("tiny/observed.parquet").is_file());
    assert!(dir.join("tiny/fits.parquet").is_file());
    // artifacts.toml points at each case's cache directories.
    let index = std::fs::read_to_string(dir.join("tiny/artifacts.toml")).unwrap();
    let start = index.find("[cases.\"mu0.4_I0.3_r0\"]").expect("case table");
    let shear = index[start..]
        .lines()
        .find(|l| l.starts_with("shear = "))
        .unwrap();
    let shear_dir = dir.join(shear.trim_start_matches("shear = ").trim_matches('"'));
    assert!(
        shear_dir.join("timeseries.parquet").is_file(),
        "{}",
        shear_dir.display()
    );
    std::fs::remove_dir_all(&dir).unwrap();
}
