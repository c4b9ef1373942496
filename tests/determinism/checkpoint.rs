//! Checkpoint and resume at the engine: a run restored from the checkpoint it handed its
//! recorder after sample k goes on bit for bit as the run that never stopped (every later
//! sample, snapshot, the final state and the summary), at any thread count, and a checkpoint
//! of another system is refused.

use granrheo_sim::{
    resume_shear, shear_from, shear_system_from, RecordRequest, Recorder, Sample, ShearStart,
    SimError, Snapshot, SystemCheckpoint,
};
use granrheo_tests::{small_packing, small_shear_spec, KeepAll};

/// Keeps everything and the checkpoints asked for after the samples in `at`.
#[derive(Default)]
struct Checkpointing {
    keep: KeepAll,
    at: Vec<usize>,
    taken: Vec<(usize, SystemCheckpoint)>,
}

impl Recorder for Checkpointing {
    fn on_sample(&mut self, sample: &Sample) {
        self.keep.on_sample(sample);
    }
    fn on_snapshot(&mut self, snapshot: &Snapshot) {
        self.keep.on_snapshot(snapshot);
    }
    fn on_final_state(&mut self, state: &ShearStart) {
        self.keep.on_final_state(state);
    }
    fn checkpoint_due(&mut self, _strain: f64) -> bool {
        self.at.contains(&self.keep.samples.len())
    }
    fn on_checkpoint(&mut self, checkpoint: &SystemCheckpoint) {
        self.taken
            .push((self.keep.samples.len(), checkpoint.clone()));
    }
}

fn record() -> RecordRequest {
    RecordRequest {
        sample_every_steps: 7,
        snapshot_every_steps: 50,
        snapshot_particles: true,
        snapshot_contacts: true,
        final_state: true,
        ..RecordRequest::default()
    }
}

/// The recorder as it was right after sample `n` of `whole` (what the pipeline reloads).
fn recorded_up_to(whole: &KeepAll, n: usize) -> KeepAll {
    let step = whole.samples[n - 1].step;
    KeepAll {
        samples: whole.samples[..n].to_vec(),
        snapshots: whole
            .snapshots
            .iter()
            .filter(|s| s.step <= step)
            .cloned()
            .collect(),
        ..KeepAll::default()
    }
}

#[test]
fn a_run_resumed_from_its_checkpoint_is_the_run_never_stopped() {
    let packing = small_packing(11);
    let start = ShearStart::from_packing(packing);
    let spec = small_shear_spec(0.4, 0.05, 0.08, 1, record());
    let mut whole = Checkpointing {
        at: vec![3, 40, 41],
        ..Checkpointing::default()
    };
    let summary = shear_from(&start, &spec, &mut whole).unwrap();
    assert_eq!(whole.taken.len(), 3);
    let n_samples = whole.keep.samples.len();
    assert!(n_samples > 60 && whole.keep.snapshots.len() > 4);
    for (n, checkpoint) in &whole.taken {
        // The resumed run crosses pair-list rebuilds (and the springs' carry-over).
        assert!(
            summary.neighbour_rebuilds > checkpoint.rebuilds,
            "{} rebuilds in all, {} by sample {n}",
            summary.neighbour_rebuilds,
            checkpoint.rebuilds
        );
        for threads in [1, 2] {
            let spec = small_shear_spec(0.4, 0.05, 0.08, threads, record());
            let mut resumed = recorded_up_to(&whole.keep, *n);
            let s = resume_shear(&start, &spec, &mut resumed, checkpoint).unwrap();
            assert_eq!(s, summary, "summary after resuming at sample {n}");
            assert_eq!(
                resumed.samples, whole.keep.samples,
                "samples after resuming at sample {n} on {threads} thread(s)"
            );
            assert_eq!(resumed.snapshots, whole.keep.snapshots);
            assert_eq!(resumed.final_state, whole.keep.final_state);
        }
    }
}

#[test]
fn a_checkpoint_of_another_system_or_past_the_end_is_refused() {
    let start = ShearStart::from_packing(small_packing(11));
    let spec = small_shear_spec(0.4, 0.05, 0.02, 1, record());
    let mut run = Checkpointing {
        at: vec![2],
        ..Checkpointing::default()
    };
    shear_from(&start, &spec, &mut run).unwrap();
    let (_, checkpoint) = run.taken.pop().unwrap();
    let other = ShearStart::from_packing(small_packing(12));
    let e = resume_shear(&other, &spec, &mut KeepAll::default(), &checkpoint).unwrap_err();
    assert!(
        matches!(&e, SimError::InvalidCheckpoint { reason } if reason.contains("other spheres")),
        "{e}"
    );
    let mut cut = checkpoint.clone();
    cut.force_torque.pop();
    let e = resume_shear(&start, &spec, &mut KeepAll::default(), &cut).unwrap_err();
    assert!(e.to_string().contains("per-sphere arrays"), "{e}");
    let (mut sys, total) = shear_system_from(&start, &spec).unwrap();
    let mut late = checkpoint.clone();
    late.step = total;
    let e = resume_shear(&start, &spec, &mut KeepAll::default(), &late).unwrap_err();
    assert!(
        e.to_string()
            .contains(&format!("of a run of {total} steps")),
        "{e}"
    );
    // A refused restore changes nothing.
    let before = sys.state_bytes();
    assert!(sys.restore(&cut).is_err());
    assert_eq!(sys.state_bytes(), before);
}
