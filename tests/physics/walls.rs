//! Rough walls: dense random monolayers with no hole a d_min sphere could pass.

use granrheo_sim::rng::CaseRng;
use granrheo_sim::wall::{max_clearance_m, rough_monolayer};
use granrheo_tests::sizes;

#[test]
fn rough_wall_has_no_hole_for_a_d_min_sphere_and_no_overlaps() {
    let s = sizes();
    for (seed, lx, ly) in [(1u64, 15e-3, 12e-3), (2, 12e-3, 20e-3), (3, 9e-3, 9e-3)] {
        let mut rng = CaseRng::new(seed);
        let disks = rough_monolayer(&mut rng, &s, lx, ly);
        for (i, a) in disks.iter().enumerate() {
            assert!(
                a.2 <= 0.5 * s.d_max_m && a.2 > 0.4 * s.d_min_m,
                "radius {}",
                a.2
            );
            for b in &disks[i + 1..] {
                let dx = granrheo_sim::neighbor::min_image(a.0 - b.0, lx);
                let dy = granrheo_sim::neighbor::min_image(a.1 - b.1, ly);
                assert!(
                    (dx * dx + dy * dy).sqrt() >= a.2 + b.2 - 1e-12,
                    "glued spheres overlap"
                );
            }
        }
        // Probe on a grid 4× finer than the one used to fill the holes.
        let c = max_clearance_m(&disks, lx, ly, s.d_min_m / 160.0);
        let coverage: f64 = disks
            .iter()
            .map(|d| std::f64::consts::PI * d.2 * d.2)
            .sum::<f64>()
            / (lx * ly);
        let small = disks.iter().filter(|d| d.2 < 0.5 * s.d_min_m).count();
        eprintln!(
            "wall seed {seed}: {} spheres ({small} below d_min), coverage {coverage:.3}, largest hole fits a sphere of diameter {:.3} mm",
            disks.len(),
            2e3 * c
        );
        assert!(c < 0.5 * s.d_min_m, "a d_min sphere passes: clearance {c}");
        assert!(coverage > 0.5, "wall not dense: coverage {coverage}");
    }
}

#[test]
fn the_default_layer_is_the_old_one_and_the_dense_layer_matches_a_lammps_users_count() {
    use granrheo_sim::spec::WallLayer;
    use granrheo_sim::wall::layer;
    let s = sizes();
    let (lx, ly) = (0.0583, 0.030); // the paper's box
    let count = |l: &WallLayer| {
        let mut rng = CaseRng::new(1);
        let bottom = layer(&mut rng, &s, lx, ly, l);
        let top = layer(&mut rng, &s, lx, ly, l);
        (bottom, top)
    };
    let old = {
        let mut rng = CaseRng::new(1);
        rough_monolayer(&mut rng, &s, lx, ly)
    };
    let (bottom, top) = count(&WallLayer::NO_PASSABLE_HOLES);
    assert_eq!(
        bottom, old,
        "the default layer draws what rough_monolayer drew"
    );
    let n_default = bottom.len() + top.len();
    // The dense layer (holes filled down to 0.85 d_min) has ≈ 636/544 = 1.17 times the
    // spheres: the ratio of a LAMMPS user's random layer with holes filled to ours in the
    // paper's box (issue 10).
    let dense = WallLayer {
        hole_fill_fraction: 0.85,
        ..WallLayer::NO_PASSABLE_HOLES
    };
    let (b, t) = count(&dense);
    let n = b.len() + t.len();
    let ratio = n as f64 / n_default as f64;
    assert!(
        (1.12..=1.22).contains(&ratio),
        "dense {n} against {n_default} spheres"
    );
    // Smaller holes filled: more spheres, and never a hole a d_min sphere passes.
    let mut last = 0;
    for f in [1.0, 0.85, 0.7, 0.5] {
        let l = WallLayer {
            hole_fill_fraction: f,
            ..WallLayer::NO_PASSABLE_HOLES
        };
        let (b, _) = count(&l);
        assert!(b.len() > last, "fill {f}: {} spheres", b.len());
        last = b.len();
        let c = max_clearance_m(&b, lx, ly, s.d_min_m / 40.0);
        assert!(c < 0.5 * f * s.d_min_m, "fill {f}: clearance {c}");
    }
    // Monodisperse glued spheres are of d̄ but for the hole fillers
    let mono = WallLayer {
        monodisperse: true,
        ..WallLayer::NO_PASSABLE_HOLES
    };
    let (b, _) = count(&mono);
    let r_mean = 0.25 * (s.d_min_m + s.d_max_m);
    let full = b.iter().filter(|d| (d.2 - r_mean).abs() < 1e-15).count();
    // (the last thin holes take smaller ones: 236 of 274 in this box)
    assert!(
        full as f64 > 0.8 * b.len() as f64,
        "{full} of {} at d̄",
        b.len()
    );
}
