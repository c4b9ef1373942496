//! The pack stage: rough walls, random non-overlapping insertion into a dilute column, and
//! compression by the top wall at σ_n until the kinetic energy has decayed.
//!
//! Protocol (every constant here is part of the spec of a packing):
//! 1. One ChaCha12 stream from the case seed draws, in order, the bottom wall, the top wall
//!    (see `wall`) and the mobile spheres. Bottom plane z = 0.
//! 2. Insertion: diameters uniform in [d_min, d_max], centres uniform in a column of
//!    solid fraction [`INSERT_SOLID_FRACTION`] kept d_max/2 + R clear of both wall planes,
//!    each sphere retried up to [`INSERT_ATTEMPTS`] times. Spheres start at rest. Tags: bottom
//!    wall spheres first, then mobile spheres, then top wall spheres; within each group sorted
//!    spatially (z slab, y row, x) for cache locality.
//! 3. Approach: the top wall is driven kinematically: it moves down at the speed
//!    [`approach_speed_m_s`] (the impact speed giving a Hertz overlap of
//!    `PackSpec::approach_overlap_fraction` d̄ for two mean spheres, by default
//!    [`APPROACH_OVERLAP_FRACTION`]) while its contact force is below
//!    σ_n L_x L_y and stands still while it is above, until the force has stayed ≥ σ_n L_x L_y
//!    for two binary contact times (Hertz, two mean spheres at the approach speed) in a row,
//!    longer than any single impact lasts.
//! 4. Pressure control: the wall is stopped (ż = 0) and then obeys M_w z̈ = F_z − σ_n L_x L_y −
//!    c_w ż (see [`crate::wall::TopWallMode::pressure_control`]), until, at a check every [`SETTLE_CHECK_EVERY`]
//!    steps, the mobile translational kinetic energy per sphere (spin is left out: a rattler
//!    without contacts keeps its spin forever) and the wall's kinetic energy per mobile
//!    sphere are both below `ke_per_sphere_tolerance` σ_n d̄³ and |F_z − σ_n L_x L_y| ≤
//!    [`SETTLE_FORCE_TOLERANCE`] σ_n L_x L_y.
//! 5. The settling's dynamics (`PackSpec::settle`): plain velocity Verlet
//!    ([`SettleDynamics::Inertial`], every packing before 18 Dec 2026), or FIRE
//!    ([`SettleDynamics::Fire`], [`crate::relax`]): the same equations of motion with FIRE's
//!    steering and halts after every step and its step growing from the manifest's dt up to
//!    [`fire_dt_max_fraction`]. The end criterion is the same, and under FIRE it also asks for
//!    [`SETTLE_CHECK_EVERY`] steps since the last halt: just after one every velocity is zero,
//!    and a kinetic energy below tolerance after that many free steps bounds the residual
//!    forces. A packing's end state is a force balance, which does not depend on the step that
//!    reached it; measured against the inertial settling in docs/measurements.md §25.

use crate::contact::ContactLaw;
use crate::error::SimError;
use crate::material::{rayleigh_time_s, resolve_alpha, sphere_mass_kg};
use crate::neighbor::min_image;
use crate::record::{Packing, SphereKind, SphereState};
use crate::relax::Fire;
use crate::rng::CaseRng;
use crate::spec::{Material, PackSpec, SettleDynamics, SizeDistribution};
use crate::system::{System, SystemConfig};
use crate::validate::{max_stable_dt_fraction, max_stable_dt_fraction_friction, validate_pack};
use crate::wall::{layer, Disk, TopWallMode};

/// Solid fraction of the dilute insertion column.
pub const INSERT_SOLID_FRACTION: f64 = 0.30;

