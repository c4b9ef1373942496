//! The pack stage: `granrheo_sim::pack` on the case's pack spec, written as `packing.parquet`
//! (one row per sphere, every `SphereState` field; the walls' planes, the top wall's velocity,
//! the step count and the final kinetic energy as key-value metadata).

use std::collections::BTreeMap;

use granrheo_sim::record::{Packing, SphereKind, SphereState};

use crate::error::{Error, Result};
use crate::parquet_io::{ColumnValues, Table};

/// File name of the packing artifact.
pub const PACKING_FILE: &str = "packing.parquet";

/// Sphere kind as its `u8` code (0 mobile, 1 bottom wall, 2 top wall).
pub fn kind_code(kind: SphereKind) -> u8 {
    kind as u8
}

/// Sphere kind from its code.
pub fn kind_from_code(code: u8) -> Option<SphereKind> {
    match code {
        0 => Some(SphereKind::Mobile),
        1 => Some(SphereKind::BottomWall),
        2 => Some(SphereKind::TopWall),
        _ => None,
    }
}

/// Sphere columns shared by the packing and snapshot tables, appended to `t`.
pub fn push_sphere_columns(t: &mut Table, spheres: &[SphereState]) {
    let f = |g: &dyn Fn(&SphereState) -> f64| ColumnValues::F64(spheres.iter().map(g).collect());
    t.push(
        "tag",
        ColumnValues::U32(spheres.iter().map(|s| s.tag).collect()),
    );
    t.push(
        "kind",
        ColumnValues::U8(spheres.iter().map(|s| kind_code(s.kind)).collect()),
    );
    t.push("radius_m", f(&|s| s.radius_m));
    t.push("x_m", f(&|s| s.pos_m[0]));
    t.push("y_m", f(&|s| s.pos_m[1]));
    t.push("z_m", f(&|s| s.pos_m[2]));
    t.push("vx_m_s", f(&|s| s.vel_m_s[0]));
    t.push("vy_m_s", f(&|s| s.vel_m_s[1]));
    t.push("vz_m_s", f(&|s| s.vel_m_s[2]));
    t.push("omega_x_rad_s", f(&|s| s.omega_rad_s[0]));
    t.push("omega_y_rad_s", f(&|s| s.omega_rad_s[1]));
    t.push("omega_z_rad_s", f(&|s| s.omega_rad_s[2]));
}

/// Reads the sphere columns of rows `range` back into `SphereState`s.
pub fn spheres_from_table(t: &Table, range: std::ops::Range<usize>) -> Result<Vec<SphereState>> {
    let tag = t.u32s("tag")?;
    let kind = t.u8s("kind")?;
    let col = |n: &str| t.f64s(n);
    let (r, x, y, z) = (col("radius_m")?, col("x_m")?, col("y_m")?, col("z_m")?);
    let (vx, vy, vz) = (col("vx_m_s")?, col("vy_m_s")?, col("vz_m_s")?);
    let (wx, wy, wz) = (
        col("omega_x_rad_s")?,
        col("omega_y_rad_s")?,
        col("omega_z_rad_s")?,
    );
    let mut out = Vec::with_capacity(range.len());
    for i in range {
        let kind = kind_from_code(kind[i]).ok_or_else(|| Error::Parquet {
            path: "<table>".into(),
            message: format!("row {i}: unknown sphere kind code {}", kind[i]),
        })?;
        out.push(SphereState {
            tag: tag[i],
            kind,
            radius_m: r[i],
            pos_m: [x[i], y[i], z[i]],
            vel_m_s: [vx[i], vy[i], vz[i]],
            omega_rad_s: [wx[i], wy[i], wz[i]],
        });
    }
    Ok(out)
}

/// The packing as a table.
pub fn packing_table(p: &Packing) -> Table {
    let mut t = Table::new();
    push_sphere_columns(&mut t, &p.spheres);
    t.set_meta("granrheo.table", "packing");
    t.set_meta("lx_m", format!("{:?}", p.lx_m));
    t.set_meta("ly_m", format!("{:?}", p.ly_m));
    t.set_meta("z_bottom_m", format!("{:?}", p.z_bottom_m));
    t.set_meta("z_top_m", format!("{:?}", p.z_top_m));
    t.set_meta("top_wall_vz_m_s", format!("{:?}", p.top_wall_vz_m_s));
    t.set_meta("steps", p.steps);
    t.set_meta(
        "final_kinetic_energy_j",
        format!("{:?}", p.final_kinetic_energy_j),
    );
    t
}

