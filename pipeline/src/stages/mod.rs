//! Stage glue between the engine / analysis and the cache: a campaign becomes a [`Dag`] of
//! [`Job`]s (pack → shear → observe per case, then fit and report over the campaign), and
//! [`CampaignRunner`] computes each node from its upstream entries.
//!
//! Node labels: a case id for shear and observe, the case's `pack_label` for a packing (one
//! packing is shared by every case with the same pack spec), the campaign name for fit and
//! report. Keys come from [`crate::key`]; the canonical inputs behind each key are kept
//! (flattened) on the node so that `plan` can say which input changed.

use std::collections::BTreeMap;

use crate::cache::Entry;
use crate::dag::{flatten_canonical, Dag, Node, NodeRunner, RunContext, Stage};
use crate::error::BoxedSource;
use crate::key::{self, StageKey};
use crate::manifest::{Campaign, Case};

pub mod fit;
pub mod observe;
pub mod pack;
pub mod report;
pub mod shear;

/// What computing a node means.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Job {
    /// Pack for the case at this index (any case sharing the pack spec).
    Pack {
        /// Case index in the campaign.
        case: usize,
    },
    /// Shear the case at this index.
    Shear {
        /// Case index.
        case: usize,
    },
    /// Observe the case at this index.
    Observe {
        /// Case index.
        case: usize,
    },
    /// Fit the campaign (deps: every observe node, in case order).
    Fit,
    /// Figures and report (deps: fit, then every observe node, then every shear node).
    Report,
}

/// The canonical inputs of a key as `name → value`, without the header and upstream keys
/// (those are reported as revision bumps and upstream changes).
fn inputs_of(w: &crate::canon::CanonWriter) -> BTreeMap<String, String> {
    let mut m = flatten_canonical(w.as_str());
    m.retain(|k, _| k != "stage" && k != "physics_revision" && !k.starts_with("upstream."));
    m
}

fn node(
    stage: Stage,
    label: String,
    k: StageKey,
    w: &crate::canon::CanonWriter,
    deps: Vec<usize>,
    job: Job,
) -> Node<Job> {
    Node {
        stage,
        label,
        key: k.hex(),
        revision: stage.physics_revision(),
        inputs: inputs_of(w),
        canonical: w.as_str().to_owned(),
        deps,
        job,
    }
}

/// The label of a packing node (shared exactly by the cases with the same packing).
pub fn pack_label(case: &Case) -> String {
    case.pack_label.clone()
}

/// The campaign's DAG: per case pack (shared), shear, observe; then fit and report.
pub fn campaign_dag(campaign: &Campaign) -> Dag<Job> {
    let mut dag = Dag::new(&campaign.name);
    let mut observe_nodes = Vec::new();
    let mut shear_nodes = Vec::new();
    let mut pack_nodes: Vec<usize> = Vec::new();
    let mut observe_keys = Vec::new();
    // Each key is hashed from the canonical inputs already built (key::*_key would build them
    // again); a shared packing is looked up before its node is built.
    for (i, case) in campaign.cases.iter().enumerate() {
        let w = key::pack_inputs(case);
        let pk = key::hash_inputs(Stage::Pack, w.clone());
        let p = match dag.find(Stage::Pack, &pk.hex()) {
            Some(p) => p,
            None => dag.add(node(
                Stage::Pack,
                pack_label(case),
                pk,
                &w,
                vec![],
                Job::Pack { case: i },
            )),
        };
        if !pack_nodes.contains(&p) {
            pack_nodes.push(p);
        }
        let w = key::shear_inputs(case, &pk);
        let sk = key::hash_inputs(Stage::Shear, w.clone());
        let s = dag.add(node(
            Stage::Shear,
            case.id.clone(),
            sk,
            &w,
            vec![p],
            Job::Shear { case: i },
        ));
        let w = key::observe_inputs(campaign, case, &sk);
        let ok = key::hash_inputs(Stage::Observe, w.clone());
        let o = dag.add(node(
            Stage::Observe,
            case.id.clone(),
            ok,
            &w,
            vec![s],
            Job::Observe { case: i },
        ));
        observe_nodes.push(o);
        shear_nodes.push(s);
        observe_keys.push(ok);
    }
    let w = key::fit_inputs(campaign, &observe_keys);
    let fk = key::hash_inputs(Stage::Fit, w.clone());
    let f = dag.add(node(
        Stage::Fit,
        campaign.name.clone(),
        fk,
        &w,
        observe_nodes.clone(),
        Job::Fit,
    ));
    let w = key::report_inputs(campaign, &fk);
    let rk = key::hash_inputs(Stage::Report, w.clone());
    let mut deps = vec![f];
    deps.extend(&observe_nodes);
    deps.extend(&shear_nodes);
    // The fidelity block reads the packings (wall spheres, cell height).
    deps.extend(&pack_nodes);
    dag.add(node(
        Stage::Report,
        campaign.name.clone(),
        rk,
        &w,
        deps,
        Job::Report,
    ));
    dag
}

