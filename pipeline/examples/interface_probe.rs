//! What a clean plane would save on the link between two domains (docs/measurements.md §29).
//!
//! Two engine domains are runs of tags cut where the Verlet pairs (listed on the domain of
//! their i) are shared equally. The first domain's cross pairs read copies of the second
//! domain's spheres they end in (ghosts, 80-byte kinematic records) and publish one 48-byte
//! pre-sum per ghost: those lines cross between the cores every step. This probe counts them
//! for the reference cell of `bench engine` in its tag order, and with its mobile spheres
//! re-tagged by exact height (walls kept first and last), which makes the cut a clean plane
//! across z: the fewest lines any re-tagging across z could reach. Given a manifest case and a
//! cached packing, it counts that case's cell after STRAIN too.
//!
//! `cargo run --release --example interface_probe -- [MANIFEST CASE_ID PACKING.parquet STRAIN]`

use std::collections::BTreeSet;
use std::path::Path;

use granrheo_pipeline::bench::{reference_cell, reference_shear_spec, sheared_case};
use granrheo_sim::neighbor::brute_force_pairs;
use granrheo_sim::{SphereKind, SphereState};

/// Bytes of a sphere's kinematic record and of a pre-sum in the engine.
const KIN_BYTES: usize = 80;
const PRESUM_BYTES: usize = 48;
const LINE_BYTES: usize = 64;

/// What crosses between two domains of `spheres` (in tag order) each step.
struct Interface {
    split: usize,
    pairs: usize,
    cross_pairs: usize,
    ghosts: usize,
    kin_lines: usize,
    presum_lines: usize,
}

fn interface(spheres: &[SphereState], lx: f64, ly: f64, skin_m: f64) -> Interface {
    let pos: Vec<[f64; 3]> = spheres.iter().map(|s| s.pos_m).collect();
    let radius: Vec<f64> = spheres.iter().map(|s| s.radius_m).collect();
    let mobile: Vec<bool> = spheres
        .iter()
        .map(|s| s.kind == SphereKind::Mobile)
        .collect();
    let pairs = brute_force_pairs(&pos, &radius, &mobile, lx, ly, skin_m);
    // The first sphere whose pairs (and later ones') are the second half of the list.
    let split = pairs[pairs.len() / 2].0 as usize;
    let cross: Vec<(u32, u32)> = pairs
        .iter()
        .copied()
        .filter(|&(i, j)| (i as usize) < split && j as usize >= split)
        .collect();
    let ghosts: BTreeSet<u32> = cross.iter().map(|&(_, j)| j).collect();
    let kin_lines: BTreeSet<usize> = ghosts
        .iter()
        .flat_map(|&j| {
            let start = j as usize * KIN_BYTES;
            start / LINE_BYTES..=(start + KIN_BYTES - 1) / LINE_BYTES
        })
        .collect();
    Interface {
        split,
        pairs: pairs.len(),
        cross_pairs: cross.len(),
        ghosts: ghosts.len(),
        kin_lines: kin_lines.len(),
        presum_lines: (ghosts.len() * PRESUM_BYTES).div_ceil(LINE_BYTES),
    }
}

/// `spheres` with the mobile ones re-tagged by height (the walls' runs kept in place).
fn by_height(spheres: &[SphereState]) -> Vec<SphereState> {
    let mut out = spheres.to_vec();
    let first = out
        .iter()
        .position(|s| s.kind == SphereKind::Mobile)
        .unwrap_or(0);
    let last = out
        .iter()
        .rposition(|s| s.kind == SphereKind::Mobile)
        .map_or(0, |k| k + 1);
    out[first..last].sort_by(|a, b| a.pos_m[2].total_cmp(&b.pos_m[2]));
    out
}

fn report(name: &str, spheres: &[SphereState], lx: f64, ly: f64, skin_m: f64) {
    let h = spheres
        .iter()
        .map(|s| s.pos_m[2])
        .fold(f64::NEG_INFINITY, f64::max)
        - spheres
            .iter()
            .map(|s| s.pos_m[2])
            .fold(f64::INFINITY, f64::min);
    println!(
        "{name}: {} spheres, {:.1} × {:.1} × {:.1} mm",
        spheres.len(),
        lx * 1e3,
        ly * 1e3,
        h * 1e3
    );
    for (order, s) in [
        ("tag order", spheres.to_vec()),
        ("by height", by_height(spheres)),
    ] {
        let f = interface(&s, lx, ly, skin_m);
        println!(
            "  {order:9}: split at {} of {}, {} pairs, {} cross, {} ghosts; lines crossing: {} kinematics + {} pre-sums = {}",
            f.split,
            s.len(),
            f.pairs,
            f.cross_pairs,
            f.ghosts,
            f.kin_lines,
            f.presum_lines,
            f.kin_lines + f.presum_lines
        );
    }
}

fn main() {
    let a: Vec<String> = std::env::args().collect();
    let (cell, _) = reference_cell(1).expect("reference cell");
    let skin_m = reference_shear_spec(1, 0.4, 1.0).numerics.skin_m;
    report(
        "reference cell",
        &cell.spheres,
        cell.lx_m,
        cell.ly_m,
        skin_m,
    );
    match &a[1..] {
        [] => {}
        [manifest, case_id, packing_file, strain] => {
            let strain: f64 = strain.parse().expect("strain");
            let (packing, spec, sys, _) = sheared_case(
                Path::new(manifest),
                case_id,
                Path::new(packing_file),
                strain,
            )
            .expect("sheared case");
            let name = format!("{case_id} after {strain} strain");
            let skin = spec.numerics.skin_m;
            report(&name, &sys.spheres(true), packing.lx_m, packing.ly_m, skin);
        }
        _ => {
            eprintln!("usage: interface_probe [MANIFEST CASE_ID PACKING.parquet STRAIN]");
            std::process::exit(2);
        }
    }
}
