//! A case's recorded snapshots in the formats DEM users' viewers read: extended XYZ (OVITO)
//! and legacy VTK PolyData (ParaView). Each sphere carries its radius, velocity, ω, kind
//! (0 mobile, 1 bottom wall, 2 top wall) and contact count; one file per snapshot.

use std::fmt::Write as _;

use granrheo_analysis::records::{SnapshotFrame, KIND_BOTTOM_WALL, KIND_MOBILE};

/// Per-sphere contact counts of a frame, in the order of its spheres.
fn contact_counts(frame: &SnapshotFrame) -> Vec<u32> {
    let s = &frame.spheres;
    let index: std::collections::BTreeMap<u32, usize> =
        s.tag.iter().enumerate().map(|(i, &t)| (t, i)).collect();
    let mut counts = vec![0u32; s.tag.len()];
    let c = &frame.contacts;
    for (&i, &j) in c.tag_i.iter().zip(&c.tag_j) {
        for t in [i, j] {
            if let Some(&k) = index.get(&t) {
                counts[k] += 1;
            }
        }
    }
    counts
}

fn kind_name(kind: u8) -> &'static str {
    match kind {
        KIND_MOBILE => "mobile",
        KIND_BOTTOM_WALL => "bottom_wall",
        _ => "top_wall",
    }
}

/// One snapshot as extended XYZ: the count line, a comment line with the periodic box
/// (`Lattice`, z spanning the walls' planes), `Properties`, time, strain and step, then one
/// line per sphere: species (its kind), x y z, radius, vx vy vz, ωx ωy ωz, tag, contacts.
pub fn extended_xyz(frame: &SnapshotFrame, step: u64) -> String {
    let s = &frame.spheres;
    let contacts = contact_counts(frame);
    let h = frame.z_top_m - frame.z_bottom_m;
    let mut t = String::new();
    let _ = writeln!(t, "{}", s.tag.len());
    let _ = writeln!(
        t,
        "Lattice=\"{:?} 0 0 0 {:?} 0 0 0 {:?}\" Origin=\"0 0 {:?}\" pbc=\"T T F\" Properties=species:S:1:pos:R:3:radius:R:1:velo:R:3:omega:R:3:tag:I:1:contacts:I:1 Time={:?} Strain={:?} Step={step}",
        frame.lx_m, frame.ly_m, h, frame.z_bottom_m, frame.time_s, frame.strain
    );
    for (k, &count) in contacts.iter().enumerate() {
        let (p, v, w) = (s.pos_m[k], s.vel_m_s[k], s.omega_rad_s[k]);
        let _ = writeln!(
            t,
            "{} {:?} {:?} {:?} {:?} {:?} {:?} {:?} {:?} {:?} {:?} {} {}",
            kind_name(s.kind[k]),
            p[0],
            p[1],
            p[2],
            s.radius_m[k],
            v[0],
            v[1],
            v[2],
            w[0],
            w[1],
            w[2],
            s.tag[k],
            count
        );
    }
    t
}

/// One snapshot as legacy VTK PolyData (ASCII): points (vertices) with point data `radius`,
/// `velocity`, `omega`, `kind`, `tag` and `contacts`. In ParaView, a Glyph filter with sphere
/// glyphs scaled by `radius` (scale factor 2: glyph size is a diameter) shows the packing.
pub fn vtk_polydata(frame: &SnapshotFrame, step: u64) -> String {
    let s = &frame.spheres;
    let n = s.tag.len();
    let contacts = contact_counts(frame);
    let mut t = String::new();
    let _ = writeln!(t, "# vtk DataFile Version 3.0");
    let _ = writeln!(
        t,
        "granrheo snapshot: step {step}, time {:?} s, strain {:?}",
        frame.time_s, frame.strain
    );
    let _ = writeln!(t, "ASCII\nDATASET POLYDATA\nPOINTS {n} double");
    for p in &s.pos_m {
        let _ = writeln!(t, "{:?} {:?} {:?}", p[0], p[1], p[2]);
    }
    let _ = writeln!(t, "VERTICES {n} {}", 2 * n);
    for k in 0..n {
        let _ = writeln!(t, "1 {k}");
    }
    let _ = writeln!(t, "POINT_DATA {n}");
    let _ = writeln!(t, "SCALARS radius double 1\nLOOKUP_TABLE default");
    for r in &s.radius_m {
        let _ = writeln!(t, "{r:?}");
    }
    let mut vectors = |name: &str, v: &[[f64; 3]]| {
        let _ = writeln!(t, "VECTORS {name} double");
        for a in v {
            let _ = writeln!(t, "{:?} {:?} {:?}", a[0], a[1], a[2]);
        }
    };
    vectors("velocity", &s.vel_m_s);
    vectors("omega", &s.omega_rad_s);
    let mut ints = |name: &str, v: &mut dyn Iterator<Item = u64>| {
        let _ = writeln!(t, "SCALARS {name} int 1\nLOOKUP_TABLE default");
        for x in v {
            let _ = writeln!(t, "{x}");
        }
    };
    ints("kind", &mut s.kind.iter().map(|&k| u64::from(k)));
    ints("tag", &mut s.tag.iter().map(|&k| u64::from(k)));
    ints("contacts", &mut contacts.iter().map(|&k| u64::from(k)));
    t
}
