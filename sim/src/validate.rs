//! Validation of every spec before any work is done. Each failure names the parameter, the
//! value and the allowed range.

use crate::error::SimError;
use crate::material::{alpha_from_restitution, resolve_alpha};
use crate::spec::{
    ContactSpec, Dissipation, Numerics, PackSpec, ShearSpec, SizeDistribution, WallControl,
};

/// Measured stability of the stuck tangential mode (the fastest one: with the paper's k_t it
/// beats the normal mode by ≈ 2.4×): a sphere squeezed between two glued spheres at overlap
/// δ = q d on each side, friction large enough to stick, nudged tangentially, diverges above
/// dt/t_R = C(α) q^{−1/4}. The table holds C at the α listed (the smallest over q = 0.02, 0.2;
/// `sim/examples/stability_scan.rs` is the scan; tests/physics `stability` re-measures it).
///
/// The squeezed sphere's wall contacts take the wall body's mass in m_eff (issue 16), so each is
/// damped at α√(m k) on a sphere of mass m: damping ratio α/√2 on the mode √(2k/m) that a
/// mobile pair (ratio α/2) shares. That is the worst case the engine meets (a sphere in a pocket
/// of its wall), and it sits at the pre-fix table's C(α√2): C(0.9) fell from 0.283 to 0.237.
pub const TANGENTIAL_STABILITY_TABLE: [(f64, f64); 7] = [
    (0.0, 0.4312),
    (0.3, 0.3758),
    (0.6, 0.2909),
    (0.9, 0.2365),
    (1.2, 0.1976),
    (1.6, 0.1605),
    (2.2, 0.1238),
];

/// Measured stability of a sheared dense cell against μ_p (`sim/examples/
/// friction_stability_scan.rs`: 200 spheres, α = 0.9, σ_n = 100 Pa, I = 0.1, 1 strain, bisected
/// dt): (μ_p, largest stable dt/t_R at κ = 1e4). Up to μ_p = 1 the cell was stable at the scan's
/// limit 0.5; above, contacts stick and couple the spheres' rotations into modes faster than the
/// squeezed-sphere probe's. The typical overlap, not the guard's, sets them, so the bound grows
/// with κ: measured ∝ κ^0.19–0.22 between κ = 1e3 and 1e4 (κ^{1/4} for a Hertz contact at the
/// mean force), used as [`FRICTION_KAPPA_EXPONENT`].
pub const FRICTION_STABILITY_TABLE: [(f64, f64); 6] = [
    (1.0, 0.5),
    (1.5, 0.4231),
    (2.0, 0.3088),
    (3.0, 0.2712),
    (5.0, 0.2600),
    (10.0, 0.2506),
];

/// Exponent of the κ scaling of [`FRICTION_STABILITY_TABLE`] (the largest measured).
pub const FRICTION_KAPPA_EXPONENT: f64 = 0.22;

/// Largest accepted `numerics.dt_fraction` for friction μ_p at stiffness number κ (from
/// [`FRICTION_STABILITY_TABLE`], linear in μ_p, × (κ/1e4)^[`FRICTION_KAPPA_EXPONENT`], ×
/// [`STABILITY_SAFETY`]); infinite up to μ_p = 1, where the probe bound of
/// [`max_stable_dt_fraction`] is the tighter one. At κ = 1e3: 0.15 for μ_p = 2 (where dt 0.2 blew up).
pub fn max_stable_dt_fraction_friction(mu_p: f64, kappa: f64) -> f64 {
    if mu_p.is_nan() || mu_p <= FRICTION_STABILITY_TABLE[0].0 {
        return f64::INFINITY;
    }
    let d = interpolate(&FRICTION_STABILITY_TABLE, mu_p);
    STABILITY_SAFETY * d * (kappa / 1e4).powf(FRICTION_KAPPA_EXPONENT)
}

/// The largest approach overlap (`PackSpec::approach_overlap_fraction`, in d̄) for an overlap
/// guard of `max_overlap_fraction`: half the guard, since a sphere hit by the wall can reach
/// twice its speed and an overlap grows as v^(4/5) (the impacts stay ≤ 1.74× the nominal
/// overlap, below the guard). The default `pack::APPROACH_OVERLAP_FRACTION` is always allowed,
/// as it was before the key existed.
pub fn max_approach_overlap_fraction(max_overlap_fraction: f64) -> f64 {
    (0.5 * max_overlap_fraction).max(crate::pack::APPROACH_OVERLAP_FRACTION)
}

/// Absolute cap on `numerics.dt_fraction`, whatever α and the overlap guard; the bound that
/// applies is the smaller of this and [`max_stable_dt_fraction`].
pub const MAX_DT_FRACTION: f64 = 0.5;
/// Tsuji α must lie in [0, MAX_ALPHA): the range [`TANGENTIAL_STABILITY_TABLE`] was measured on.
pub const MAX_ALPHA: f64 = 2.2;
/// d_max must lie in [d_min, MAX_SIZE_RATIO d_min].
pub const MAX_SIZE_RATIO: f64 = 4.0;

