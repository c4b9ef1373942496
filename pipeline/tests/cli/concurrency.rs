//! Two `granrheo run` processes on one results directory.

use std::collections::BTreeSet;

use super::support::*;

#[test]
fn two_processes_share_the_work_and_never_compute_a_key_twice() {
    let dir = temp_dir("two");
    let spawn = || {
        granrheo()
            .args([
                "run",
                tiny().to_str().unwrap(),
                "--results",
                dir.to_str().unwrap(),
                "-j",
                "2",
            ])
            .stderr(std::process::Stdio::piped())
            .stdout(std::process::Stdio::piped())
            .spawn()
            .unwrap()
    };
    let (a, b) = (spawn(), spawn());
    let (a, b) = (a.wait_with_output().unwrap(), b.wait_with_output().unwrap());
    assert!(a.status.success(), "{}", text(&a));
    assert!(b.status.success(), "{}", text(&b));
    let mut all = computed_nodes(&a);
    all.extend(computed_nodes(&b));
    let unique: BTreeSet<_> = all.iter().cloned().collect();
    assert_eq!(
        unique.len(),
        all.len(),
        "a key was computed twice:\n{}\n{}",
        text(&a),
        text(&b)
    );
    assert_eq!(all.len(), TINY_NODES, "{}\n{}", text(&a), text(&b));
    assert_eq!(
        run(&["verify", "--results", dir.to_str().unwrap()])
            .status
            .code(),
        Some(0)
    );
    assert_eq!(&artifact_digests(&dir), reference_digests());
    std::fs::remove_dir_all(&dir).unwrap();
}
