//! The Hertz–Mindlin contact law with Tsuji damping (DESIGN §3), as pure functions.
//!
//! Symbols: n = (r_i − r_j)/|r_i − r_j|, δ = R_i + R_j − |r_i − r_j|,
//! R_eff = (1/R_i + 1/R_j)⁻¹, E_eff = [(1−ν_i²)/E_i + (1−ν_j²)/E_j]⁻¹, G_eff = (1/G_i + 1/G_j)⁻¹,
//! m_eff = (1/m_i + 1/m_j)⁻¹, k_n = (4/3)√R_eff E_eff, k_t = 8√R_eff G_eff,
//! η_n = α√(m_eff k_n), η_t = α√(m_eff k_t).
//!
//! F_n = k_n δ^{3/2} − η_n δ^{1/4} v_n (v_n = (v_i − v_j)·n; optionally clamped at ≥ 0).
//! Tangential spring ξ: rotated into the current tangent plane keeping its length, advanced by
//! v_t dt, F_t = −k_t δ^{1/2} ξ − η_t δ^{1/4} v_t, capped at μ_p max(F_n, 0) with ξ reset so the
//! spring-plus-damper reproduces the capped force. Torque on i: −R_i n × F_t; on j: −R_j n × F_t
//! (j's own normal is −n and its force −F_t). δ^{3/2} = δ√δ and δ^{1/4} = √√δ (no powf).
//!
//! With a single material, k_t/k_n = 6 G_eff/E_eff and η_t/η_n = √(k_t/k_n) are constants, so
//! a pair needs only k_n and η_n.

use crate::material::shear_modulus_pa;
use crate::spec::{ContactSpec, NormalFloor};
use crate::vec3::{cross, dot, norm2, scale, sub, Vec3};

/// Validated, resolved contact-law constants for one material.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactLaw {
    /// E_eff of two identical spheres, Pa.
    pub e_eff_pa: f64,
    /// G_eff of two identical spheres, Pa.
    pub g_eff_pa: f64,
    /// Tsuji α (resolved from e if needed).
    pub alpha: f64,
    /// Friction coefficient μ_p.
    pub mu_p: f64,
    /// F_n clamped at ≥ 0.
    pub clamped: bool,
    /// k_t / k_n.
    pub kt_over_kn: f64,
    /// η_t / η_n.
    pub etat_over_etan: f64,
}

impl ContactLaw {
    /// Builds the constants from a contact spec and an already-resolved α.
    pub fn new(spec: &ContactSpec, alpha: f64) -> Self {
        let m = &spec.material;
        let e_eff = 1.0 / (2.0 * (1.0 - m.poisson * m.poisson) / m.youngs_pa);
        let g = shear_modulus_pa(m);
        let g_eff = 1.0 / (2.0 / g);
        let kt_over_kn = 8.0 * g_eff / (4.0 / 3.0 * e_eff);
        ContactLaw {
            e_eff_pa: e_eff,
            g_eff_pa: g_eff,
            alpha,
            mu_p: spec.mu_p,
            clamped: spec.normal_floor == NormalFloor::ClampedAtZero,
            kt_over_kn,
            etat_over_etan: kt_over_kn.sqrt(),
        }
    }

    /// (k_n, η_n) of a pair of radii (m) and masses (kg): k_n in N/m^{3/2}, η_n in N s/m^{5/4}.
    #[inline]
    pub fn pair_constants(&self, r_i: f64, r_j: f64, m_i: f64, m_j: f64) -> (f64, f64) {
        let r_eff = 1.0 / (1.0 / r_i + 1.0 / r_j);
        let m_eff = 1.0 / (1.0 / m_i + 1.0 / m_j);
        let k_n = 4.0 / 3.0 * r_eff.sqrt() * self.e_eff_pa;
        (k_n, self.alpha * (m_eff * k_n).sqrt())
    }
}

/// Kinematics of one touching pair, as seen from sphere i.
#[derive(Clone, Copy, Debug)]
pub struct PairKinematics {
    /// Branch vector r_i − r_j (minimum image), m.
    pub branch: Vec3,
    /// Radii R_i, R_j, m.
    pub r_i: f64,
    /// R_j, m.
    pub r_j: f64,
    /// Relative velocity v_i − v_j, m/s.
    pub v_rel: Vec3,
    /// ω_i, rad/s.
    pub omega_i: Vec3,
    /// ω_j, rad/s.
    pub omega_j: Vec3,
}