/// Safety factor applied to the measured bound.
pub const STABILITY_SAFETY: f64 = 0.8;

/// Largest accepted `numerics.dt_fraction` for damping α when the guard allows overlaps up to
/// `max_overlap_fraction` of the smaller diameter: STABILITY_SAFETY × C(α) × q^{−1/4}, C
/// interpolated linearly in [`TANGENTIAL_STABILITY_TABLE`], capped at [`MAX_DT_FRACTION`].
/// At α = 0.9, q = 0.1 it is ≈ 0.336.
pub fn max_stable_dt_fraction(alpha: f64, max_overlap_fraction: f64) -> f64 {
    let c = interpolate(&TANGENTIAL_STABILITY_TABLE, alpha);
    (STABILITY_SAFETY * c / max_overlap_fraction.sqrt().sqrt()).min(MAX_DT_FRACTION)
}

/// Linear interpolation in a measured table of (x, y) with increasing x, held at the end values
/// outside it.
fn interpolate(table: &[(f64, f64)], x: f64) -> f64 {
    let mut y = table[table.len() - 1].1;
    for w in table.windows(2) {
        if x <= w[1].0 {
            let s = ((x - w[0].0) / (w[1].0 - w[0].0)).clamp(0.0, 1.0);
            y = w[0].1 + s * (w[1].1 - w[0].1);
            break;
        }
    }
    y
}

fn check(parameter: &'static str, value: f64, ok: bool, allowed: &str) -> Result<(), SimError> {
    if ok && value.is_finite() {
        Ok(())
    } else {
        Err(SimError::InvalidParameter {
            parameter,
            value,
            allowed: allowed.to_string(),
        })
    }
}

fn validate_contact(c: &ContactSpec) -> Result<(), SimError> {
    let m = &c.material;
    check(
        "contact.material.youngs_pa",
        m.youngs_pa,
        m.youngs_pa > 0.0,
        "> 0",
    )?;
    check(
        "contact.material.poisson",
        m.poisson,
        m.poisson > -1.0 && m.poisson < 0.5,
        "in (-1, 0.5)",
    )?;
    check(
        "contact.material.density_kg_m3",
        m.density_kg_m3,
        m.density_kg_m3 > 0.0,
        "> 0",
    )?;
    check(
        "contact.mu_p",
        c.mu_p,
        c.mu_p >= 0.0 && c.mu_p <= 10.0,
        "in [0, 10]",
    )?;
    match c.dissipation {
        Dissipation::Alpha(a) => check(
            "contact.dissipation.alpha",
            a,
            (0.0..MAX_ALPHA).contains(&a),
            &format!("in [0, {MAX_ALPHA})"),
        )?,
        Dissipation::Restitution(e) => {
            check(
                "contact.dissipation.restitution",
                e,
                e > 0.0 && e <= 1.0,
                "in (0, 1]",
            )?;
            if alpha_from_restitution(e, c.normal_floor).is_none() {
                return Err(SimError::InvalidParameter {
                    parameter: "contact.dissipation.restitution",
                    value: e,
                    allowed: "a value reachable with the clamped normal floor (about ≥ 0.35)"
                        .into(),
                });
            }
        }
    }
    Ok(())
}

fn validate_numerics(
    n: &Numerics,
    contact: &ContactSpec,
    sizes_d_min: Option<f64>,
) -> Result<(), SimError> {
    check(
        "numerics.max_overlap_fraction",
        n.max_overlap_fraction,
        n.max_overlap_fraction > 0.0 && n.max_overlap_fraction <= 0.5,
        "in (0, 0.5]",
    )?;
    let alpha = resolve_alpha(contact.dissipation, contact.normal_floor).unwrap_or(f64::NAN);
    let bound = max_stable_dt_fraction(alpha, n.max_overlap_fraction);
    check(
        "numerics.dt_fraction",
        n.dt_fraction,
        n.dt_fraction > 0.0 && n.dt_fraction <= bound,
        &format!(
            "in (0, {bound:.4}] (measured stability bound of the tangential mode, in Rayleigh times, for α = {alpha} and max_overlap_fraction = {})",
            n.max_overlap_fraction
        ),
    )?;
    check("numerics.skin_m", n.skin_m, n.skin_m > 0.0, "> 0")?;
    if let Some(d) = sizes_d_min {
        check("numerics.skin_m", n.skin_m, n.skin_m <= d, "≤ d_min")?;
    }
    check(
        "numerics.threads",
        n.threads as f64,
        n.threads >= 1 && n.threads <= 256,
        "in [1, 256]",
    )?;
    check(
        "numerics.max_overlap_fraction",
        n.max_overlap_fraction,
        n.max_overlap_fraction > 0.0 && n.max_overlap_fraction <= 0.5,
        "in (0, 0.5]",
    )
}