/// The insertion column grows by 1.5× per failed insertion up to this factor (≈ 5×, an
/// insertion solid fraction of 0.06) before the pack stage gives up with `InsertionFailed`.
pub const INSERT_COLUMN_GROWTH_LIMIT: f64 = 5.0;
/// Placement attempts per sphere before insertion fails.
pub const INSERT_ATTEMPTS: usize = 100_000;
/// Overlap (fraction of d̄) of a binary impact at the approach speed: the default of
/// `PackSpec::approach_overlap_fraction` (`protocol.pack_approach_overlap`).
pub const APPROACH_OVERLAP_FRACTION: f64 = 0.005;
/// Steps between settling checks.
pub const SETTLE_CHECK_EVERY: u64 = 100;
/// Relative tolerance on the wall force at the settling check.
pub const SETTLE_FORCE_TOLERANCE: f64 = 0.05;
/// FIRE's step grows to at most this multiple of the manifest's dt, and never above the
/// largest dt manifest validation would accept for this contact law ([`fire_dt_max_fraction`]).
pub const FIRE_DT_GROWTH_LIMIT: f64 = 2.0;

/// The largest dt fraction (of the Rayleigh time of a d_min sphere) a FIRE settling may grow
/// to: [`FIRE_DT_GROWTH_LIMIT`] × the spec's, capped by the measured stability bounds that
/// manifest validation puts on `numerics.dt_fraction`, taken at the pack's own contact law: the
/// tangential mode at this α and overlap guard, and the sheared-cell bound at the pack's μ_p
/// (it binds only above μ_p = 1). At α = 0.9: 0.40 t_R with the guard at 0.05 (standard), 0.336
/// at 0.1.
pub fn fire_dt_max_fraction(spec: &PackSpec) -> f64 {
    let c = &spec.contact;
    let alpha = resolve_alpha(c.dissipation, c.normal_floor).unwrap_or(f64::NAN);
    let kappa = crate::material::kappa_from_youngs(&c.material, spec.sigma_n_pa);
    (FIRE_DT_GROWTH_LIMIT * spec.numerics.dt_fraction)
        .min(max_stable_dt_fraction(
            alpha,
            spec.numerics.max_overlap_fraction,
        ))
        .min(max_stable_dt_fraction_friction(c.mu_p, kappa))
        .max(spec.numerics.dt_fraction)
}

/// Mean sphere volume of a uniform diameter distribution, π/6 ⟨d³⟩, m³.
pub fn mean_sphere_volume_m3(sizes: &SizeDistribution) -> f64 {
    let (a, b) = (sizes.d_min_m, sizes.d_max_m);
    let mean_d3 = if b > a {
        (b.powi(4) - a.powi(4)) / (4.0 * (b - a))
    } else {
        a * a * a
    };
    std::f64::consts::PI / 6.0 * mean_d3
}

/// Mean diameter d̄ = (d_min + d_max)/2, m.
pub fn mean_diameter_m(sizes: &SizeDistribution) -> f64 {
    0.5 * (sizes.d_min_m + sizes.d_max_m)
}

/// Impact speed at which two mean spheres reach a Hertz overlap δ = f d̄ (f =
/// `overlap_fraction`):
/// v = √(16 E_eff √R_eff δ^{5/2} / (15 m_eff)), m/s.
pub fn approach_speed_m_s(
    law: &ContactLaw,
    material: &Material,
    sizes: &SizeDistribution,
    overlap_fraction: f64,
) -> f64 {
    let d = mean_diameter_m(sizes);
    let r_eff = 0.25 * d;
    let m_eff = 0.5 * sphere_mass_kg(material, 0.5 * d);
    let delta = overlap_fraction * d;
    (16.0 * law.e_eff_pa * r_eff.sqrt() * delta * delta * delta.sqrt() / (15.0 * m_eff)).sqrt()
}

/// The spatial tag order of centres `a` and `b` (x, y, z): by z slab of width `cell`, then y
/// row, then x.
fn spatial_order(a: [f64; 3], b: [f64; 3], cell: f64) -> std::cmp::Ordering {
    let slab = |p: [f64; 3]| ((p[2] / cell).floor() as i64, (p[1] / cell).floor() as i64);
    slab(a).cmp(&slab(b)).then(a[0].total_cmp(&b[0]))
}