/// A packing back from its table (exact: floats in metadata are shortest round-trip text).
pub fn packing_from_table(t: &Table) -> Result<Packing> {
    Ok(Packing {
        lx_m: t.meta_f64("lx_m")?,
        ly_m: t.meta_f64("ly_m")?,
        z_bottom_m: t.meta_f64("z_bottom_m")?,
        z_top_m: t.meta_f64("z_top_m")?,
        top_wall_vz_m_s: t.meta_f64("top_wall_vz_m_s")?,
        spheres: spheres_from_table(t, 0..t.n_rows())?,
        steps: t.meta_u64("steps")?,
        final_kinetic_energy_j: t.meta_f64("final_kinetic_energy_j")?,
    })
}

/// Small facts for `meta.toml` and the per-node summary line.
pub fn packing_summary(p: &Packing) -> BTreeMap<String, String> {
    let mobile = p
        .spheres
        .iter()
        .filter(|s| s.kind == SphereKind::Mobile)
        .count();
    let mut s = BTreeMap::new();
    s.insert("mobile".into(), mobile.to_string());
    s.insert("spheres".into(), p.spheres.len().to_string());
    s.insert(
        "height_m".into(),
        format!("{:.4e}", p.z_top_m - p.z_bottom_m),
    );
    s.insert("steps".into(), p.steps.to_string());
    s
}

/// A progress fraction for a running pack: the approach fills the first 40 % as the gap closes
/// (to about 0.3 of its start), settling the rest on a log scale from the first settling
/// kinetic energy (`first_ke`, remembered here) down to the tolerance.
pub fn pack_fraction(p: granrheo_sim::PackProgress, first_ke: &mut Option<f64>) -> f64 {
    const APPROACH_SHARE: f64 = 0.4;
    match p {
        granrheo_sim::PackProgress::Approach { gap_fraction, .. } => {
            APPROACH_SHARE * ((1.0 - gap_fraction) / 0.7).clamp(0.0, 1.0)
        }
        granrheo_sim::PackProgress::Settle {
            ke_per_sphere,
            tolerance,
            ..
        } => {
            let ke0 = *first_ke.get_or_insert(ke_per_sphere.max(tolerance));
            let span = (ke0 / tolerance).ln();
            let done = if span > 0.0 && ke_per_sphere > 0.0 {
                ((ke0 / ke_per_sphere).ln() / span).clamp(0.0, 1.0)
            } else {
                1.0
            };
            APPROACH_SHARE + (1.0 - APPROACH_SHARE) * done
        }
    }
}

/// Computes a pack node.
pub fn run(
    case: &crate::manifest::Case,
    threads: super::EngineThreads,
    ctx: &crate::dag::RunContext<'_>,
) -> std::result::Result<BTreeMap<String, String>, crate::error::BoxedSource> {
    let mut spec = case.pack;
    spec.numerics.threads = threads.for_spheres(spec.cell.n_mobile);
    (ctx.progress)(0.0);
    let mut first_ke: Option<f64> = None;
    let packing = granrheo_sim::pack_observed(&spec, &mut |p| {
        (ctx.progress)(pack_fraction(p, &mut first_ke))
    })?;
    (ctx.progress)(1.0);
    ctx.out
        .write_table(PACKING_FILE, &packing_table(&packing))?;
    let mut summary = packing_summary(&packing);
    // Beside the entry's wall time, which depends on it (no artifact does).
    summary.insert("engine_threads".into(), spec.numerics.threads.to_string());
    Ok(summary)
}

#[cfg(test)]
mod progress_tests {
    use super::pack_fraction;
    use granrheo_sim::PackProgress;

    #[test]
    fn pack_progress_runs_from_zero_to_one() {
        let mut first = None;
        let approach = |g| PackProgress::Approach {
            steps: 100,
            gap_fraction: g,
        };
        assert_eq!(pack_fraction(approach(1.0), &mut first), 0.0);
        assert!((pack_fraction(approach(0.3), &mut first) - 0.4).abs() < 1e-12);
        let settle = |ke| PackProgress::Settle {
            steps: 200,
            ke_per_sphere: ke,
            tolerance: 1e-6,
            force_error: 0.01,
        };
        assert!((pack_fraction(settle(1e-2), &mut first) - 0.4).abs() < 1e-12);
        assert!((pack_fraction(settle(1e-4), &mut first) - 0.7).abs() < 1e-12);
        assert_eq!(pack_fraction(settle(1e-7), &mut first), 1.0);
    }
}