fn validate_wall(w: &WallControl) -> Result<(), SimError> {
    check(
        "wall.mass_factor",
        w.mass_factor,
        w.mass_factor > 0.0 && w.mass_factor <= 1e6,
        "in (0, 1e6]",
    )?;
    check(
        "wall.damping_ratio",
        w.damping_ratio,
        w.damping_ratio >= 0.0 && w.damping_ratio <= 100.0,
        "in [0, 100]",
    )
}

fn validate_sizes(s: &SizeDistribution) -> Result<(), SimError> {
    check("sizes.d_min_m", s.d_min_m, s.d_min_m > 0.0, "> 0")?;
    check(
        "sizes.d_max_m",
        s.d_max_m,
        s.d_max_m >= s.d_min_m && s.d_max_m <= MAX_SIZE_RATIO * s.d_min_m,
        "in [d_min, 4 d_min]",
    )
}

/// Checks a pack spec completely (no work is done).
pub fn validate_pack(spec: &PackSpec) -> Result<(), SimError> {
    validate_contact(&spec.contact)?;
    validate_sizes(&spec.sizes)?;
    validate_numerics(&spec.numerics, &spec.contact, Some(spec.sizes.d_min_m))?;
    validate_wall(&spec.wall)?;
    let reach = 2.0 * (spec.sizes.d_max_m + spec.numerics.skin_m);
    check(
        "cell.lx_m",
        spec.cell.lx_m,
        spec.cell.lx_m > reach,
        "> 2 (d_max + skin)",
    )?;
    check(
        "cell.ly_m",
        spec.cell.ly_m,
        spec.cell.ly_m > reach,
        "> 2 (d_max + skin)",
    )?;
    check(
        "cell.n_mobile",
        spec.cell.n_mobile as f64,
        spec.cell.n_mobile >= 1 && spec.cell.n_mobile <= 10_000_000,
        "in [1, 1e7]",
    )?;
    check("sigma_n_pa", spec.sigma_n_pa, spec.sigma_n_pa > 0.0, "> 0")?;
    check(
        "ke_per_sphere_tolerance",
        spec.ke_per_sphere_tolerance,
        spec.ke_per_sphere_tolerance > 0.0,
        "> 0",
    )?;
    let approach_max = max_approach_overlap_fraction(spec.numerics.max_overlap_fraction);
    check(
        "approach_overlap_fraction",
        spec.approach_overlap_fraction,
        spec.approach_overlap_fraction > 0.0 && spec.approach_overlap_fraction <= approach_max,
        &format!(
            "in (0, {approach_max}] (half of numerics.max_overlap_fraction, or the default {})",
            crate::pack::APPROACH_OVERLAP_FRACTION
        ),
    )?;
    check(
        "max_steps",
        spec.max_steps as f64,
        spec.max_steps >= 1,
        "≥ 1",
    )
}

/// Checks a shear spec completely (no work is done).
pub fn validate_shear(spec: &ShearSpec) -> Result<(), SimError> {
    validate_contact(&spec.contact)?;
    validate_numerics(&spec.numerics, &spec.contact, None)?;
    validate_wall(&spec.wall)?;
    check("sigma_n_pa", spec.sigma_n_pa, spec.sigma_n_pa > 0.0, "> 0")?;
    let kappa = crate::material::kappa_from_youngs(&spec.contact.material, spec.sigma_n_pa);
    let bound = max_stable_dt_fraction_friction(spec.contact.mu_p, kappa);
    check(
        "numerics.dt_fraction",
        spec.numerics.dt_fraction,
        spec.numerics.dt_fraction <= bound,
        &format!(
            "in (0, {bound:.4}] (measured stability bound of a sheared cell at μ_p = {} and κ = {kappa:.3e})",
            spec.contact.mu_p
        ),
    )?;
    check(
        "wall_speed_m_s",
        spec.wall_speed_m_s,
        spec.wall_speed_m_s > 0.0,
        "> 0",
    )?;
    check(
        "strain_total",
        spec.strain_total,
        spec.strain_total > 0.0 && spec.strain_total <= 1e6,
        "in (0, 1e6]",
    )?;
    let r = &spec.record;
    if r.bulk_stress && r.sample_every_steps == 0 {
        return Err(SimError::InvalidParameter {
            parameter: "record.bulk_stress",
            value: 1.0,
            allowed: "only with record.sample_every_steps > 0".into(),
        });
    }
    if (r.snapshot_particles || r.snapshot_contacts) && r.snapshot_every_steps == 0 {
        return Err(SimError::InvalidParameter {
            parameter: "record.snapshot_every_steps",
            value: 0.0,
            allowed: "> 0 when snapshots of particles or contacts are requested".into(),
        });
    }
    Ok(())
}