fn spatial_sort(items: &mut [(f64, f64, f64, f64)], cell: f64) {
    items.sort_by(|a, b| spatial_order([a.0, a.1, a.2], [b.0, b.1, b.2], cell));
}

/// `packing` repeated `nx` × `ny` times in x and y (a cell of nx L_x × ny L_y with the same
/// local structure, velocities included), tags re-sorted spatially within each kind as
/// [`pack`] sorts them (bottom wall, mobile, top wall). What the engine benchmark's large
/// cells are: every sphere has the neighbourhood it has in the small cell, so only the cell's
/// size differs. `tile(p, 1, 1)` is `p` re-tagged spatially.
pub fn tile(packing: &Packing, nx: usize, ny: usize) -> Packing {
    let (lx, ly) = (packing.lx_m, packing.ly_m);
    let cell = packing
        .spheres
        .iter()
        .map(|s| 2.0 * s.radius_m)
        .fold(0.0f64, f64::max);
    let mut spheres = Vec::with_capacity(packing.spheres.len() * nx * ny);
    for kind in [
        SphereKind::BottomWall,
        SphereKind::Mobile,
        SphereKind::TopWall,
    ] {
        let mut copies: Vec<SphereState> = Vec::new();
        for s in packing.spheres.iter().filter(|s| s.kind == kind) {
            for ix in 0..nx {
                for iy in 0..ny {
                    let mut c = *s;
                    c.pos_m[0] += ix as f64 * lx;
                    c.pos_m[1] += iy as f64 * ly;
                    copies.push(c);
                }
            }
        }
        copies.sort_by(|a, b| spatial_order(a.pos_m, b.pos_m, cell));
        spheres.extend(copies);
    }
    for (k, s) in spheres.iter_mut().enumerate() {
        s.tag = k as u32;
    }
    Packing {
        lx_m: nx as f64 * lx,
        ly_m: ny as f64 * ly,
        spheres,
        ..packing.clone()
    }
}

/// Random non-overlapping insertion of `n` spheres with centres in z ∈ [z_lo + R, z_hi − R].
/// Returns (x, y, z, r).
fn insert_spheres(
    rng: &mut CaseRng,
    sizes: &SizeDistribution,
    lx: f64,
    ly: f64,
    z_lo: f64,
    z_hi: f64,
    n: usize,
) -> Result<Vec<(f64, f64, f64, f64)>, SimError> {
    let cell = sizes.d_max_m;
    let nx = ((lx / cell).floor() as usize).max(1);
    let ny = ((ly / cell).floor() as usize).max(1);
    let nz = (((z_hi - z_lo) / cell).floor() as usize).max(1);
    let mut grid: Vec<Vec<u32>> = vec![Vec::new(); nx * ny * nz];
    let mut out: Vec<(f64, f64, f64, f64)> = Vec::with_capacity(n);
    let idx = |x: f64, y: f64, z: f64| -> (usize, usize, usize) {
        (
            ((x / lx * nx as f64) as usize).min(nx - 1),
            ((y / ly * ny as f64) as usize).min(ny - 1),
            (((z - z_lo) / (z_hi - z_lo) * nz as f64).max(0.0) as usize).min(nz - 1),
        )
    };
    let mut cells: Vec<usize> = Vec::with_capacity(27);
    for _ in 0..n {
        let r = 0.5 * rng.uniform_in(sizes.d_min_m, sizes.d_max_m);
        let mut placed = false;
        for _ in 0..INSERT_ATTEMPTS {
            let x = rng.uniform_in(0.0, lx);
            let y = rng.uniform_in(0.0, ly);
            let z = rng.uniform_in(z_lo + r, z_hi - r);
            let (ix, iy, iz) = idx(x, y, z);
            cells.clear();
            for dz in [-1i64, 0, 1] {
                let kz = iz as i64 + dz;
                if kz < 0 || kz >= nz as i64 {
                    continue;
                }
                for dy in [-1i64, 0, 1] {
                    let ky = (iy as i64 + dy).rem_euclid(ny as i64) as usize;
                    for dx in [-1i64, 0, 1] {
                        let kx = (ix as i64 + dx).rem_euclid(nx as i64) as usize;
                        let c = (kz as usize * ny + ky) * nx + kx;
                        if !cells.contains(&c) {
                            cells.push(c);
                        }
                    }
                }
            }
            let free = cells.iter().all(|&c| {
                grid[c].iter().all(|&k| {
                    let (xk, yk, zk, rk) = out[k as usize];
                    let dx = min_image(x - xk, lx);
                    let dy = min_image(y - yk, ly);
                    let dz = z - zk;
                    dx * dx + dy * dy + dz * dz >= (r + rk) * (r + rk)
                })
            });
            if free {
                grid[(iz * ny + iy) * nx + ix].push(out.len() as u32);
                out.push((x, y, z, r));
                placed = true;
                break;
            }
        }
        if !placed {
            return Err(SimError::InsertionFailed {
                placed: out.len(),
                requested: n,
            });
        }
    }
    Ok(out)
}

