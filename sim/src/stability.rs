//! The probe behind [`crate::validate::TANGENTIAL_STABILITY_TABLE`]: a mobile sphere squeezed
//! between a bottom and a top glued sphere at overlap q d on each side, nudged tangentially. With
//! a large μ_p it sticks, so the undamped-enough tangential spring is the fastest mode and the
//! one that limits dt. Shared by the scan example and the test that re-measures the bound.
//!
//! Also the sheared-cell probe behind [`crate::validate::FRICTION_STABILITY_TABLE`]: a small
//! dense cell sheared at I = 0.1, which at μ_p > 1 goes unstable below the squeezed-sphere bound.

use crate::contact::ContactLaw;
use crate::material::rayleigh_time_s;
use crate::record::{SphereKind, SphereState};
use crate::spec::{ContactSpec, WallContactMass};
use crate::system::{System, SystemConfig};
use crate::wall::TopWallMode;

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

/// The sheared-cell probe's wall control and numerics (guard `q`).
fn cell_numerics(dt_fraction: f64, q: f64) -> crate::spec::Numerics {
    crate::spec::Numerics {
        dt_fraction,
        skin_m: 2.5e-4,
        threads: 1,
        max_overlap_fraction: q,
    }
}

const CELL_WALL: crate::spec::WallControl = crate::spec::WallControl {
    mass_factor: 1.0,
    damping_ratio: 0.5,
    contact_mass: WallContactMass::Body,
    layer: crate::spec::WallLayer::NO_PASSABLE_HOLES,
};

fn cell_contact(kappa: f64, mu_p: f64) -> ContactSpec {
    ContactSpec {
        material: crate::spec::Material {
            youngs_pa: crate::material::youngs_from_kappa(kappa, 0.2, 100.0),
            poisson: 0.2,
            density_kg_m3: 2650.0,
        },
        dissipation: crate::spec::Dissipation::Alpha(0.9),
        normal_floor: crate::spec::NormalFloor::Unclamped,
        mu_p,
    }
}

/// The sheared-cell probe's packing: 200 mobile spheres (2.0–2.5 mm) in a 7 × 7 d̄ footprint
/// at σ_n = 100 Pa and stiffness number `kappa`, packed frictionless at dt 0.1 t_R.
pub fn stability_cell_packing(kappa: f64) -> Result<crate::record::Packing, crate::SimError> {
    crate::pack::pack(&crate::spec::PackSpec {
        contact: cell_contact(kappa, 0.0),
        sizes: crate::spec::SizeDistribution {
            d_min_m: 2.0e-3,
            d_max_m: 2.5e-3,
        },
        cell: crate::spec::CellSpec {
            lx_m: 0.01575,
            ly_m: 0.01575,
            n_mobile: 200,
        },
        sigma_n_pa: 100.0,
        seed: 1,
        numerics: cell_numerics(0.1, 0.1),
        wall: CELL_WALL,
        ke_per_sphere_tolerance: 1e-6,
        max_steps: 5_000_000,
        settle: crate::spec::SettleDynamics::Inertial,
        approach_overlap_fraction: crate::pack::APPROACH_OVERLAP_FRACTION,
    })
}

/// True when `packing` (from [`stability_cell_packing`] at `kappa`) sheared at I ≈ 0.1 with
/// friction `mu_p` and dt = `dt_fraction` t_R runs 1 strain without tripping the guard (overlap
/// fraction `q`). The shear spec's validation is skipped (the probe must run above the dt
/// bounds it measures); the engine's guard still stops a diverging run.
pub fn sheared_cell_survives(
    packing: &crate::record::Packing,
    kappa: f64,
    q: f64,
    mu_p: f64,
    dt_fraction: f64,
) -> bool {
    let h = packing.z_top_m - packing.z_bottom_m;
    let u_w = 0.1 * h * (100.0f64 / 2650.0).sqrt() / 2.25e-3;
    let spec = crate::spec::ShearSpec {
        contact: cell_contact(kappa, mu_p),
        sigma_n_pa: 100.0,
        wall_speed_m_s: u_w,
        numerics: cell_numerics(dt_fraction, q),
        wall: CELL_WALL,
        strain_total: 1.0,
        record: crate::spec::RecordRequest::default(),
    };
    let Ok((mut sys, steps)) = crate::shear::shear_system_unchecked(packing, &[], 0.0, &spec)
    else {
        return false;
    };
    sys.advance(steps).is_ok()
}

/// One cell of the stability map: stiffness, pressure and size range of a 200-sphere cell.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MapCell {
    /// Stiffness number κ (E from it at `sigma_n_pa`).
    pub kappa: f64,
    /// Confining stress σ_n, Pa.
    pub sigma_n_pa: f64,
    /// Smallest diameter, m.
    pub d_min_m: f64,
    /// Largest diameter, m (d_max/d_min is the polydispersity).
    pub d_max_m: f64,
}

