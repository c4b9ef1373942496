//! The campaign DAG built from the smoke manifest: one shared packing, per-case shear and
//! observe, fit and report over all cases; topological order; and which keys an edit moves.
//! (Key values themselves are pinned by the manifests tests; this checks the graph.)

use std::path::Path;

use granrheo_pipeline::dag::Stage;
use granrheo_pipeline::manifest::parse_campaign;
use granrheo_pipeline::stages::{campaign_dag, Job};

fn smoke_text() -> String {
    std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("../manifests/smoke.toml"))
        .unwrap()
}

#[test]
fn smoke_dag_shares_one_packing_and_orders_every_dependency_first() {
    let campaign = parse_campaign(&smoke_text(), Path::new("smoke.toml")).unwrap();
    let n = campaign.cases.len();
    let dag = campaign_dag(&campaign);
    let count = |s: Stage| dag.nodes.iter().filter(|x| x.stage == s).count();
    assert_eq!(count(Stage::Pack), 1, "one σ_n, one replica: one packing");
    assert_eq!(count(Stage::Shear), n);
    assert_eq!(count(Stage::Observe), n);
    assert_eq!((count(Stage::Fit), count(Stage::Report)), (1, 1));
    for (i, node) in dag.nodes.iter().enumerate() {
        assert!(
            node.deps.iter().all(|&d| d < i),
            "node {i} depends on a later node"
        );
        assert_eq!(node.key.len(), 64);
        assert!(
            !node.inputs.is_empty(),
            "{} {} has no recorded inputs",
            node.stage,
            node.label
        );
        assert!(
            node.inputs.keys().all(|k| !k.starts_with("upstream.")),
            "upstream keys are reported separately"
        );
    }
    let fit = dag.nodes.iter().find(|x| x.job == Job::Fit).unwrap();
    assert_eq!(fit.deps.len(), n);
    assert!(fit
        .deps
        .iter()
        .all(|&d| dag.nodes[d].stage == Stage::Observe));
    let mut keys: Vec<&str> = dag.nodes.iter().map(|x| x.key.as_str()).collect();
    keys.sort_unstable();
    keys.dedup();
    assert_eq!(keys.len(), dag.nodes.len(), "every node has its own key");
}

#[test]
fn an_analysis_edit_moves_only_observe_and_downstream_keys() {
    let text = smoke_text();
    let a = campaign_dag(&parse_campaign(&text, Path::new("smoke.toml")).unwrap());
    let edited = text.replace("profile_bin_d = 0.5", "profile_bin_d = 0.25");
    assert_ne!(edited, text);
    let b = campaign_dag(&parse_campaign(&edited, Path::new("smoke.toml")).unwrap());
    assert_eq!(a.nodes.len(), b.nodes.len());
    for (x, y) in a.nodes.iter().zip(&b.nodes) {
        let same = x.key == y.key;
        match x.stage {
            Stage::Pack | Stage::Shear => assert!(same, "{} {} moved", x.stage, x.label),
            _ => assert!(!same, "{} {} did not move", x.stage, x.label),
        }
        if x.stage == Stage::Observe {
            assert_eq!(
                x.inputs.get("analysis.profile_bin_d").map(String::as_str),
                Some("0.5")
            );
            assert_eq!(
                y.inputs.get("analysis.profile_bin_d").map(String::as_str),
                Some("0.25")
            );
        }
    }
}
