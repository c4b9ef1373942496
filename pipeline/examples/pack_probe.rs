//! What a pack protocol costs and what packing it makes.
//!
//! Packs one case of a manifest with its own settling, or with the settling dynamics,
//! kinetic-energy tolerance and approach overlap given on the command line, and prints the
//! approach steps (rounded down to the last of its reports, every 100 steps) and settle steps,
//! their wall time, and the packing's
//! solid fraction in the central half of the gap and its mean contact number (mobile spheres,
//! contacts with wall spheres included; rattlers, below two contacts, left out of Z_nr).
//!
//! `cargo run --release --example pack_probe -- MANIFEST CASE_ID [inertial|fire [KE_TOLERANCE
//! [APPROACH_OVERLAP]]]` (the last two default to the manifest's)

use std::path::Path;
use std::time::Instant;

use granrheo_analysis::slab::{sphere_slab_volume, Slab};
use granrheo_pipeline::manifest::{load_campaign, Case};
use granrheo_sim::{
    pack_observed, shear_system, PackProgress, Packing, SettleDynamics, SphereKind,
};

/// (φ of the central half of the gap, Z of mobile spheres, Z of those with ≥ 2 contacts,
/// rattler fraction). Slab volumes are the observe stage's (`slab::sphere_slab_volume`), and the
/// contacts the engine's own (`System::touching_pairs` of the case's shear system).
fn structure(p: &Packing, case: &Case) -> (f64, f64, f64, f64) {
    assert!(
        p.spheres.iter().enumerate().all(|(k, s)| s.tag == k as u32),
        "a packing's tags are 0.. in order"
    );
    let gap = p.z_top_m - p.z_bottom_m;
    let slab = Slab {
        z_low_m: p.z_bottom_m + 0.25 * gap,
        z_high_m: p.z_bottom_m + 0.75 * gap,
    };
    let mobile = |tag: u32| p.spheres[tag as usize].kind == SphereKind::Mobile;
    let solid: f64 = p
        .spheres
        .iter()
        .filter(|s| s.kind == SphereKind::Mobile)
        .map(|s| sphere_slab_volume(s.pos_m[2], s.radius_m, slab))
        .sum();
    let phi = solid / (p.lx_m * p.ly_m * slab.thickness_m());
    let (sys, _) = shear_system(p, &case.shear_spec(p)).expect("shear system");
    let mut per_tag = vec![0usize; p.spheres.len()];
    for (i, j) in sys.touching_pairs() {
        per_tag[i as usize] += 1;
        per_tag[j as usize] += 1;
    }
    let counts: Vec<usize> = (0..p.spheres.len() as u32)
        .filter(|&t| mobile(t))
        .map(|t| per_tag[t as usize])
        .collect();
    let n = counts.len() as f64;
    let z = counts.iter().sum::<usize>() as f64 / n;
    let carrying: Vec<usize> = counts.iter().copied().filter(|&c| c >= 2).collect();
    let z_nr = carrying.iter().sum::<usize>() as f64 / carrying.len().max(1) as f64;
    (phi, z, z_nr, 1.0 - carrying.len() as f64 / n)
}

fn main() {
    let a: Vec<String> = std::env::args().collect();
    let (manifest, case_id) = match &a[..] {
        [_, m, c] | [_, m, c, _] | [_, m, c, _, _] | [_, m, c, _, _, _] => (m, c),
        _ => {
            eprintln!(
                "usage: pack_probe MANIFEST CASE_ID [inertial|fire [KE_TOLERANCE [APPROACH_OVERLAP]]]"
            );
            std::process::exit(2);
        }
    };
    let campaign = load_campaign(Path::new(manifest)).expect("manifest");
    let case = campaign.case(case_id).expect("case id");
    let mut spec = case.pack;
    if let Some(settle) = a.get(3) {
        spec.settle = match settle.as_str() {
            "inertial" => SettleDynamics::Inertial,
            "fire" => SettleDynamics::Fire,
            other => panic!("settle {other}: inertial or fire"),
        };
    }
    if let Some(tol) = a.get(4) {
        spec.ke_per_sphere_tolerance = tol.parse().expect("KE_TOLERANCE");
    }
    if let Some(overlap) = a.get(5) {
        spec.approach_overlap_fraction = overlap.parse().expect("APPROACH_OVERLAP");
    }
    // PACK_TRACE=k prints the settling measures every k checks.
    let trace: u64 = std::env::var("PACK_TRACE")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(0);
    let t0 = Instant::now();
    // The last approach report (every 100 steps): its step count and elapsed time.
    let mut approach = (0u64, 0.0f64);
    let packing = pack_observed(&spec, &mut |p| match p {
        PackProgress::Approach { steps, .. } => approach = (steps, t0.elapsed().as_secs_f64()),
        PackProgress::Settle {
            steps,
            ke_per_sphere,
            force_error,
            ..
        } => {
            if trace > 0 && (steps / 100) % trace == 0 {
                println!("  settle step {steps}: ke/sphere {ke_per_sphere:.3e}, force error {force_error:.3e}");
            }
        }
    })
    .expect("pack");
    let total_s = t0.elapsed().as_secs_f64();
    let (approach_steps, approach_s) = approach;
    let (phi, z, z_nr, rattlers) = structure(&packing, case);
    println!(
        "pack {case_id} settle {:?} ke_tol {:e} approach_overlap {}: approach {} steps {:.1} s, settle {} steps {:.1} s, total {} steps {:.1} s; H {:.3} mm, phi_mid {:.4}, Z {:.3}, Z_nr {:.3}, rattlers {:.3}",
        spec.settle,
        spec.ke_per_sphere_tolerance,
        spec.approach_overlap_fraction,
        approach_steps,
        approach_s,
        packing.steps - approach_steps,
        total_s - approach_s,
        packing.steps,
        total_s,
        (packing.z_top_m - packing.z_bottom_m) * 1e3,
        phi,
        z,
        z_nr,
        rattlers
    );
}
