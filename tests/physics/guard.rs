//! Item: the numerical guard stops with a typed error naming step, tags and quantity.

use granrheo_sim::{NormalFloor, SimError, SphereKind, SphereState, System};
use granrheo_tests::{contact, gas_config};

fn head_on(v: f64) -> Vec<SphereState> {
    let s = |tag: u32, x: f64, vx: f64| SphereState {
        tag,
        kind: SphereKind::Mobile,
        radius_m: 1e-3,
        pos_m: [x, 5e-3, 0.0],
        vel_m_s: [vx, 0.0, 0.0],
        omega_rad_s: [0.0; 3],
    };
    vec![s(3, 3.99e-3, v), s(8, 6.01e-3, -v)]
}

#[test]
fn violent_impact_trips_the_overlap_guard() {
    let c = contact(1e4, 0.9, NormalFloor::Unclamped, 0.4);
    let mut cfg = gas_config(&c, 20e-3, 0.2, 1);
    cfg.max_overlap_fraction = 0.05;
    let mut sys = System::new(cfg, &head_on(20.0)).unwrap();
    let err = sys.advance(10_000).unwrap_err();
    match &err {
        SimError::Unstable {
            step,
            tags,
            quantity,
            value,
            limit,
        } => {
            assert_eq!(tags, &vec![3, 8]);
            assert_eq!(*quantity, "overlap/diameter");
            assert!(*value > *limit && *limit == 0.05);
            assert!(*step > 0 && *step < 10_000);
        }
        other => panic!("unexpected {other:?}"),
    }
    let msg = err.to_string();
    assert!(
        msg.contains("step") && msg.contains("[3, 8]") && msg.contains("overlap"),
        "{msg}"
    );
}

#[test]
fn kinetic_energy_limit_trips_the_guard() {
    let c = contact(1e4, 0.9, NormalFloor::Unclamped, 0.4);
    let mut cfg = gas_config(&c, 20e-3, 0.2, 1);
    cfg.kinetic_energy_limit_j = 1e-12;
    let mut sys = System::new(cfg, &head_on(0.1)).unwrap();
    match sys.advance(1000).unwrap_err() {
        SimError::Unstable { quantity, tags, .. } => {
            assert_eq!(quantity, "kinetic energy");
            assert_eq!(tags.len(), 1);
        }
        other => panic!("unexpected {other:?}"),
    }
}

#[test]
fn non_finite_state_is_refused() {
    let c = contact(1e4, 0.9, NormalFloor::Unclamped, 0.4);
    let mut spheres = head_on(0.1);
    spheres[1].vel_m_s[1] = f64::NAN;
    let err = System::new(gas_config(&c, 20e-3, 0.2, 1), &spheres).unwrap_err();
    assert!(matches!(err, SimError::InvalidPacking { .. }), "{err:?}");
    assert!(err.to_string().contains("tag 8"));
}