/// What the law returns for a touching pair.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PairForce {
    /// Total force on i (on j: the opposite), N.
    pub force_on_i: Vec3,
    /// Normal force (positive repulsive), N.
    pub f_n: f64,
    /// Tangential force on i, N.
    pub f_t: Vec3,
    /// −n × F_t: torque on i is R_i times this, on j R_j times this, N.
    pub torque_per_radius: Vec3,
    /// Overlap δ, m.
    pub delta: f64,
}

/// Force of a pair with overlap (δ > 0 is assumed: call only when |branch| < R_i + R_j).
/// `xi` is the pair's tangential spring (m), updated in place; `dt_s` the time step.
/// `frictional = false` (μ_p = 0) skips the tangential path and leaves `xi` untouched.
#[inline(always)]
pub fn pair_force(
    law: &ContactLaw,
    k_n: f64,
    eta_n: f64,
    kin: &PairKinematics,
    xi: &mut Vec3,
    dt_s: f64,
    frictional: bool,
) -> PairForce {
    let r2 = norm2(kin.branch);
    let r = r2.sqrt();
    let inv_r = 1.0 / r;
    let n = scale(kin.branch, inv_r);
    let delta = kin.r_i + kin.r_j - r;
    let sqrt_d = delta.sqrt();
    let quart_d = sqrt_d.sqrt();
    let v_n = dot(kin.v_rel, n);
    let mut f_n = k_n * delta * sqrt_d - eta_n * quart_d * v_n;
    if law.clamped && f_n < 0.0 {
        f_n = 0.0;
    }
    let mut force = scale(n, f_n);
    let mut f_t = [0.0; 3];
    let mut torque = [0.0; 3];
    if frictional {
        let w = [
            kin.r_i * kin.omega_i[0] + kin.r_j * kin.omega_j[0],
            kin.r_i * kin.omega_i[1] + kin.r_j * kin.omega_j[1],
            kin.r_i * kin.omega_i[2] + kin.r_j * kin.omega_j[2],
        ];
        let v_c = sub(kin.v_rel, cross(w, n));
        let v_cn = dot(v_c, n);
        let v_t = [
            v_c[0] - v_cn * n[0],
            v_c[1] - v_cn * n[1],
            v_c[2] - v_cn * n[2],
        ];
        // Rotate the spring into the current tangent plane, keeping its length.
        let old2 = norm2(*xi);
        if old2 > 0.0 {
            let xn = dot(*xi, n);
            let p = [xi[0] - xn * n[0], xi[1] - xn * n[1], xi[2] - xn * n[2]];
            let p2 = norm2(p);
            if p2 > 0.0 {
                let s = (old2 / p2).sqrt();
                *xi = scale(p, s);
            } else {
                *xi = [0.0; 3];
            }
        }
        xi[0] += v_t[0] * dt_s;
        xi[1] += v_t[1] * dt_s;
        xi[2] += v_t[2] * dt_s;
        let k_t = law.kt_over_kn * k_n * sqrt_d;
        let eta_t = law.etat_over_etan * eta_n * quart_d;
        f_t = [
            -k_t * xi[0] - eta_t * v_t[0],
            -k_t * xi[1] - eta_t * v_t[1],
            -k_t * xi[2] - eta_t * v_t[2],
        ];
        let cap = law.mu_p * f_n.max(0.0);
        let ft2 = norm2(f_t);
        if ft2 > cap * cap {
            let s = if ft2 > 0.0 { cap / ft2.sqrt() } else { 0.0 };
            f_t = scale(f_t, s);
            let inv_kt = 1.0 / k_t;
            *xi = [
                -(f_t[0] + eta_t * v_t[0]) * inv_kt,
                -(f_t[1] + eta_t * v_t[1]) * inv_kt,
                -(f_t[2] + eta_t * v_t[2]) * inv_kt,
            ];
        }
        force = [force[0] + f_t[0], force[1] + f_t[1], force[2] + f_t[2]];
        let c = cross(n, f_t);
        torque = [-c[0], -c[1], -c[2]];
    }
    PairForce {
        force_on_i: force,
        f_n,
        f_t,
        torque_per_radius: torque,
        delta,
    }
}
