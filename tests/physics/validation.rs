//! Validation refuses bad specs before any work, naming parameter, value and allowed range.

use granrheo_sim::{
    max_stable_dt_fraction, validate_pack, validate_shear, Dissipation, NormalFloor, RecordRequest,
    SimError,
};
use granrheo_tests::{small_pack_spec, small_shear_spec};

fn parameter_of(e: SimError) -> &'static str {
    match e {
        SimError::InvalidParameter { parameter, .. } => parameter,
        other => panic!("expected InvalidParameter, got {other:?}"),
    }
}

#[test]
fn time_step_above_the_stability_bound_is_refused() {
    let mut spec = small_pack_spec(100, 12e-3, 11e-3, 0.4, 1, 1);
    assert!(validate_pack(&spec).is_ok());
    let bound = max_stable_dt_fraction(0.9, spec.numerics.max_overlap_fraction);
    spec.numerics.dt_fraction = bound * 1.01;
    let err = validate_pack(&spec).unwrap_err();
    let msg = err.to_string();
    assert!(
        msg.contains("numerics.dt_fraction") && msg.contains("stability"),
        "{msg}"
    );
    assert_eq!(parameter_of(err), "numerics.dt_fraction");
    spec.numerics.dt_fraction = bound * 0.99;
    assert!(validate_pack(&spec).is_ok());
}

#[test]
fn bad_values_name_their_parameter() {
    let base = small_pack_spec(100, 12e-3, 11e-3, 0.4, 1, 1);
    let mut s = base;
    s.sigma_n_pa = -1.0;
    assert_eq!(parameter_of(validate_pack(&s).unwrap_err()), "sigma_n_pa");
    let mut s = base;
    s.cell.lx_m = 4e-3;
    assert_eq!(parameter_of(validate_pack(&s).unwrap_err()), "cell.lx_m");
    let mut s = base;
    s.contact.mu_p = f64::NAN;
    assert_eq!(parameter_of(validate_pack(&s).unwrap_err()), "contact.mu_p");
    let mut s = base;
    s.contact.dissipation = Dissipation::Restitution(0.1);
    s.contact.normal_floor = NormalFloor::ClampedAtZero;
    assert_eq!(
        parameter_of(validate_pack(&s).unwrap_err()),
        "contact.dissipation.restitution"
    );
    let mut s = base;
    s.numerics.threads = 0;
    assert_eq!(
        parameter_of(validate_pack(&s).unwrap_err()),
        "numerics.threads"
    );
    let mut sh = small_shear_spec(0.4, 0.1, 1.0, 1, RecordRequest::default());
    assert!(validate_shear(&sh).is_ok());
    sh.wall_speed_m_s = 0.0;
    let e = validate_shear(&sh).unwrap_err();
    assert!(e.to_string().contains("wall_speed_m_s") && e.to_string().contains("> 0"));
    let mut sh = small_shear_spec(0.4, 0.1, 1.0, 1, RecordRequest::default());
    sh.record.bulk_stress = true;
    assert_eq!(
        parameter_of(validate_shear(&sh).unwrap_err()),
        "record.bulk_stress"
    );
}
