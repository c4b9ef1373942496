//! Item 1: elastic head-on Hertz collision lasts 2.868 (m_eff²/(R_eff E_eff² v))^{1/5}.

use granrheo_sim::{binary_collision, hertz_contact_time_s, ContactLaw, NormalFloor};
use granrheo_tests::contact;

#[test]
fn elastic_contact_time_matches_hertz_within_half_a_percent() {
    let c = contact(1e4, 0.0, NormalFloor::Unclamped, 0.0);
    let law = ContactLaw::new(&c, 0.0);
    for v in [0.01, 0.1, 1.0] {
        let t_c = hertz_contact_time_s(&law, &c.material, 1e-3, 1e-3, v);
        let o = binary_collision(&c, 2e-3, v, t_c / 1000.0).unwrap();
        let err = o.contact_time_s / t_c - 1.0;
        eprintln!(
            "v = {v} m/s: t_c = {t_c:.6e} s, measured {:.6e} s, relative error {err:.2e}",
            o.contact_time_s
        );
        assert!(err.abs() < 0.005, "contact time error {err} at v = {v}");
        // Elastic: restitution 1 to integration accuracy.
        assert!(
            (o.restitution - 1.0).abs() < 1e-4,
            "elastic restitution {}",
            o.restitution
        );
    }
}

#[test]
fn stiffer_material_shortens_contact_as_e_to_the_minus_two_fifths() {
    let soft = contact(1e4, 0.0, NormalFloor::Unclamped, 0.0);
    let stiff = contact(1e5, 0.0, NormalFloor::Unclamped, 0.0);
    let ratio_e = stiff.material.youngs_pa / soft.material.youngs_pa;
    let law_s = ContactLaw::new(&soft, 0.0);
    let t_soft = hertz_contact_time_s(&law_s, &soft.material, 1e-3, 1e-3, 0.1);
    let a = binary_collision(&soft, 2e-3, 0.1, t_soft / 1000.0)
        .unwrap()
        .contact_time_s;
    let b = binary_collision(&stiff, 2e-3, 0.1, t_soft / 5000.0)
        .unwrap()
        .contact_time_s;
    let expected = ratio_e.powf(-0.4);
    assert!(
        (b / a / expected - 1.0).abs() < 0.005,
        "ratio {} vs {expected}",
        b / a
    );
}
