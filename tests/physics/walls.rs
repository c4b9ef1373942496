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
