//! The pack stage: structure, settling criterion and reproducibility.

use granrheo_sim::{pack, SphereKind};
use granrheo_tests::{small_pack_spec, SIGMA_N_PA};

/// Solid fraction of the mobile spheres between the two wall planes.
fn phi_between_planes(p: &granrheo_sim::Packing) -> f64 {
    let v_solid: f64 = p
        .spheres
        .iter()
        .filter(|s| s.kind == SphereKind::Mobile)
        .map(|s| 4.0 / 3.0 * std::f64::consts::PI * s.radius_m.powi(3))
        .sum();
    v_solid / (p.lx_m * p.ly_m * (p.z_top_m - p.z_bottom_m))
}

#[test]
fn packing_is_compressed_at_sigma_n_and_well_formed() {
    let spec = small_pack_spec(150, 12e-3, 11e-3, 0.4, 5, 1);
    let p = pack(&spec).unwrap();
    assert!(
        p.spheres.windows(2).all(|w| w[0].tag < w[1].tag),
        "sorted by tag"
    );
    let kinds: Vec<SphereKind> = p.spheres.iter().map(|s| s.kind).collect();
    let first_mobile = kinds.iter().position(|k| *k == SphereKind::Mobile).unwrap();
    let first_top = kinds
        .iter()
        .position(|k| *k == SphereKind::TopWall)
        .unwrap();
    assert!(kinds[..first_mobile]
        .iter()
        .all(|k| *k == SphereKind::BottomWall));
    assert!(kinds[first_mobile..first_top]
        .iter()
        .all(|k| *k == SphereKind::Mobile));
    assert!(kinds[first_top..].iter().all(|k| *k == SphereKind::TopWall));
    assert_eq!(first_top - first_mobile, 150);
    let h = p.z_top_m - p.z_bottom_m;
    let phi = phi_between_planes(&p);
    eprintln!(
        "packing: H = {:.3} mm, φ between wall planes = {phi:.3}, {} steps",
        h * 1e3,
        p.steps
    );
    assert!(phi > 0.5 && phi < 0.72, "φ = {phi}");
    for s in &p.spheres {
        assert!(
            s.pos_m[0] >= 0.0 && s.pos_m[0] < p.lx_m && s.pos_m[1] >= 0.0 && s.pos_m[1] < p.ly_m
        );
        if s.kind == SphereKind::Mobile {
            assert!(s.pos_m[2] > p.z_bottom_m && s.pos_m[2] < p.z_top_m);
        }
    }
    // Settled: translational kinetic energy per sphere below tolerance × σ_n d̄³.
    let d = 2.25e-3;
    let ke_t: f64 = p
        .spheres
        .iter()
        .filter(|s| s.kind == SphereKind::Mobile)
        .map(|s| {
            0.5 * 2650.0 * 4.0 / 3.0
                * std::f64::consts::PI
                * s.radius_m.powi(3)
                * (s.vel_m_s[0].powi(2) + s.vel_m_s[1].powi(2) + s.vel_m_s[2].powi(2))
        })
        .sum();
    assert!(ke_t / 150.0 < spec.ke_per_sphere_tolerance * SIGMA_N_PA * d * d * d);
}

#[test]
fn packing_is_reproducible_and_seed_dependent() {
    let a = pack(&small_pack_spec(60, 9e-3, 8e-3, 0.0, 9, 1)).unwrap();
    let b = pack(&small_pack_spec(60, 9e-3, 8e-3, 0.0, 9, 2)).unwrap();
    let c = pack(&small_pack_spec(60, 9e-3, 8e-3, 0.0, 10, 1)).unwrap();
    assert_eq!(a, b, "same seed, 1 vs 2 threads");
    assert_ne!(a.spheres, c.spheres, "different seeds");
}

/// A wide size distribution (d_max = 3 d_min) packs: the insertion column grows until random
/// insertion places every sphere (at 1:3 the first column placed 184 of 200).
#[test]
fn a_one_to_three_size_distribution_packs() {
    use granrheo_sim::stability::{map_packing, MapCell};
    let packing = map_packing(&MapCell {
        kappa: 1e3,
        sigma_n_pa: 100.0,
        d_min_m: 2.0e-3,
        d_max_m: 6.0e-3,
    })
    .unwrap();
    let mobile: Vec<_> = packing
        .spheres
        .iter()
        .filter(|s| s.kind == granrheo_sim::SphereKind::Mobile)
        .collect();
    assert_eq!(mobile.len(), 200);
    let largest = mobile.iter().map(|s| s.radius_m).fold(0.0, f64::max);
    assert!(largest > 2.5e-3, "the large end is there: {largest}");
    let h = packing.z_top_m - packing.z_bottom_m;
    assert!(h > 0.0 && h.is_finite());
}

