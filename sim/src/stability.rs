//! The probe behind [`crate::validate::TANGENTIAL_STABILITY_TABLE`]: a mobile sphere squeezed
//! between a bottom and a top glued sphere at overlap q d on each side, nudged tangentially. With
//! a large μ_p it sticks, so the undamped-enough tangential spring is the fastest mode and the
//! one that limits dt. Shared by the scan example and the test that re-measures the bound.

use crate::contact::ContactLaw;
use crate::material::rayleigh_time_s;
use crate::record::{SphereKind, SphereState};
use crate::spec::{ContactSpec, WallContactMass};
use crate::system::{System, SystemConfig, TopWallMode};

/// True when the squeezed sphere (diameter 2 mm, overlap `q` of its diameter on each side)
/// diverges within 20 000 steps of dt = `dt_fraction` Rayleigh times: the engine's guard trips
/// or its speed exceeds 1 m/s (it starts at 1e-4 m/s).
pub fn stuck_contact_diverges(contact: &ContactSpec, alpha: f64, q: f64, dt_fraction: f64) -> bool {
    let (d, r) = (2e-3, 1e-3);
    let gap = 2.0 * d - 2.0 * q * d; // top centre z
    let l = 10.0 * d;
    let sp = |tag, kind, z, vx| SphereState {
        tag,
        kind,
        radius_m: r,
        pos_m: [l / 2.0, l / 2.0, z],
        vel_m_s: [vx, 0.0, 0.0],
        omega_rad_s: [0.0; 3],
    };
    let spheres = [
        sp(0, SphereKind::BottomWall, 0.0, 0.0),
        sp(1, SphereKind::Mobile, 0.5 * gap, 1e-4),
        sp(2, SphereKind::TopWall, gap, 0.0),
    ];
    let cfg = SystemConfig {
        lx_m: l,
        ly_m: l,
        material: contact.material,
        law: ContactLaw::new(contact, alpha),
        dt_s: dt_fraction * rayleigh_time_s(&contact.material, d),
        skin_m: 0.25e-3,
        threads: 1,
        max_overlap_fraction: 0.5,
        kinetic_energy_limit_j: f64::INFINITY,
        wall_speed_m_s: 0.0,
        top_wall: TopWallMode::Fixed,
        z_bottom_m: 0.0,
        z_top_m: gap,
        top_wall_vz_m_s: 0.0,
        wall_contact_mass: WallContactMass::Body,
    };
    let mut s = System::new(cfg, &spheres).expect("the probe scene is valid");
    for _ in 0..200 {
        if s.advance(100).is_err() {
            return true;
        }
        let v = s.spheres(false)[1].vel_m_s;
        if (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt() > 1.0 {
            return true;
        }
    }
    false
}
