//! Bitwise determinism of the engine: the full state (positions, velocities, spins, wall,
//! tangential springs) hashed with blake3 every K steps is the same at 1 and 2 threads and on
//! a rerun; recording (which splits the fused half kicks) does not change the trajectory; the
//! shear stage's samples and snapshots are identical at 1 and 2 threads.

use granrheo_sim::{pack, shear, shear_system, Packing, RecordRequest};
use granrheo_tests::{small_pack_spec, small_packing, small_shear_spec, KeepAll};

const K: u64 = 500;
const STEPS: u64 = 12_000;

fn hash_trace(packing: &Packing, threads: usize) -> (Vec<[u8; 32]>, u64) {
    let (trace, min_contacts, rebuilds) = hash_trace_for(packing, threads, STEPS);
    assert!(rebuilds > 5, "rebuilds must be exercised");
    (trace, min_contacts)
}

/// State hashes every K steps up to `steps`, the fewest contacts seen, and the neighbour
/// rebuilds done.
fn hash_trace_for(packing: &Packing, threads: usize, steps: u64) -> (Vec<[u8; 32]>, u64, u64) {
    let spec = small_shear_spec(0.4, 0.1, 10.0, threads, RecordRequest::default());
    let (mut sys, total) = shear_system(packing, &spec).unwrap();
    assert!(total > steps);
    let mut trace = Vec::new();
    let mut min_contacts = u64::MAX;
    while sys.step_index() < steps {
        sys.advance(K).unwrap();
        trace.push(*blake3::hash(&sys.state_bytes()).as_bytes());
        min_contacts = min_contacts.min(sys.contact_stats().0);
    }
    assert!(
        !sys.springs().is_empty(),
        "tangential history must be exercised"
    );
    (trace, min_contacts, sys.neighbour_rebuilds())
}

#[test]
fn state_hashes_agree_for_one_and_two_threads_and_on_rerun() {
    let packing = pack(&small_pack_spec(250, 15e-3, 12e-3, 0.4, 31, 1)).unwrap();
    let (one, contacts) = hash_trace(&packing, 1);
    assert!(
        contacts >= 200,
        "want hundreds of contacts, have {contacts}"
    );
    let (two, _) = hash_trace(&packing, 2);
    let (again, _) = hash_trace(&packing, 1);
    assert_eq!(one.len() as u64, STEPS / K);
    for k in 0..one.len() {
        assert_eq!(
            one[k],
            two[k],
            "1 vs 2 threads differ at step {}",
            (k as u64 + 1) * K
        );
        assert_eq!(
            one[k],
            again[k],
            "rerun differs at step {}",
            (k as u64 + 1) * K
        );
    }
    // The trace is not trivially constant.
    assert_ne!(one[0], one[one.len() - 1]);
}

/// More domains than two: small domains (≈ 60 spheres at 7 threads) have cross pairs that skip
/// whole domains and spheres with several incoming domains; a pool of 7 members on 2 cores
/// also exercises stealing and the run-alone fallback.
#[test]
fn many_thread_domains_give_the_one_thread_bytes() {
    let packing = pack(&small_pack_spec(250, 15e-3, 12e-3, 0.4, 31, 1)).unwrap();
    let steps = 3 * K;
    let (one, _, rebuilds) = hash_trace_for(&packing, 1, steps);
    assert!(rebuilds >= 1, "a rebuild (new domains) must be exercised");
    for threads in [3, 7] {
        let (many, _, _) = hash_trace_for(&packing, threads, steps);
        assert_eq!(one, many, "1 vs {threads} threads differ");
    }
}

#[test]
fn recording_does_not_perturb_the_trajectory() {
    let packing = small_packing(32);
    let run = |sample_every: u64| {
        let rec = RecordRequest {
            sample_every_steps: sample_every,
            bulk_stress: true,
            snapshot_every_steps: 4000,
            snapshot_particles: true,
            snapshot_contacts: true,
            final_state: false,
        };
        let spec = small_shear_spec(0.4, 0.1, 0.3, 1, rec);
        let mut keep = KeepAll::default();
        shear(&packing, &spec, &mut keep).unwrap();
        keep
    };
    let dense = run(1);
    let sparse = run(4000);
    assert_eq!(dense.snapshots, sparse.snapshots);
    assert!(!dense.snapshots.is_empty() && !dense.snapshots[0].contacts.is_empty());
    let every_4000: Vec<_> = dense
        .samples
        .iter()
        .filter(|s| s.step % 4000 == 0)
        .cloned()
        .collect();
    assert_eq!(every_4000, sparse.samples);
}

