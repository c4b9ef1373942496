//! Collisions run through the real engine: two free spheres (head-on or oblique, in a wall-free
//! periodic box) or a free sphere on a glued wall sphere; the measured coefficients of
//! restitution and contact time, and the Hertz contact-time formula
//! t_c = 2.868 (m_eff² / (R_eff E_eff² v))^{1/5}.

use crate::contact::ContactLaw;
use crate::error::SimError;
use crate::material::{rayleigh_time_s, resolve_alpha, sphere_mass_kg};
use crate::record::{SphereKind, SphereState};
use crate::spec::{ContactSpec, Material, WallContactMass};
use crate::system::{System, SystemConfig};
use crate::vec3::{add, cross, dot, norm2, scale, sub};
use crate::wall::TopWallMode;

/// Impact speed used by [`measure_restitution`], m/s (e of this law depends on the impact speed
/// only through the time-step lag, which scales as v^{1/5}).
pub const DEFAULT_IMPACT_SPEED_M_S: f64 = 0.1;

/// Hertz elastic contact time of two spheres of radii `r_i`, `r_j` at relative impact speed
/// `v_m_s`, s.
pub fn hertz_contact_time_s(
    law: &ContactLaw,
    material: &Material,
    r_i: f64,
    r_j: f64,
    v_m_s: f64,
) -> f64 {
    let r_eff = 1.0 / (1.0 / r_i + 1.0 / r_j);
    let m_eff = 1.0 / (1.0 / sphere_mass_kg(material, r_i) + 1.0 / sphere_mass_kg(material, r_j));
    let x = m_eff * m_eff / (r_eff * law.e_eff_pa * law.e_eff_pa * v_m_s);
    2.868 * x.powf(0.2)
}

/// What a binary collision measured.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CollisionOutcome {
    /// Coefficient of restitution: separation speed / approach speed.
    pub restitution: f64,
    /// Contact duration (δ > 0), interpolated to the crossings of δ = 0, s.
    pub contact_time_s: f64,
    /// Largest overlap seen, m.
    pub max_overlap_m: f64,
    /// Steps of contact.
    pub contact_steps: u64,
}

/// Head-on collision of two equal spheres of diameter `d_m` at relative speed `impact_m_s`
/// with time step `dt_s`. Spin-free, so friction plays no part.
pub fn binary_collision(
    contact: &ContactSpec,
    d_m: f64,
    impact_m_s: f64,
    dt_s: f64,
) -> Result<CollisionOutcome, SimError> {
    let imp = Impact {
        d_m,
        normal_speed_m_s: impact_m_s,
        tangential_speed_m_s: 0.0,
        dt_s,
    };
    let o = impact(
        contact,
        ImpactPartner::FreeSphere,
        WallContactMass::Body,
        &imp,
    )?;
    Ok(CollisionOutcome {
        restitution: o.normal_restitution,
        contact_time_s: o.contact_time_s,
        max_overlap_m: o.max_overlap_m,
        contact_steps: o.contact_steps,
    })
}

/// Restitution measured from a binary collision of two spheres of diameter `d_m` at time step
/// `dt_fraction` × (Rayleigh time of `d_m`), impact speed [`DEFAULT_IMPACT_SPEED_M_S`].
/// NaN when the contact spec is unusable.
pub fn measure_restitution(contact: &ContactSpec, d_m: f64, dt_fraction: f64) -> f64 {
    let dt = dt_fraction * rayleigh_time_s(&contact.material, d_m);
    binary_collision(contact, d_m, DEFAULT_IMPACT_SPEED_M_S, dt)
        .map(|o| o.restitution)
        .unwrap_or(f64::NAN)
}

/// What a sphere of [`impact`] hits.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ImpactPartner {
    /// A free mobile sphere of the same size, moving opposite (centre-of-mass frame).
    FreeSphere,
    /// A glued sphere of the prescribed bottom wall (at rest).
    BottomWall,
    /// A glued sphere of a pressure-controlled top wall of mass `mass_kg` (σ_n = 0, undamped,
    /// at rest), hit from below.
    TopWall {
        /// Wall mass M_w, kg.
        mass_kg: f64,
    },
}

