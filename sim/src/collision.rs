//! Binary head-on collisions run through the real engine (two mobile spheres in a wall-free
//! periodic box): the measured coefficient of restitution and contact time, and the Hertz
//! contact-time formula t_c = 2.868 (m_eff² / (R_eff E_eff² v))^{1/5}.

use crate::contact::ContactLaw;
use crate::error::SimError;
use crate::material::{rayleigh_time_s, resolve_alpha, sphere_mass_kg};
use crate::record::{SphereKind, SphereState};
use crate::spec::{ContactSpec, Material};
use crate::system::{System, SystemConfig, TopWallMode};
use crate::vec3::sub;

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
    let alpha = resolve_alpha(contact.dissipation, contact.normal_floor).ok_or(
        SimError::InvalidParameter {
            parameter: "contact.dissipation",
            value: f64::NAN,
            allowed: "a restitution reachable with this normal floor".into(),
        },
    )?;
    let law = ContactLaw::new(contact, alpha);
    let r = 0.5 * d_m;
    let l = 20.0 * d_m;
    let gap = 2.5 * impact_m_s * dt_s;
    let half = 0.5 * (d_m + gap);
    let spheres = [
        SphereState {
            tag: 0,
            kind: SphereKind::Mobile,
            radius_m: r,
            pos_m: [0.5 * l - half, 0.5 * l, 0.0],
            vel_m_s: [0.5 * impact_m_s, 0.0, 0.0],
            omega_rad_s: [0.0; 3],
        },
        SphereState {
            tag: 1,
            kind: SphereKind::Mobile,
            radius_m: r,
            pos_m: [0.5 * l + half, 0.5 * l, 0.0],
            vel_m_s: [-0.5 * impact_m_s, 0.0, 0.0],
            omega_rad_s: [0.0; 3],
        },
    ];
    let cfg = SystemConfig {
        lx_m: l,
        ly_m: l,
        material: contact.material,
        law,
        dt_s,
        skin_m: 0.25 * d_m,
        threads: 1,
        max_overlap_fraction: 0.5,
        kinetic_energy_limit_j: f64::INFINITY,
        wall_speed_m_s: 0.0,
        top_wall: TopWallMode::Fixed,
        z_bottom_m: -l,
        z_top_m: l,
        top_wall_vz_m_s: 0.0,
    };
    let mut sys = System::new(cfg, &spheres)?;
    let overlap = |s: &System| {
        let st = s.spheres(false);
        let d = sub(st[1].pos_m, st[0].pos_m);
        d_m - (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt()
    };
    let mut prev = overlap(&sys);
    let mut t_in = None;
    let mut max_overlap = 0.0f64;
    let mut contact_steps = 0u64;
    let limit = 1_000_000_000u64.min(
        (1e3 * hertz_contact_time_s(&law, &contact.material, r, r, impact_m_s) / dt_s) as u64
            + 1000,
    );
    for _ in 0..limit {
        sys.advance(1)?;
        let now = overlap(&sys);
        let t = sys.time_s();
        if now > 0.0 {
            contact_steps += 1;
        }
        max_overlap = max_overlap.max(now);
        if t_in.is_none() && prev <= 0.0 && now > 0.0 {
            t_in = Some(t - dt_s * now / (now - prev));
        } else if let Some(t0) = t_in {
            if prev > 0.0 && now <= 0.0 {
                let t_out = t - dt_s * now / (now - prev);
                let st = sys.spheres(false);
                let v_sep = st[1].vel_m_s[0] - st[0].vel_m_s[0];
                return Ok(CollisionOutcome {
                    restitution: v_sep / impact_m_s,
                    contact_time_s: t_out - t0,
                    max_overlap_m: max_overlap,
                    contact_steps,
                });
            }
        }
        prev = now;
    }
    Err(SimError::Unstable {
        step: sys.step_index(),
        tags: vec![0, 1],
        quantity: "collision did not end",
        value: prev,
        limit: 0.0,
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
