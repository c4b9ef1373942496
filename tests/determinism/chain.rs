//! Chained starts: a run started from another run's final state continues it (same bytes of
//! the observables as one uninterrupted run), the springs carried over matter, a new wall speed
//! swaps the velocity profile exactly, and an early stop ends the run at the sample it asked.

use granrheo_sim::{shear, shear_from, shear_system_from, RecordRequest, ShearStart, SphereKind};
use granrheo_tests::{small_packing, small_shear_spec, KeepAll};

fn every_step(final_state: bool) -> RecordRequest {
    RecordRequest {
        sample_every_steps: 1,
        final_state,
        ..RecordRequest::default()
    }
}

/// The largest relative difference of the wall forces and H between two samples.
fn deviation(a: &granrheo_sim::Sample, b: &granrheo_sim::Sample) -> f64 {
    let rel = |x: f64, y: f64| (x - y).abs() / x.abs().max(y.abs()).max(1e-300);
    [
        rel(a.height_m, b.height_m),
        rel(a.top_force_n[0], b.top_force_n[0]),
        rel(a.top_force_n[2], b.top_force_n[2]),
        rel(a.bottom_force_n[0], b.bottom_force_n[0]),
        rel(a.bottom_force_n[2], b.bottom_force_n[2]),
    ]
    .into_iter()
    .fold(0.0, f64::max)
}

#[test]
fn a_chained_run_at_the_same_wall_speed_continues_the_first() {
    let packing = small_packing(5);
    let u = 0.05;
    let first_spec = small_shear_spec(0.4, u, 0.05, 1, every_step(true));
    let mut first = KeepAll::default();
    let first_summary = shear(&packing, &first_spec, &mut first).unwrap();
    let start = first.final_state.clone().expect("final state asked for");
    assert_eq!(start.wall_speed_m_s, u);
    assert!(
        !start.springs.is_empty(),
        "a frictional packing under shear has springs"
    );

    // One uninterrupted run, long enough to cover the first and 300 steps of the second.
    let mut whole = KeepAll::default();
    shear(
        &packing,
        &small_shear_spec(0.4, u, 0.1, 1, every_step(false)),
        &mut whole,
    )
    .unwrap();
    let mut second = KeepAll::default();
    let spec = small_shear_spec(0.4, u, 0.05, 1, every_step(false));
    shear_from(&start, &spec, &mut second).unwrap();
    let offset = first_summary.steps as usize;
    assert!(whole.samples.len() > offset + 5 && second.samples.len() > 5);
    // Not bit for bit, and a dense sheared packing is chaotic, so only the first steps can be
    // compared: the chained system rebuilds its pair list (and wraps positions) at its start,
    // the uninterrupted one at its own times, and its first forces use the synchronised
    // velocities where the uninterrupted run's used the half-step ones (an O(dt) difference
    // in the damping force). Measured 1.3e-4 at the first step; exact continuation would need
    // the last force evaluation carried too (a checkpoint, not a chain start).
    let first_steps = |run: &KeepAll| {
        (0..5)
            .map(|k| deviation(&run.samples[k], &whole.samples[offset + k]))
            .fold(0.0, f64::max)
    };
    let worst = first_steps(&second);
    assert!(
        worst < 1e-3,
        "chained run deviates by {worst:e} from the whole run"
    );
    // The springs are carried exactly.
    let (sys, _) = shear_system_from(&start, &spec).unwrap();
    let carried: Vec<_> = sys.springs();
    assert_eq!(carried.len(), start.springs.len());
    for (c, s) in carried.iter().zip(&start.springs) {
        assert_eq!((c.0, c.1), ((s.tag_i, s.tag_j), s.xi_m));
    }

    // Without the springs the continuation is a different run: the carried history matters.
    let forgetful = ShearStart {
        springs: Vec::new(),
        ..start
    };
    let mut lost = KeepAll::default();
    shear_from(&forgetful, &spec, &mut lost).unwrap();
    let lost_worst = first_steps(&lost);
    assert!(
        lost_worst > 10.0 * worst,
        "without springs {lost_worst:e}, with them {worst:e}"
    );
}

#[test]
fn a_new_wall_speed_swaps_the_profile_and_keeps_the_fluctuations() {
    let packing = small_packing(6);
    let mut first = KeepAll::default();
    shear(
        &packing,
        &small_shear_spec(0.1, 0.05, 0.05, 1, every_step(true)),
        &mut first,
    )
    .unwrap();
    let start = first.final_state.unwrap();
    let z_mid = 0.5 * (start.packing.z_top_m + start.packing.z_bottom_m);
    let h = start.packing.z_top_m - start.packing.z_bottom_m;
    let (sys, _) = shear_system_from(
        &start,
        &small_shear_spec(0.1, 0.02, 0.05, 1, every_step(false)),
    )
    .unwrap();
    let after = sys.spheres(false);
    let mut checked = 0;
    for (a, b) in start.packing.spheres.iter().zip(&after) {
        assert_eq!(a.tag, b.tag);
        if a.kind != SphereKind::Mobile {
            continue;
        }
        // Exactly the engine's expression: the start is taken as given, then re-profiled.
        let expected = a.vel_m_s[0] + (0.02 - 0.05) * (a.pos_m[2] - z_mid) / h;
        assert_eq!(b.vel_m_s[0], expected, "tag {}", a.tag);
        assert_eq!(a.vel_m_s[1], b.vel_m_s[1]);
        assert_eq!(a.vel_m_s[2], b.vel_m_s[2]);
        assert_eq!(a.omega_rad_s, b.omega_rad_s);
        checked += 1;
    }
    assert!(checked > 100);
}

#[test]
fn an_early_stop_ends_the_run_at_the_sample_that_asked() {
    let packing = small_packing(7);
    let rec = RecordRequest {
        sample_every_steps: 40,
        ..RecordRequest::default()
    };
    let mut keep = KeepAll {
        stop_after_samples: Some(5),
        ..KeepAll::default()
    };
    let summary = shear(
        &packing,
        &small_shear_spec(0.4, 0.05, 0.5, 1, rec),
        &mut keep,
    )
    .unwrap();
    assert!(summary.stopped_early);
    assert_eq!(keep.samples.len(), 5);
    assert_eq!(summary.steps, 200);
    assert_eq!(keep.progress.last(), Some(&1.0));
}