fn wall_spheres(
    disks: &[Disk],
    z: f64,
    kind: SphereKind,
    cell: f64,
    first_tag: u32,
) -> Vec<SphereState> {
    let mut items: Vec<(f64, f64, f64, f64)> =
        disks.iter().map(|&(x, y, r)| (x, y, z, r)).collect();
    spatial_sort(&mut items, cell);
    items
        .iter()
        .enumerate()
        .map(|(k, &(x, y, z, r))| SphereState {
            tag: first_tag + k as u32,
            kind,
            radius_m: r,
            pos_m: [x, y, z],
            vel_m_s: [0.0; 3],
            omega_rad_s: [0.0; 3],
        })
        .collect()
}

/// Where a running pack stands, reported every [`SETTLE_CHECK_EVERY`] steps.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum PackProgress {
    /// The top wall approaches: the gap between the wall planes, as a fraction of its start.
    Approach {
        /// Steps so far.
        steps: u64,
        /// Current gap / gap at insertion (1 → about 0.3 when the column is dense).
        gap_fraction: f64,
    },
    /// Pressure control: the settling measures against their tolerances.
    Settle {
        /// Steps so far.
        steps: u64,
        /// Mobile translational kinetic energy per sphere, in σ_n d̄³.
        ke_per_sphere: f64,
        /// The tolerance it must fall below (`PackSpec::ke_per_sphere_tolerance`).
        tolerance: f64,
        /// |F_z − σ_n L_x L_y| / (σ_n L_x L_y) on the top wall.
        force_error: f64,
    },
}

/// Settle-phase steps per approach step assumed by [`estimated_steps`]. The settle phase ends
/// on a kinetic-energy criterion, so its length is only known afterwards; measured on quick's
/// packing (700 mobile spheres, κ = 2e3): 46 384 steps in all against an approach estimate of
/// 12 062, i.e. a settle phase ≈ 2.8 approaches.
pub const SETTLE_STEPS_PER_APPROACH_STEP: f64 = 2.8;

/// The number of spheres [`pack`] builds for `spec` (bottom wall, mobile, top wall): the walls
/// are the first draws of the case's stream, so drawing them alone gives the exact count.
pub fn sphere_count(spec: &PackSpec) -> usize {
    let mut rng = CaseRng::new(spec.seed);
    let (lx, ly) = (spec.cell.lx_m, spec.cell.ly_m);
    let bottom = layer(&mut rng, &spec.sizes, lx, ly, &spec.wall.layer).len();
    let top = layer(&mut rng, &spec.sizes, lx, ly, &spec.wall.layer).len();
    bottom + spec.cell.n_mobile + top
}

