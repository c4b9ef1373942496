//! The top wall's drive: fixed (kinematic) or under pressure control, M_w z̈ = F_z − σ_n L_x L_y
//! − c_w ż, with its mass and damping chosen from the packing (the one place the wall's
//! equation of motion is written), and the mass a glued sphere brings to a contact.

use crate::contact::ContactLaw;
use crate::record::SphereKind;
use crate::spec::{WallContactMass, WallControl};

/// How the top wall moves in z.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum TopWallMode {
    /// z fixed velocity (given at construction, usually 0).
    Fixed,
    /// M_w z̈ = F_z − σ_n L_x L_y − c_w ż.
    Pressure {
        /// Target normal stress σ_n, Pa.
        sigma_n_pa: f64,
        /// Wall mass M_w, kg.
        mass_kg: f64,
        /// Damping coefficient c_w, N s/m.
        damping_n_s_m: f64,
    },
}

impl TopWallMode {
    /// Pressure control at `sigma_n_pa`. Wall mass M_w = mass_factor × m̄ × (glued spheres in
    /// the top wall), kg, and damping c_w = damping_ratio × 2√(M_w k_eff), N s/m, where k_eff is
    /// an estimate of the packing's stiffness against the wall: per contact 1.5 k_n √δ̄ (two mean
    /// spheres, δ̄ the overlap under the mean contact force σ_n d̄²), L_x L_y/d̄² contacts in
    /// parallel per layer, and H/d̄ layers in series.
    #[allow(clippy::too_many_arguments)]
    pub fn pressure_control(
        control: &WallControl,
        law: &ContactLaw,
        mean_mobile_mass_kg: f64,
        n_top_wall: usize,
        d_mean_m: f64,
        area_m2: f64,
        height_m: f64,
        sigma_n_pa: f64,
    ) -> Self {
        let mass_kg = control.mass_factor * mean_mobile_mass_kg * n_top_wall.max(1) as f64;
        let k_n = 4.0 / 3.0 * (0.25 * d_mean_m).sqrt() * law.e_eff_pa;
        let delta = (sigma_n_pa * d_mean_m * d_mean_m / k_n).cbrt().powi(2);
        let layers = (height_m / d_mean_m).max(1.0);
        let k_eff = 1.5 * k_n * delta.sqrt() * (area_m2 / (d_mean_m * d_mean_m)) / layers;
        TopWallMode::Pressure {
            sigma_n_pa,
            mass_kg,
            damping_n_s_m: control.damping_ratio * 2.0 * (mass_kg * k_eff).sqrt(),
        }
    }

    /// The wall mass M_w, kg (infinite for a kinematically driven wall).
    pub fn mass_kg(&self) -> f64 {
        match *self {
            TopWallMode::Fixed => f64::INFINITY,
            TopWallMode::Pressure { mass_kg, .. } => mass_kg,
        }
    }

    /// ż after a half kick (`h` = dt/2) from the contact force `fz_n` on a wall of footprint
    /// `lx_m` × `ly_m`, the damping taken at the current ż; unchanged for a fixed wall.
    #[inline(always)]
    pub(crate) fn half_kick(&self, vz_m_s: f64, fz_n: f64, lx_m: f64, ly_m: f64, h: f64) -> f64 {
        match *self {
            TopWallMode::Fixed => vz_m_s,
            TopWallMode::Pressure {
                sigma_n_pa,
                mass_kg,
                damping_n_s_m,
            } => {
                let load_n = sigma_n_pa * lx_m * ly_m;
                vz_m_s + (fz_n - load_n - damping_n_s_m * vz_m_s) / mass_kg * h
            }
        }
    }
}

/// The mass sphere `kind` (own mass `own_kg`) brings to the reduced mass of its contacts, kg.
///
/// A glued sphere cannot move on its own: it moves with its wall. The collision a mobile sphere
/// has with it is therefore a collision with the wall body, whose reduced mass is m_i for a
/// prescribed wall (infinite mass: 1/∞ = 0 in m_eff = (1/m_i + 1/m_w)⁻¹) and m_i M_w/(m_i + M_w)
/// for the pressure-controlled top wall, M_w being the mass its equation of motion uses. With
/// that m_eff, η_n = α√(m_eff k_n) gives a wall impact the same restitution as a bulk one.
pub fn contact_mass_kg(
    rule: WallContactMass,
    top_wall: &TopWallMode,
    kind: SphereKind,
    own_kg: f64,
) -> f64 {
    match (rule, kind) {
        (_, SphereKind::Mobile) | (WallContactMass::GluedSphere, _) => own_kg,
        (WallContactMass::Body, SphereKind::BottomWall) => f64::INFINITY,
        (WallContactMass::Body, SphereKind::TopWall) => top_wall.mass_kg(),
    }
}
