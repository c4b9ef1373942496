//! Progress display (indicatif): a campaign bar (work done of the work to run, in
//! particle-steps, so that its ETA weighs a node at I = 0.005 sixty times one at I = 0.3) and
//! one bar per running shear case (strain reached). Bars draw on stderr only when it is a
//! terminal and `--quiet` is off; a one-line summary per finished node is printed on stderr
//! either way unless `--quiet` (through `suspend`, so lines and bars never interleave).

use std::collections::BTreeMap;
use std::io::IsTerminal;
use std::sync::Mutex;
use std::time::Duration;

use indicatif::{MultiProgress, ProgressBar, ProgressDrawTarget, ProgressStyle};

use crate::cache::Entry;
use crate::dag::{ExecObserver, NodeOutcome, Stage};
use crate::error::short_key;

/// Resolution of per-case bars (positions per unit fraction).
const CASE_BAR_STEPS: u64 = 1000;

/// The weight, in particle-steps, of a node that steps no engine (observe, fit, report): about
/// what a fraction of a second of engine work costs, so that they move the bar a little.
pub const NON_ENGINE_WEIGHT: u64 = 1_000_000;

/// Work done so far: finished nodes in full, running ones by their reported fraction.
#[derive(Default)]
struct Done {
    finished: u64,
    running: BTreeMap<usize, u64>,
    nodes: usize,
}

/// The progress display of one `run`.
pub struct Progress {
    multi: MultiProgress,
    campaign: ProgressBar,
    cases: Mutex<BTreeMap<usize, ProgressBar>>,
    weights: Vec<u64>,
    done: Mutex<Done>,
    to_run: usize,
    quiet: bool,
    bars: bool,
    case_style: ProgressStyle,
}

impl Progress {
    /// A display for a run in which node `i` weighs `weights[i]` particle-steps (0 for a
    /// cached node; see [`NON_ENGINE_WEIGHT`]). Bars only on a terminal.
    pub fn new(weights: Vec<u64>, quiet: bool) -> Self {
        let bars = !quiet && std::io::stderr().is_terminal() && std::env::var_os("CI").is_none();
        let target = if bars {
            ProgressDrawTarget::stderr()
        } else {
            ProgressDrawTarget::hidden()
        };
        let multi = MultiProgress::with_draw_target(target);
        let total: u64 = weights.iter().fold(0, |a, &w| a.saturating_add(w));
        let to_run = weights.iter().filter(|&&w| w > 0).count();
        let campaign = multi.add(ProgressBar::new(total.max(1)));
        campaign.set_style(
            ProgressStyle::with_template(
                "{prefix:>8} [{bar:30}] {percent:>3}% of the work  {msg}  ETA {eta}",
            )
            .expect("valid template")
            .progress_chars("=> "),
        );
        campaign.set_prefix("campaign");
        if bars {
            campaign.enable_steady_tick(Duration::from_millis(200));
        }
        let case_style =
            ProgressStyle::with_template("{prefix:>8} [{bar:30}] {percent:>3}% of strain  {msg}")
                .expect("valid template")
                .progress_chars("=> ");
        Self {
            multi,
            campaign,
            cases: Mutex::new(BTreeMap::new()),
            weights,
            done: Mutex::new(Done::default()),
            to_run,
            quiet,
            bars,
            case_style,
        }
    }

    /// Prints one line on stderr without tearing the bars (nothing with `--quiet`).
    pub fn line(&self, text: &str) {
        if self.quiet {
            return;
        }
        if self.bars {
            self.multi.suspend(|| eprintln!("{text}"));
        } else {
            eprintln!("{text}");
        }
    }

    fn weight(&self, index: usize) -> u64 {
        self.weights.get(index).copied().unwrap_or(0)
    }

    /// Moves the campaign bar to the work done; `update` changes the tally first.
    fn advance(&self, update: impl FnOnce(&mut Done)) {
        let mut done = self.done.lock().expect("progress lock");
        update(&mut done);
        let position = done
            .running
            .values()
            .fold(done.finished, |a, &w| a.saturating_add(w));
        self.campaign.set_position(position);
        self.campaign
            .set_message(format!("{}/{} nodes", done.nodes, self.to_run));
    }

    /// A node ended: its whole weight counts as done.
    fn node_done(&self, index: usize) {
        let w = self.weight(index);
        self.advance(|d| {
            d.running.remove(&index);
            d.finished = d.finished.saturating_add(w);
            d.nodes += 1;
        });
    }

    /// Removes the bars.
    pub fn finish(&self) {
        self.campaign.finish_and_clear();
        for (_, bar) in std::mem::take(&mut *self.cases.lock().expect("progress lock")) {
            bar.finish_and_clear();
        }
    }
}

/// One-line description of a finished node's summary (`name = value` pairs of `meta.toml`).
fn summary_text(entry: Option<&Entry>) -> String {
    let Some(entry) = entry else {
        return String::new();
    };
    let parts: Vec<String> = entry
        .meta
        .summary
        .iter()
        .map(|(k, v)| format!("{k}={v}"))
        .collect();
    if parts.is_empty() {
        String::new()
    } else {
        format!("  [{}]", parts.join(", "))
    }
}

impl ExecObserver for Progress {
    fn started(&self, index: usize, stage: Stage, label: &str) {
        if stage == Stage::Shear && self.bars {
            let bar = self.multi.add(ProgressBar::new(CASE_BAR_STEPS));
            bar.set_style(self.case_style.clone());
            bar.set_prefix("shear");
            bar.set_message(label.to_string());
            self.cases.lock().expect("progress lock").insert(index, bar);
        }
    }

    fn progress(&self, index: usize, fraction: f64) {
        let part = (fraction.clamp(0.0, 1.0) * self.weight(index) as f64) as u64;
        self.advance(|d| {
            d.running.insert(index, part);
        });
        if let Some(bar) = self.cases.lock().expect("progress lock").get(&index) {
            bar.set_position((fraction.clamp(0.0, 1.0) * CASE_BAR_STEPS as f64) as u64);
        }
    }

    fn finished(
        &self,
        index: usize,
        stage: Stage,
        label: &str,
        key: &str,
        outcome: &NodeOutcome,
        entry: Option<&Entry>,
    ) {
        if let Some(bar) = self.cases.lock().expect("progress lock").remove(&index) {
            bar.finish_and_clear();
            self.multi.remove(&bar);
        }
        let key = short_key(key);
        let text = match outcome {
            NodeOutcome::Cached => return,
            NodeOutcome::Computed { wall_s } => {
                self.node_done(index);
                format!(
                    "{stage:>7} {label}: computed in {wall_s:.2} s (key {key}){}",
                    summary_text(entry)
                )
            }
            NodeOutcome::CachedByOther => {
                self.node_done(index);
                format!("{stage:>7} {label}: computed by another process (key {key})")
            }
            NodeOutcome::Failed(e) => {
                self.node_done(index);
                format!("{stage:>7} {label}: FAILED: {e}")
            }
            NodeOutcome::Skipped { .. } => {
                self.node_done(index);
                format!("{stage:>7} {label}: skipped (an upstream node failed)")
            }
        };
        self.line(&text);
    }

    fn busy_elsewhere(&self, _index: usize, _pid: u32) {}

    fn note(&self, _index: usize, stage: Stage, label: &str, text: &str) {
        self.line(&format!("{stage:>7} {label}: {text}"));
    }

    fn halted(&self, _index: usize, error: &crate::error::Error) {
        // Said even under --quiet: the run is cut short.
        eprintln!(
            "stopping: the cache could not be written ({error}); no new node will start, the nodes already running finish"
        );
    }
}