/// A planning estimate of the steps [`pack`] takes: the approach at [`approach_speed_m_s`]
/// from the insertion column down to the gap at solid fraction 0.6, the two-contact-time hold,
/// and a settle phase of [`SETTLE_STEPS_PER_APPROACH_STEP`] approaches; capped at
/// `max_steps`. `None` when the spec has no valid contact law. The settle term is calibrated
/// on the inertial settling with the default approach; it does not know the settling scheme,
/// so it overestimates a FIRE packing of a tall cell and underestimates an inertial one after a
/// faster approach (docs/measurements.md §25).
pub fn estimated_steps(spec: &PackSpec) -> Option<u64> {
    let c = &spec.contact;
    let law = ContactLaw::new(c, resolve_alpha(c.dissipation, c.normal_floor)?);
    let sizes = spec.sizes;
    let material = c.material;
    let area = spec.cell.lx_m * spec.cell.ly_m;
    let d_mean = mean_diameter_m(&sizes);
    let h_solid = spec.cell.n_mobile as f64 * mean_sphere_volume_m3(&sizes) / area;
    // Wall planes at insertion and (about) at the end.
    let gap_start = h_solid / INSERT_SOLID_FRACTION + 2.0 * sizes.d_max_m;
    let gap_end = h_solid / 0.6 + d_mean;
    let dt = spec.numerics.dt_fraction * rayleigh_time_s(&material, sizes.d_min_m);
    let v_app = approach_speed_m_s(&law, &material, &sizes, spec.approach_overlap_fraction);
    let t_c =
        crate::collision::hertz_contact_time_s(&law, &material, 0.5 * d_mean, 0.5 * d_mean, v_app);
    let approach = ((gap_start - gap_end).max(0.0) / (v_app * dt)).ceil();
    let hold = (2.0 * t_c / dt).ceil();
    let total = approach * (1.0 + SETTLE_STEPS_PER_APPROACH_STEP) + hold;
    (total.is_finite() && total >= 0.0).then(|| (total as u64).min(spec.max_steps))
}

/// Builds walls, inserts the mobile spheres and compresses them at σ_n (module docs).
pub fn pack(spec: &PackSpec) -> Result<Packing, SimError> {
    pack_observed(spec, &mut |_| {})
}

