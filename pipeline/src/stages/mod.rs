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
use crate::dag::{Dag, Node, NodeRunner, RunContext, Stage};
use crate::error::BoxedSource;
use crate::key::{self, StageKey};
use crate::manifest::{Campaign, Case, CaseStart};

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
        inputs: crate::dag::key_inputs(w.as_str()),
        canonical: w.as_str().to_owned(),
        deps,
        job,
    }
}

/// The label of a packing node (shared exactly by the cases with the same packing).
pub fn pack_label(case: &Case) -> String {
    case.pack_label.clone()
}

/// The case indices with every chained case after its upstream (otherwise case order).
fn chain_order(campaign: &Campaign) -> Vec<usize> {
    let n = campaign.cases.len();
    let mut done = vec![false; n];
    let mut order = Vec::with_capacity(n);
    for i in 0..n {
        // Walk up the chain to its first case not yet placed, then place downwards.
        let mut pending = Vec::new();
        let mut at = i;
        while !done[at] {
            pending.push(at);
            match campaign.cases[at].start {
                CaseStart::Chain { upstream } => at = upstream,
                CaseStart::Packing => break,
            }
        }
        for &c in pending.iter().rev() {
            if !done[c] {
                done[c] = true;
                order.push(c);
            }
        }
    }
    order
}

/// The campaign's DAG: per case pack (shared), shear, observe; then fit and report. A chained
/// case's shear node also depends on its upstream case's shear node (its start).
pub fn campaign_dag(campaign: &Campaign) -> Dag<Job> {
    let mut dag = Dag::new(&campaign.name);
    let n = campaign.cases.len();
    let mut shear_of: Vec<Option<(usize, StageKey)>> = vec![None; n];
    let mut observe_of: Vec<Option<(usize, StageKey)>> = vec![None; n];
    let mut pack_nodes: Vec<usize> = Vec::new();
    // Each key is hashed from the canonical inputs already built (key::*_key would build them
    // again); a shared packing is looked up before its node is built.
    for i in chain_order(campaign) {
        let case = &campaign.cases[i];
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
        let chain = match case.start {
            CaseStart::Packing => None,
            CaseStart::Chain { upstream } => shear_of[upstream],
        };
        let w = key::shear_inputs(case, &pk, chain.as_ref().map(|(_, k)| k));
        let sk = key::hash_inputs(Stage::Shear, w.clone());
        let mut deps = vec![p];
        deps.extend(chain.map(|(s, _)| s));
        let s = dag.add(node(
            Stage::Shear,
            case.id.clone(),
            sk,
            &w,
            deps,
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
        shear_of[i] = Some((s, sk));
        observe_of[i] = Some((o, ok));
    }
    // Fit and report read the cases in case order.
    let placed = |v: Vec<Option<(usize, StageKey)>>| -> Vec<(usize, StageKey)> {
        v.into_iter()
            .map(|x| x.expect("chain_order places every case"))
            .collect()
    };
    let (shear_nodes, _): (Vec<usize>, Vec<StageKey>) = placed(shear_of).into_iter().unzip();
    let (observe_nodes, observe_keys): (Vec<usize>, Vec<StageKey>) =
        placed(observe_of).into_iter().unzip();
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
    /// Fewest spheres per engine thread (`granrheo_sim::parallel::threads_for`).
    pub spheres_per_thread: usize,
}

impl<'a> CampaignRunner<'a> {
    /// `threads` engine threads per pack and shear run, at most one per
    /// [`granrheo_sim::parallel::MIN_SPHERES_PER_THREAD`] spheres.
    pub fn new(campaign: &'a Campaign, threads: usize) -> Self {
        CampaignRunner {
            campaign,
            threads,
            pack_threads: threads,
            spheres_per_thread: granrheo_sim::parallel::MIN_SPHERES_PER_THREAD,
        }
    }
}

/// The engine threads a pack or shear run asks for, and the fewest spheres worth a thread.
#[derive(Clone, Copy, Debug)]
pub struct EngineThreads {
    /// Threads asked for.
    pub requested: usize,
    /// Fewest spheres per thread.
    pub spheres_per_thread: usize,
}

impl EngineThreads {
    /// The threads a run of `spheres` spheres gets.
    pub fn for_spheres(self, spheres: usize) -> usize {
        granrheo_sim::parallel::threads_for(self.requested, spheres, self.spheres_per_thread)
    }
}

impl NodeRunner<Job> for CampaignRunner<'_> {
    fn run(
        &self,
        node: &Node<Job>,
        ctx: &RunContext<'_>,
    ) -> Result<BTreeMap<String, String>, BoxedSource> {
        let c = self.campaign;
        let threads = |requested| EngineThreads {
            requested,
            spheres_per_thread: self.spheres_per_thread,
        };
        match node.job {
            Job::Pack { case } => pack::run(&c.cases[case], threads(self.pack_threads), ctx),
            Job::Shear { case } => shear::run(&c.cases[case], threads(self.threads), ctx),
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