/// An oblique impact: a mobile sphere of diameter `d_m`, spin-free, meets its partner (same
/// diameter) with relative normal speed `normal_speed_m_s` and relative tangential speed
/// `tangential_speed_m_s` (along x).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Impact {
    /// Diameter of both spheres, m.
    pub d_m: f64,
    /// Approach speed along the line of centres, m/s.
    pub normal_speed_m_s: f64,
    /// Relative tangential speed of the contact point at first touch, m/s.
    pub tangential_speed_m_s: f64,
    /// Time step, s.
    pub dt_s: f64,
}

/// What an [`impact`] measured, all from relative velocities of the two bodies.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ImpactOutcome {
    /// Normal restitution: separation speed / approach speed along the line of centres.
    pub normal_restitution: f64,
    /// Tangential restitution: contact-point tangential velocity after / before (negative when
    /// it reverses); NaN for a head-on impact.
    pub tangential_restitution: f64,
    /// Contact duration, interpolated to the crossings of δ = 0, s.
    pub contact_time_s: f64,
    /// Largest overlap seen, m.
    pub max_overlap_m: f64,
    /// Steps of contact.
    pub contact_steps: u64,
    /// z momentum of sphere and partner after minus before, kg m/s (only the top wall's z
    /// motion is integrated, so for it this checks the wall equation against the pair force).
    pub momentum_change_z_kg_m_s: f64,
    /// z momentum before, kg m/s (the scale of the above).
    pub momentum_z_kg_m_s: f64,
}

