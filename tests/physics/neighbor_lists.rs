//! Item 7: the cell + Verlet lists give exactly the brute-force pair and contact sets.

use granrheo_sim::neighbor::brute_force_pairs;
use granrheo_sim::{NormalFloor, SphereKind, System};
use granrheo_tests::{contact, gas_config, random_gas};

fn brute(sys: &System, extra: f64) -> Vec<(u32, u32)> {
    let st = sys.spheres(false);
    let pos: Vec<[f64; 3]> = st.iter().map(|s| s.pos_m).collect();
    let rad: Vec<f64> = st.iter().map(|s| s.radius_m).collect();
    let mobile: Vec<bool> = st.iter().map(|s| s.kind == SphereKind::Mobile).collect();
    let cfg = sys.config();
    brute_force_pairs(&pos, &rad, &mobile, cfg.lx_m, cfg.ly_m, extra)
}

#[test]
fn verlet_and_contact_sets_match_brute_force() {
    // At 2 threads the rebuild's pair search runs on both members, one run of spheres each.
    for (seed, l, n, h, threads) in [
        (1u64, 15e-3, 120usize, 8e-3, 1usize),
        (2, 9e-3, 60, 10e-3, 1),
        (3, 30e-3, 300, 4e-3, 1),
        (4, 30e-3, 300, 4e-3, 2),
    ] {
        let c = contact(1e4, 0.9, NormalFloor::Unclamped, 0.4);
        let mut spheres = random_gas(seed, n, l, h, 0.3, 0.3, 100.0);
        // Make some spheres overlap slightly so contacts exist from the start, and mark a few as
        // (static) bottom-wall spheres so the wall–wall exclusion is exercised.
        for (k, s) in spheres.iter_mut().enumerate() {
            s.radius_m *= 1.04;
            if k % 7 == 0 {
                s.kind = SphereKind::BottomWall;
            }
        }
        let mut cfg = gas_config(&c, l, 0.2, threads);
        cfg.skin_m = 0.3e-3;
        let mut sys = System::new(cfg, &spheres).unwrap();
        assert_eq!(
            sys.verlet_pairs(),
            brute(&sys, cfg.skin_m),
            "Verlet list, seed {seed}"
        );
        assert_eq!(
            sys.touching_pairs(),
            brute(&sys, 0.0),
            "contacts at build, seed {seed}"
        );
        let mut total_contacts = 0;
        for _ in 0..300 {
            sys.advance(7).unwrap();
            let t = sys.touching_pairs();
            total_contacts += t.len();
            assert_eq!(
                t,
                brute(&sys, 0.0),
                "contacts after {} steps, seed {seed}",
                sys.step_index()
            );
        }
        assert!(
            total_contacts > 100,
            "seed {seed}: too few contacts ({total_contacts})"
        );
        assert!(
            sys.neighbour_rebuilds() > 0,
            "seed {seed}: no rebuild was exercised"
        );
    }
}