/// A tiled packing (the engine benchmark's large cells) is the small one repeated: nx·ny
/// times the spheres, the box, the same walls, tags 0.. by kind, and, since the copies are
/// periodic images of each other, exactly nx·ny times the contacts and the same force per
/// sphere and the same wall force per area.
#[test]
fn a_tiled_packing_repeats_the_small_one_exactly() {
    use granrheo_sim::{pack::tile, shear_system};
    let p = granrheo_tests::small_packing(3);
    let (nx, ny) = (2, 3);
    let t = tile(&p, nx, ny);
    assert_eq!(t.spheres.len(), p.spheres.len() * nx * ny);
    assert_eq!(t.lx_m, 2.0 * p.lx_m);
    assert_eq!(t.ly_m, 3.0 * p.ly_m);
    assert_eq!((t.z_bottom_m, t.z_top_m), (p.z_bottom_m, p.z_top_m));
    assert!(t.spheres.iter().enumerate().all(|(k, s)| s.tag == k as u32));
    let count =
        |q: &granrheo_sim::Packing, kind| q.spheres.iter().filter(|s| s.kind == kind).count();
    for kind in [
        SphereKind::BottomWall,
        SphereKind::Mobile,
        SphereKind::TopWall,
    ] {
        assert_eq!(count(&t, kind), nx * ny * count(&p, kind));
    }
    let rank = |k: SphereKind| match k {
        SphereKind::BottomWall => 0,
        SphereKind::Mobile => 1,
        SphereKind::TopWall => 2,
    };
    assert!(
        t.spheres
            .windows(2)
            .all(|w| rank(w[0].kind) <= rank(w[1].kind)),
        "bottom wall, mobile, top wall"
    );
    let spec =
        granrheo_tests::small_shear_spec(0.4, 0.01, 0.1, 1, granrheo_sim::RecordRequest::default());
    let (small, _) = shear_system(&p, &spec).unwrap();
    let (big, _) = shear_system(&t, &spec).unwrap();
    assert_eq!(
        big.contact_stats().0,
        (nx * ny) as u64 * small.contact_stats().0
    );
    assert_eq!(big.verlet_pair_count(), nx * ny * small.verlet_pair_count());
    // The bottom wall is prescribed (infinitely heavy) in both cells: its contacts are the
    // same contacts, so its force per copy agrees to rounding. The pressure-controlled top
    // wall of the tiled cell weighs nx·ny times more, which changes the reduced mass of its
    // contacts (m_i M_w/(m_i + M_w); M_w is the mass of its glued spheres, tens of m_i in the
    // small cell) and so their damping: 1.6e-4 of the wall force here.
    for (kind, tol) in [(SphereKind::BottomWall, 1e-9), (SphereKind::TopWall, 2e-3)] {
        let (fs, fb) = (small.wall_force_n(kind)[2], big.wall_force_n(kind)[2]);
        assert!(
            (fb / (nx * ny) as f64 - fs).abs() <= tol * fs.abs(),
            "{kind:?} force {fb} against {} × {fs}",
            nx * ny
        );
    }
}

/// rms net contact force on the mobile spheres of `p`, in units of σ_n d̄², from the contact
/// list of a freshly built system (forces at the packing's state).
fn rms_net_force(p: &granrheo_sim::Packing) -> f64 {
    let spec =
        granrheo_tests::small_shear_spec(0.0, 1e-9, 0.1, 1, granrheo_sim::RecordRequest::default());
    let (sys, _) = granrheo_sim::shear_system(p, &spec).unwrap();
    let mut net = vec![[0.0f64; 3]; p.spheres.len()];
    for c in sys.contacts() {
        let b = c.branch_m;
        let r = (b[0] * b[0] + b[1] * b[1] + b[2] * b[2]).sqrt();
        for k in 0..3 {
            let f = c.f_n_n * b[k] / r + c.f_t_n[k];
            net[c.tag_i as usize][k] += f;
            net[c.tag_j as usize][k] -= f;
        }
    }
    let mobile: Vec<_> = p
        .spheres
        .iter()
        .filter(|s| s.kind == SphereKind::Mobile)
        .map(|s| net[s.tag as usize])
        .collect();
    let d = 2.25e-3;
    let sum2: f64 = mobile
        .iter()
        .map(|f| f[0] * f[0] + f[1] * f[1] + f[2] * f[2])
        .sum();
    (sum2 / mobile.len() as f64).sqrt() / (SIGMA_N_PA * d * d)
}

/// FIRE settling (`pack_settle = "fire"`), with the default approach and with one at 4× the
/// impact overlap (`pack_approach_overlap = 0.02`, 5.7× the speed), ends in the same kind of state as the inertial settling,
/// on three seeds: every packing in force balance (rms net contact force per mobile sphere below
/// 2 % of σ_n d̄², a typical contact force), the mean solid fraction between the wall planes
/// within 1 % of the inertial mean, and fewer steps in all. One seed alone need not be faster
/// or denser: the settling's length varies 2–3× between seeds. Numbers printed;
/// docs/measurements.md §25 has three seeds of a 2 000- and one of an 8 400-sphere cell.
#[test]
fn fire_settling_reaches_the_same_force_balance_in_fewer_steps() {
    use granrheo_sim::SettleDynamics;
    let names = ["inertial", "fire", "fire, fast approach"];
    let (mut steps, mut phi) = ([0u64; 3], [0.0f64; 3]);
    for seed in [4, 5, 6] {
        let mut spec = small_pack_spec(400, 18e-3, 16e-3, 0.0, seed, 1);
        spec.ke_per_sphere_tolerance = 1e-6;
        let inertial = pack(&spec).unwrap();
        spec.settle = SettleDynamics::Fire;
        let fire = pack(&spec).unwrap();
        spec.approach_overlap_fraction = 0.02;
        let fast = pack(&spec).unwrap();
        for (k, p) in [&inertial, &fire, &fast].into_iter().enumerate() {
            let (f, v) = (rms_net_force(p), phi_between_planes(p));
            eprintln!(
                "seed {seed} {}: {} steps, φ {v:.4}, rms net force {f:.3e} σ_n d̄²",
                names[k], p.steps
            );
            assert!(f < 0.02, "seed {seed} {}: balanced: {f}", names[k]);
            steps[k] += p.steps;
            phi[k] += v / 3.0;
        }
    }
    eprintln!("steps in all {steps:?}, mean φ {phi:?}");
    for k in 1..3 {
        assert!(steps[k] < steps[0], "{}: {steps:?}", names[k]);
        assert!(
            (phi[k] / phi[0] - 1.0).abs() < 0.01,
            "{}: {phi:?}",
            names[k]
        );
    }
}