impl MapCell {
    fn contact(&self, mu_p: f64) -> ContactSpec {
        ContactSpec {
            material: crate::spec::Material {
                youngs_pa: crate::material::youngs_from_kappa(self.kappa, 0.2, self.sigma_n_pa),
                ..cell_contact(self.kappa, mu_p).material
            },
            ..cell_contact(self.kappa, mu_p)
        }
    }

    fn mean_diameter_m(&self) -> f64 {
        0.5 * (self.d_min_m + self.d_max_m)
    }
}

/// The map cell's packing: 200 mobile spheres in a 7 × 7 d̄ footprint, packed frictionless at
/// dt 0.1 t_R (as [`stability_cell_packing`], at the cell's κ, σ_n and sizes).
pub fn map_packing(cell: &MapCell) -> Result<crate::record::Packing, crate::SimError> {
    let side = 7.0 * cell.mean_diameter_m();
    crate::pack::pack(&crate::spec::PackSpec {
        contact: cell.contact(0.0),
        sizes: crate::spec::SizeDistribution {
            d_min_m: cell.d_min_m,
            d_max_m: cell.d_max_m,
        },
        cell: crate::spec::CellSpec {
            lx_m: side,
            ly_m: side,
            n_mobile: 200,
        },
        sigma_n_pa: cell.sigma_n_pa,
        seed: 1,
        numerics: cell_numerics(0.1, 0.1),
        wall: CELL_WALL,
        ke_per_sphere_tolerance: 1e-6,
        max_steps: 20_000_000,
        settle: crate::spec::SettleDynamics::Inertial,
        approach_overlap_fraction: crate::pack::APPROACH_OVERLAP_FRACTION,
    })
}

/// What one point of the stability map did.
#[derive(Clone, Debug, PartialEq)]
pub enum MapOutcome {
    /// Ran the whole strain; every sampled scalar finite; the largest overlap seen, in d_min.
    Stable {
        /// Largest δ/d_min over the samples.
        max_overlap_d: f64,
    },
    /// Stopped by the engine's guard with this typed error.
    Stopped(crate::SimError),
    /// A sampled scalar was NaN or infinite although no guard tripped (a defect).
    NonFinite {
        /// Step of the sample.
        step: u64,
    },
}

/// Shears `packing` (from [`map_packing`] of `cell`) at I ≈ 0.1 with friction `mu_p` and
/// dt = `dt_fraction` t_R for `strain` strain (validation skipped, as in
/// [`sheared_cell_survives`]; the guard at overlap 0.1 d stops a diverging run), sampling every
/// scalar 100 times on the way.
pub fn map_point(
    packing: &crate::record::Packing,
    cell: &MapCell,
    mu_p: f64,
    dt_fraction: f64,
    strain: f64,
) -> MapOutcome {
    let h = packing.z_top_m - packing.z_bottom_m;
    let gamma = 0.1 * (cell.sigma_n_pa / 2650.0).sqrt() / cell.mean_diameter_m();
    let spec = crate::spec::ShearSpec {
        contact: cell.contact(mu_p),
        sigma_n_pa: cell.sigma_n_pa,
        wall_speed_m_s: gamma * h,
        numerics: cell_numerics(dt_fraction, 0.1),
        wall: CELL_WALL,
        strain_total: strain,
        record: crate::spec::RecordRequest::default(),
    };
    let (mut sys, steps) = match crate::shear::shear_system_unchecked(packing, &[], 0.0, &spec) {
        Ok(s) => s,
        Err(e) => return MapOutcome::Stopped(e),
    };
    let chunk = (steps / 100).max(1);
    let mut max_overlap = 0.0f64;
    while sys.step_index() < steps {
        if let Err(e) = sys.advance(chunk.min(steps - sys.step_index())) {
            return MapOutcome::Stopped(e);
        }
        let s = crate::shear::sample(&sys, true, spec.wall_speed_m_s, 0.0);
        let scalars = [
            s.height_m,
            s.top_force_n[0],
            s.top_force_n[1],
            s.top_force_n[2],
            s.bottom_force_n[0],
            s.bottom_force_n[1],
            s.bottom_force_n[2],
            s.kinetic_translational_j,
            s.kinetic_rotational_j,
            s.max_overlap_m,
        ];
        let bulk = s.bulk_stress_pa.unwrap_or([0.0; 9]);
        if !scalars.iter().chain(bulk.iter()).all(|v| v.is_finite()) {
            return MapOutcome::NonFinite { step: s.step };
        }
        max_overlap = max_overlap.max(s.max_overlap_m / cell.d_min_m);
    }
    MapOutcome::Stable {
        max_overlap_d: max_overlap,
    }
}