/// Runs one impact of a mobile sphere on `partner` through the real engine, with glued spheres
/// contributing `wall_contact_mass` to the pair's m_eff. Gravity-free; the partner is a wall
/// sphere of kind [`SphereKind::BottomWall`] or [`SphereKind::TopWall`], or a second mobile sphere.
pub fn impact(
    contact: &ContactSpec,
    partner: ImpactPartner,
    wall_contact_mass: WallContactMass,
    imp: &Impact,
) -> Result<ImpactOutcome, SimError> {
    let alpha = resolve_alpha(contact.dissipation, contact.normal_floor).ok_or(
        SimError::InvalidParameter {
            parameter: "contact.dissipation",
            value: f64::NAN,
            allowed: "a restitution reachable with this normal floor".into(),
        },
    )?;
    let law = ContactLaw::new(contact, alpha);
    let (d, vn, vt, dt) = (
        imp.d_m,
        imp.normal_speed_m_s,
        imp.tangential_speed_m_s,
        imp.dt_s,
    );
    let r = 0.5 * d;
    let l = 20.0 * d;
    let gap = 2.5 * vn * dt;
    let (c_x, c_y, c_z) = (0.5 * l, 0.5 * l, 0.0);
    // The mobile sphere comes along −z onto a bottom-wall or free sphere and along +z onto a
    // top-wall sphere; `side` is the sign of its offset from the partner.
    let side = if matches!(partner, ImpactPartner::TopWall { .. }) {
        -1.0
    } else {
        1.0
    };
    let (v_mobile, v_partner) = match partner {
        ImpactPartner::FreeSphere => ([0.5 * vt, 0.0, -0.5 * vn], [-0.5 * vt, 0.0, 0.5 * vn]),
        _ => ([vt, 0.0, -side * vn], [0.0; 3]),
    };
    let partner_kind = match partner {
        ImpactPartner::FreeSphere => SphereKind::Mobile,
        ImpactPartner::BottomWall => SphereKind::BottomWall,
        ImpactPartner::TopWall { .. } => SphereKind::TopWall,
    };
    let spheres = [
        SphereState {
            tag: 0,
            kind: SphereKind::Mobile,
            radius_m: r,
            pos_m: [c_x, c_y, c_z + side * (d + gap)],
            vel_m_s: v_mobile,
            omega_rad_s: [0.0; 3],
        },
        SphereState {
            tag: 1,
            kind: partner_kind,
            radius_m: r,
            pos_m: [c_x, c_y, c_z],
            vel_m_s: v_partner,
            omega_rad_s: [0.0; 3],
        },
    ];
    let top_wall = match partner {
        ImpactPartner::TopWall { mass_kg } => TopWallMode::Pressure {
            sigma_n_pa: 0.0,
            mass_kg,
            damping_n_s_m: 0.0,
        },
        _ => TopWallMode::Fixed,
    };
    let cfg = SystemConfig {
        lx_m: l,
        ly_m: l,
        material: contact.material,
        law,
        dt_s: dt,
        skin_m: 0.25 * d,
        threads: 1,
        max_overlap_fraction: 0.5,
        kinetic_energy_limit_j: f64::INFINITY,
        wall_speed_m_s: 0.0,
        top_wall,
        z_bottom_m: c_z,
        z_top_m: c_z,
        top_wall_vz_m_s: 0.0,
        wall_contact_mass,
    };
    let m = sphere_mass_kg(&contact.material, r);
    let partner_mass = match partner {
        ImpactPartner::FreeSphere => m,
        ImpactPartner::TopWall { mass_kg } => mass_kg,
        ImpactPartner::BottomWall => 0.0,
    };
    let mut sys = System::new(cfg, &spheres)?;
    let state = |s: &System| {
        let st = s.spheres(false);
        let mut v1 = st[1].vel_m_s;
        if partner_kind == SphereKind::TopWall {
            v1[2] = s.top_wall_vz_m_s();
        }
        (st[0], st[1], v1)
    };
    let overlap = |s: &System| {
        let (a, b, _) = state(s);
        d - norm2(sub(a.pos_m, b.pos_m)).sqrt()
    };
    let momentum_z = |s: &System| {
        let (a, _, v1) = state(s);
        m * a.vel_m_s[2] + partner_mass * v1[2]
    };
    let p0 = momentum_z(&sys);
    let mut prev = overlap(&sys);
    let mut t_in = None;
    let (mut max_overlap, mut contact_steps) = (0.0f64, 0u64);
    let limit = (1e3 * hertz_contact_time_s(&law, &contact.material, r, r, vn) / dt) as u64 + 1000;
    for _ in 0..limit.min(1_000_000_000) {
        sys.advance(1)?;
        let now = overlap(&sys);
        let t = sys.time_s();
        if now > 0.0 {
            contact_steps += 1;
        }
        max_overlap = max_overlap.max(now);
        if t_in.is_none() && prev <= 0.0 && now > 0.0 {
            t_in = Some(t - dt * now / (now - prev));
        } else if let Some(t0) = t_in {
            if prev > 0.0 && now <= 0.0 {
                let (a, b, v1) = state(&sys);
                let branch = sub(a.pos_m, b.pos_m);
                let n = scale(branch, 1.0 / norm2(branch).sqrt());
                let v_rel = sub(a.vel_m_s, v1);
                let spin = add(scale(a.omega_rad_s, r), scale(b.omega_rad_s, r));
                let v_c = sub(v_rel, cross(spin, n));
                let v_c_t = sub(v_c, scale(n, dot(v_c, n)));
                return Ok(ImpactOutcome {
                    normal_restitution: dot(v_rel, n) / vn,
                    tangential_restitution: if vt == 0.0 { f64::NAN } else { v_c_t[0] / vt },
                    contact_time_s: t - dt * now / (now - prev) - t0,
                    max_overlap_m: max_overlap,
                    contact_steps,
                    momentum_change_z_kg_m_s: momentum_z(&sys) - p0,
                    momentum_z_kg_m_s: p0,
                });
            }
        }
        prev = now;
    }
    Err(SimError::Unstable {
        step: sys.step_index(),
        tags: vec![0, 1],
        quantity: "impact did not end",
        value: prev,
        limit: 0.0,
    })
}
