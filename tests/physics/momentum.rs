//! Item 4: Newton's third law — a wall-free periodic layer conserves total momentum.

use granrheo_sim::{NormalFloor, System};
use granrheo_tests::{contact, gas_config, random_gas};

#[test]
fn frictional_gas_conserves_momentum_to_1e_12() {
    let c = contact(1e4, 0.9, NormalFloor::Unclamped, 0.4);
    let l = 40e-3;
    let mut spheres = random_gas(11, 200, l, 1.0e-3, 0.5, 0.0, 200.0);
    for s in &mut spheres {
        s.vel_m_s[0] += 0.1; // net drift
    }
    let mut sys = System::new(gas_config(&c, l, 0.2, 1), &spheres).unwrap();
    let p0 = sys.momentum_kg_m_s();
    let scale: f64 = sys
        .spheres(false)
        .iter()
        .zip(sys.masses_kg())
        .map(|(s, m)| {
            m * (s.vel_m_s[0].powi(2) + s.vel_m_s[1].powi(2) + s.vel_m_s[2].powi(2)).sqrt()
        })
        .sum();
    let mut max_contacts = 0;
    for _ in 0..100 {
        sys.advance(100).unwrap();
        max_contacts = max_contacts.max(sys.contact_stats().0);
        let p = sys.momentum_kg_m_s();
        for c in 0..3 {
            let err = (p[c] - p0[c]).abs() / scale;
            assert!(
                err < 1e-12,
                "momentum component {c} drifted by {err:e} (relative to Σ m|v|)"
            );
        }
    }
    assert!(
        max_contacts > 5,
        "the gas must collide ({max_contacts} contacts at most)"
    );
    assert!(sys.neighbour_rebuilds() > 0);
}
