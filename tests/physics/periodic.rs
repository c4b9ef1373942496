//! Item 6: a pair across the periodic boundary feels the same force as the same pair inside.

use granrheo_sim::{NormalFloor, SphereKind, SphereState, System};
use granrheo_tests::{contact, gas_config, rel_diff};

fn pair(shift: [f64; 2]) -> Vec<SphereState> {
    let a = SphereState {
        tag: 0,
        kind: SphereKind::Mobile,
        radius_m: 1.1e-3,
        pos_m: [0.3e-3 + shift[0], 0.2e-3 + shift[1], 0.1e-3],
        vel_m_s: [-0.05, -0.02, 0.01],
        omega_rad_s: [10.0, -20.0, 5.0],
    };
    // b sits just across the corner of the box from a (through both x and y boundaries).
    let b = SphereState {
        tag: 1,
        kind: SphereKind::Mobile,
        radius_m: 1.2e-3,
        pos_m: [-1.2e-3 + shift[0], -1.5e-3 + shift[1], -0.3e-3],
        vel_m_s: [0.04, 0.03, -0.01],
        omega_rad_s: [-5.0, 8.0, 30.0],
    };
    vec![a, b]
}

#[test]
fn forces_across_the_boundary_equal_forces_inside() {
    let l = 20e-3;
    let c = contact(1e4, 0.9, NormalFloor::Unclamped, 0.4);
    let wrap = |mut v: Vec<SphereState>| {
        for s in &mut v {
            s.pos_m[0] = s.pos_m[0].rem_euclid(l);
            s.pos_m[1] = s.pos_m[1].rem_euclid(l);
        }
        v
    };
    let mut across = System::new(gas_config(&c, l, 0.05, 1), &wrap(pair([0.0, 0.0]))).unwrap();
    let mut inside = System::new(gas_config(&c, l, 0.05, 1), &pair([0.5 * l, 0.5 * l])).unwrap();
    let mut seen = 0;
    for _ in 0..400 {
        across.advance(1).unwrap();
        inside.advance(1).unwrap();
        let (ca, ci) = (across.contacts(), inside.contacts());
        assert_eq!(ca.len(), ci.len());
        for (a, b) in ca.iter().zip(&ci) {
            seen += 1;
            assert!(
                rel_diff(a.f_n_n, b.f_n_n) < 1e-8,
                "normal force {} vs {}",
                a.f_n_n,
                b.f_n_n
            );
            let ft_scale = b
                .f_t_n
                .iter()
                .map(|x| x.abs())
                .fold(0.0, f64::max)
                .max(1e-30);
            for k in 0..3 {
                assert!((a.f_t_n[k] - b.f_t_n[k]).abs() < 1e-8 * ft_scale.max(a.f_n_n.abs()));
                assert!((a.branch_m[k] - b.branch_m[k]).abs() < 1e-15);
            }
        }
    }
    assert!(
        seen > 10,
        "the pair must be in contact for a while ({seen} steps)"
    );
}