/// Computes the nodes of one campaign.
pub struct CampaignRunner<'a> {
    /// The campaign.
    pub campaign: &'a Campaign,
    /// Engine threads per shear run (results never depend on it).
    pub threads: usize,
    /// Engine threads per pack run: a campaign's few packings run while nothing else can (every
    /// shear waits for its packing), so they get the cores the shear runs will share.
    pub pack_threads: usize,
}

impl NodeRunner<Job> for CampaignRunner<'_> {
    fn run(
        &self,
        node: &Node<Job>,
        ctx: &RunContext<'_>,
    ) -> Result<BTreeMap<String, String>, BoxedSource> {
        let c = self.campaign;
        match node.job {
            Job::Pack { case } => pack::run(&c.cases[case], self.pack_threads, ctx),
            Job::Shear { case } => shear::run(&c.cases[case], self.threads, ctx),
            Job::Observe { case } => observe::run(c, &c.cases[case], ctx),
            Job::Fit => fit::run(c, ctx),
            Job::Report => report::run(c, ctx),
        }
    }
}

/// The single upstream entry of a per-case node.
pub(crate) fn single_upstream<'a>(ctx: &'a RunContext<'_>) -> &'a Entry {
    &ctx.upstream[0]
}

/// `artifacts.toml` of a campaign: for every case, the cache directories (relative to the
/// results directory) of its pack, shear and observe entries, and those of the fit and
/// report — so that users find a case's Parquet files without this code.
pub fn artifact_index(dag: &Dag<Job>, campaign: &Campaign) -> String {
    use std::fmt::Write as _;
    let dir = |i: usize| {
        format!(
            "{}/{}/{}",
            crate::cache::store::CACHE_DIR,
            dag.nodes[i].stage.name(),
            dag.nodes[i].key
        )
    };
    let mut text = format!(
        "# Cache directories of campaign `{}` (relative to the results directory), written by\n\
         # `granrheo run`. Each holds Parquet files and a meta.toml with their blake3.\n",
        campaign.name
    );
    for (i, n) in dag.nodes.iter().enumerate() {
        match n.job {
            Job::Fit => {
                let _ = writeln!(text, "fit = \"{}\"", dir(i));
            }
            Job::Report => {
                let _ = writeln!(text, "report = \"{}\"", dir(i));
            }
            _ => {}
        }
    }
    for (c, case) in campaign.cases.iter().enumerate() {
        let _ = writeln!(text, "\n[cases.\"{}\"]", case.id);
        let find = |job: Job| dag.nodes.iter().position(|n| n.job == job);
        if let Some(shear) = find(Job::Shear { case: c }) {
            // The pack node may be shared with earlier cases: it is the shear node's upstream.
            let _ = writeln!(text, "pack = \"{}\"", dir(dag.nodes[shear].deps[0]));
            let _ = writeln!(text, "shear = \"{}\"", dir(shear));
        }
        if let Some(observe) = find(Job::Observe { case: c }) {
            let _ = writeln!(text, "observe = \"{}\"", dir(observe));
        }
    }
    text
}