#[test]
fn shear_records_are_identical_at_one_and_two_threads() {
    let packing = small_packing(33);
    let run = |threads: usize| {
        let rec = RecordRequest {
            sample_every_steps: 100,
            bulk_stress: true,
            snapshot_every_steps: 2000,
            snapshot_particles: true,
            snapshot_contacts: true,
            final_state: false,
        };
        let spec = small_shear_spec(0.0, 0.1, 0.3, threads, rec);
        let mut keep = KeepAll::default();
        let summary = shear(&packing, &spec, &mut keep).unwrap();
        (summary, keep.samples, keep.snapshots)
    };
    let a = run(1);
    let b = run(2);
    assert_eq!(a.0, b.0);
    assert_eq!(a.1, b.1);
    assert_eq!(a.2, b.2);
}

/// The packing (whose approach phase steps with `advance_each`, one pool for the whole loop) is
/// the same at 1 and 2 threads, and `advance_each` is bitwise `advance(1)` in a loop.
#[test]
fn packing_and_advance_each_are_the_one_thread_bytes() {
    let one = pack(&small_pack_spec(150, 12e-3, 11e-3, 0.4, 3, 1)).expect("pack");
    let two = pack(&small_pack_spec(150, 12e-3, 11e-3, 0.4, 3, 2)).expect("pack");
    assert_eq!(one.spheres, two.spheres);
    assert_eq!(one.steps, two.steps);
    let spec = small_shear_spec(0.4, 0.1, 1.0, 2, RecordRequest::default());
    let (mut a, _) = shear_system(&one, &spec).unwrap();
    let (mut b, _) = shear_system(&one, &spec).unwrap();
    for _ in 0..300 {
        a.advance(1).unwrap();
    }
    let mut left = 300;
    let taken = b
        .advance_each(|_| {
            left -= 1;
            Ok(left > 0)
        })
        .unwrap();
    assert_eq!(taken, 300);
    assert_eq!(a.spheres(false), b.spheres(false));
}

/// A FIRE-settled packing (global sums, halts and step changes between steps) is the same at
/// 1 and 2 threads.
#[test]
fn fire_packing_is_the_one_thread_bytes() {
    let spec = |threads| {
        let mut s = small_pack_spec(1200, 30e-3, 28e-3, 0.0, 6, threads);
        s.settle = granrheo_sim::SettleDynamics::Fire;
        s
    };
    let one = pack(&spec(1)).expect("pack");
    let two = pack(&spec(2)).expect("pack");
    assert_eq!(one.spheres, two.spheres);
    assert_eq!((one.steps, one.z_top_m), (two.steps, two.z_top_m));
}

/// Small runs get fewer engine threads than asked for (never a result change): one per
/// `MIN_SPHERES_PER_THREAD` spheres, at least one.
#[test]
fn small_runs_get_at_most_one_thread_per_thousand_spheres() {
    use granrheo_sim::parallel::{threads_for, MIN_SPHERES_PER_THREAD};
    assert_eq!(MIN_SPHERES_PER_THREAD, 1000);
    let per = MIN_SPHERES_PER_THREAD;
    assert_eq!(threads_for(2, 278, per), 1);
    assert_eq!(threads_for(2, 850, per), 1);
    assert_eq!(threads_for(2, 2544, per), 2);
    assert_eq!(threads_for(8, 2544, per), 2);
    assert_eq!(threads_for(1, 100_000, per), 1);
    assert_eq!(threads_for(4, 0, per), 1);
}

/// A checkpoint taken some steps after a restore holds the bytes of the run that never
/// stopped, at one thread and at two: every pair's output, a separated pair's last force
/// fields included (they survive in the per-pair array until the next rebuild, and the
/// two-thread pass must carry them through its cross-pair arrays).
#[test]
fn checkpoints_after_a_restore_are_the_same_at_one_and_two_threads() {
    let packing = pack(&small_pack_spec(250, 15e-3, 12e-3, 0.4, 31, 1)).unwrap();
    // Saved at several steps, compared 40 steps later (before the next rebuild, which
    // clears every output).
    let run = |threads: usize, at: u64| {
        let spec = small_shear_spec(0.4, 0.1, 10.0, threads, RecordRequest::default());
        let (mut whole, _) = shear_system(&packing, &spec).unwrap();
        whole.advance(at).unwrap();
        let saved = whole.checkpoint();
        whole.advance(40).unwrap();
        let (mut resumed, _) = shear_system(&packing, &spec).unwrap();
        resumed.restore(&saved).unwrap();
        resumed.advance(40).unwrap();
        (whole.checkpoint(), resumed.checkpoint())
    };
    for at in [600, 1200, 1800, 2400] {
        let (one_whole, one_resumed) = run(1, at);
        let (two_whole, two_resumed) = run(2, at);
        assert!(
            one_whole == one_resumed,
            "one thread: resumed at {at} differs"
        );
        assert!(
            two_whole == one_whole,
            "two threads differ from one at {at}"
        );
        assert!(
            two_resumed == one_whole,
            "two threads, resumed at {at}, differ from one"
        );
    }
}