/// [`pack`], reporting its progress to `observe` (which cannot change the result).
pub fn pack_observed(
    spec: &PackSpec,
    observe: &mut dyn FnMut(PackProgress),
) -> Result<Packing, SimError> {
    validate_pack(spec)?;
    let c = &spec.contact;
    let alpha = resolve_alpha(c.dissipation, c.normal_floor).ok_or(SimError::InvalidParameter {
        parameter: "contact.dissipation",
        value: f64::NAN,
        allowed: "a restitution reachable with this normal floor".into(),
    })?;
    let law = ContactLaw::new(c, alpha);
    let sizes = spec.sizes;
    let (lx, ly) = (spec.cell.lx_m, spec.cell.ly_m);
    let area = lx * ly;
    let d_mean = mean_diameter_m(&sizes);
    let mut rng = CaseRng::new(spec.seed);
    let bottom = layer(&mut rng, &sizes, lx, ly, &spec.wall.layer);
    let top = layer(&mut rng, &sizes, lx, ly, &spec.wall.layer);
    let n = spec.cell.n_mobile;
    let h_solid = n as f64 * mean_sphere_volume_m3(&sizes) / area;
    let z_bottom = 0.0;
    let z_lo = z_bottom + 0.5 * sizes.d_max_m;
    // A wide size distribution may not fit the column at INSERT_SOLID_FRACTION (random
    // insertion jams before the last large spheres find room): the column grows by 1.5× and
    // insertion goes on from the same stream. A packing that fits at once is what it always
    // was (the first factor is 1 exactly).
    let mut factor = 1.0;
    let (h_col, mut mobile) = loop {
        let h_col = h_solid / INSERT_SOLID_FRACTION * factor + sizes.d_max_m;
        match insert_spheres(&mut rng, &sizes, lx, ly, z_lo, z_lo + h_col, n) {
            Ok(m) => break (h_col, m),
            Err(SimError::InsertionFailed { .. }) if factor < INSERT_COLUMN_GROWTH_LIMIT => {
                factor *= 1.5;
            }
            Err(e) => return Err(e),
        }
    };
    let z_hi = z_lo + h_col;
    let z_top = z_hi + 0.5 * sizes.d_max_m;
    spatial_sort(&mut mobile, sizes.d_max_m);

    let mut spheres = wall_spheres(&bottom, z_bottom, SphereKind::BottomWall, sizes.d_max_m, 0);
    let nb = spheres.len() as u32;
    spheres.extend(
        mobile
            .iter()
            .enumerate()
            .map(|(k, &(x, y, z, r))| SphereState {
                tag: nb + k as u32,
                kind: SphereKind::Mobile,
                radius_m: r,
                pos_m: [x, y, z],
                vel_m_s: [0.0; 3],
                omega_rad_s: [0.0; 3],
            }),
    );
    let n_top = top.len();
    spheres.extend(wall_spheres(
        &top,
        z_top,
        SphereKind::TopWall,
        sizes.d_max_m,
        nb + n as u32,
    ));

    let material = c.material;
    let mean_mass = material.density_kg_m3 * mean_sphere_volume_m3(&sizes);
    let pressure = TopWallMode::pressure_control(
        &spec.wall,
        &law,
        mean_mass,
        n_top,
        d_mean,
        area,
        h_solid / 0.6,
        spec.sigma_n_pa,
    );
    let wall_mass = pressure.mass_kg();
    let dt = spec.numerics.dt_fraction * rayleigh_time_s(&material, sizes.d_min_m);
    let v_app = approach_speed_m_s(&law, &material, &sizes, spec.approach_overlap_fraction);
    let load = spec.sigma_n_pa * area;
    let ke_limit = 10.0 * load * h_col + n as f64 * mean_mass * v_app * v_app;
    let mut cfg = SystemConfig {
        lx_m: lx,
        ly_m: ly,
        material,
        law,
        dt_s: dt,
        skin_m: spec.numerics.skin_m,
        threads: spec.numerics.threads,
        max_overlap_fraction: spec.numerics.max_overlap_fraction,
        kinetic_energy_limit_j: ke_limit,
        wall_speed_m_s: 0.0,
        top_wall: TopWallMode::Fixed,
        z_bottom_m: z_bottom,
        z_top_m: z_top,
        top_wall_vz_m_s: -v_app,
        wall_contact_mass: spec.wall.contact_mass,
    };
    let mut sys = System::new(cfg, &spheres)?;
    // Approach at constant speed.
    let t_c =
        crate::collision::hertz_contact_time_s(&law, &material, 0.5 * d_mean, 0.5 * d_mean, v_app);
    let hold_steps = (2.0 * t_c / dt).ceil() as u64;
    let mut hold = 0u64;
    let mut steps = 0u64;
    if hold_steps > 0 {
        let mut out_of_steps = false;
        steps = sys.advance_each(|sys| {
            if steps + 1 >= spec.max_steps {
                out_of_steps = true;
            }
            steps += 1;
            if steps.is_multiple_of(SETTLE_CHECK_EVERY) {
                observe(PackProgress::Approach {
                    steps,
                    gap_fraction: (sys.z_top_m() - z_bottom) / (z_top - z_bottom),
                });
            }
            if sys.wall_force_n(SphereKind::TopWall)[2] >= load {
                hold += 1;
                sys.set_fixed_top_wall_vz(0.0);
            } else {
                hold = 0;
                sys.set_fixed_top_wall_vz(-v_app);
            }
            Ok(hold < hold_steps && !out_of_steps)
        })?;
        if hold < hold_steps {
            return Err(not_settled(
                &sys,
                steps,
                "approach of the top wall",
                n,
                wall_mass,
                spec,
                d_mean,
            ));
        }
    }
    // Pressure control from rest.
    cfg.top_wall = pressure;
    cfg.z_top_m = sys.z_top_m();
    cfg.top_wall_vz_m_s = 0.0;
    let state = sys.spheres(false);
    let mut sys = System::new(cfg, &state)?;
    let ke_scale = spec.sigma_n_pa * d_mean * d_mean * d_mean;
    // The settling's dynamics: FIRE's state, or none for plain velocity Verlet.
    let mut fire = match spec.settle {
        SettleDynamics::Inertial => None,
        SettleDynamics::Fire => Some(Fire::new(
            dt,
            fire_dt_max_fraction(spec) * rayleigh_time_s(&material, sizes.d_min_m),
        )),
    };
    loop {
        let chunk = SETTLE_CHECK_EVERY.min(spec.max_steps.saturating_sub(steps));
        if chunk == 0 {
            return Err(not_settled(
                &sys, steps, "settling", n, wall_mass, spec, d_mean,
            ));
        }
        match &mut fire {
            None => sys.advance(chunk)?,
            Some(fire) => {
                let mut left = chunk;
                sys.advance_each(|sys| {
                    fire.after_step(sys);
                    left -= 1;
                    Ok(left > 0)
                })?;
            }
        }
        steps += chunk;
        let ke_per = sys.kinetic_energy_j().0 / n as f64 / ke_scale;
        let wall_ke_per = 0.5 * wall_mass * sys.top_wall_vz_m_s().powi(2) / n as f64 / ke_scale;
        let fz = sys.wall_force_n(SphereKind::TopWall)[2];
        // Right after a FIRE halt every velocity is zero: a kinetic energy means something (to
        // the end test and to a progress bar) only a check interval after the last halt.
        let free = fire
            .as_ref()
            .is_none_or(|f| f.steps_since_halt() >= SETTLE_CHECK_EVERY);
        if free {
            observe(PackProgress::Settle {
                steps,
                ke_per_sphere: ke_per,
                tolerance: spec.ke_per_sphere_tolerance,
                force_error: (fz - load).abs() / load,
            });
        }
        if free
            && ke_per < spec.ke_per_sphere_tolerance
            && wall_ke_per < spec.ke_per_sphere_tolerance
            && (fz - load).abs() <= SETTLE_FORCE_TOLERANCE * load
        {
            break;
        }
    }
    let (et, er) = sys.kinetic_energy_j();
    Ok(Packing {
        lx_m: lx,
        ly_m: ly,
        z_bottom_m: z_bottom,
        z_top_m: sys.z_top_m(),
        top_wall_vz_m_s: sys.top_wall_vz_m_s(),
        spheres: sys.spheres(true),
        steps,
        final_kinetic_energy_j: et + er,
    })
}

/// The typed error of a compression that ran out of steps, with every settling criterion.
fn not_settled(
    sys: &System,
    steps: u64,
    phase: &'static str,
    n: usize,
    wall_mass_kg: f64,
    spec: &PackSpec,
    d_mean: f64,
) -> SimError {
    let ke_scale = spec.sigma_n_pa * d_mean.powi(3) * n as f64;
    let load = spec.sigma_n_pa * sys.config().lx_m * sys.config().ly_m;
    SimError::PackingNotSettled {
        steps,
        phase,
        kinetic_energy_per_sphere: sys.kinetic_energy_j().0 / ke_scale,
        wall_kinetic_energy_per_sphere: 0.5 * wall_mass_kg * sys.top_wall_vz_m_s().powi(2)
            / ke_scale,
        tolerance: spec.ke_per_sphere_tolerance,
        force_error: (sys.wall_force_n(SphereKind::TopWall)[2] - load).abs() / load,
        force_tolerance: SETTLE_FORCE_TOLERANCE,
    }
}
