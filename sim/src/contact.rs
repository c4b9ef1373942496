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

use crate::lanes::Lane;
use crate::material::shear_modulus_pa;
use crate::spec::{ContactSpec, NormalFloor};
use crate::vec3::Vec3;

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
///
/// The one-lane form of [`pair_forces`], which is the law's only text: a pair takes the same
/// bits whether the force pass evaluates it alone or beside others.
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
    let lanes = PairLanes {
        branch: kin.branch,
        r_i: kin.r_i,
        r_j: kin.r_j,
        v_rel: kin.v_rel,
        omega_i: kin.omega_i,
        omega_j: kin.omega_j,
        k_n,
        eta_n,
    };
    let f = pair_forces(law, &lanes, xi, dt_s, frictional);
    PairForce {
        force_on_i: f.force_on_i,
        f_n: f.f_n,
        f_t: f.f_t,
        torque_per_radius: f.torque_per_radius,
        delta: f.delta,
    }
}

/// Kinematics and constants of touching pairs, one per lane of `T` (the fields of
/// [`PairKinematics`], with each pair's k_n in N/m^{3/2} and η_n in N s/m^{5/4}).
#[derive(Clone, Copy, Debug)]
pub struct PairLanes<T> {
    /// Branch vectors r_i − r_j (minimum image), m.
    pub branch: [T; 3],
    /// R_i, m.
    pub r_i: T,
    /// R_j, m.
    pub r_j: T,
    /// v_i − v_j, m/s.
    pub v_rel: [T; 3],
    /// ω_i, rad/s.
    pub omega_i: [T; 3],
    /// ω_j, rad/s.
    pub omega_j: [T; 3],
    /// k_n, N/m^{3/2}.
    pub k_n: T,
    /// η_n, N s/m^{5/4}.
    pub eta_n: T,
}

/// [`PairForce`] per lane of `T`.
#[derive(Clone, Copy, Debug)]
pub struct PairForceLanes<T> {
    /// Total force on i, N.
    pub force_on_i: [T; 3],
    /// Normal force (positive repulsive), N.
    pub f_n: T,
    /// Tangential force on i, N.
    pub f_t: [T; 3],
    /// −n × F_t, N.
    pub torque_per_radius: [T; 3],
    /// Overlap δ, m.
    pub delta: T,
}

#[inline(always)]
fn dot<T: Lane>(a: &[T; 3], b: &[T; 3]) -> T {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

#[inline(always)]
fn cross<T: Lane>(a: &[T; 3], b: &[T; 3]) -> [T; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// The law for touching pairs, one per lane of `T` (see [`pair_force`] for one): the formulas
/// of the module docs in a fixed order of IEEE operations, with the law's branches written as
/// selections between values computed in every lane, so that a lane's bits depend neither on
/// `T` nor on its neighbours. `xi` holds the springs (m), updated in place when `frictional`.
#[inline(always)]
pub fn pair_forces<T: Lane>(
    law: &ContactLaw,
    kin: &PairLanes<T>,
    xi: &mut [T; 3],
    dt_s: f64,
    frictional: bool,
) -> PairForceLanes<T> {
    let zero = T::splat(0.0);
    let r = dot(&kin.branch, &kin.branch).sqrt();
    let inv_r = T::splat(1.0) / r;
    let n = kin.branch.map(|b| b * inv_r);
    let delta = kin.r_i + kin.r_j - r;
    let sqrt_d = delta.sqrt();
    let quart_d = sqrt_d.sqrt();
    let v_n = dot(&kin.v_rel, &n);
    let mut f_n = kin.k_n * delta * sqrt_d - kin.eta_n * quart_d * v_n;
    if law.clamped {
        f_n = T::select(f_n.lt(zero), zero, f_n);
    }
    let mut force = n.map(|c| c * f_n);
    let mut f_t = [zero; 3];
    let mut torque = [zero; 3];
    if frictional {
        let w: [T; 3] =
            std::array::from_fn(|c| kin.r_i * kin.omega_i[c] + kin.r_j * kin.omega_j[c]);
        let w_x_n = cross(&w, &n);
        let v_c: [T; 3] = std::array::from_fn(|c| kin.v_rel[c] - w_x_n[c]);
        let v_cn = dot(&v_c, &n);
        let v_t: [T; 3] = std::array::from_fn(|c| v_c[c] - v_cn * n[c]);
        // Rotate the spring into the current tangent plane, keeping its length (a spring of
        // length 0 stays as it is; one along the normal is reset).
        let old2 = dot(xi, xi);
        let xn = dot(xi, &n);
        let p: [T; 3] = std::array::from_fn(|c| xi[c] - xn * n[c]);
        let p2 = dot(&p, &p);
        let s = (old2 / p2).sqrt();
        let (turns, keeps_length) = (old2.gt(zero), p2.gt(zero));
        *xi = std::array::from_fn(|c| {
            let rotated = T::select(keeps_length, p[c] * s, zero);
            T::select(turns, rotated, xi[c]) + v_t[c] * T::splat(dt_s)
        });
        let k_t = T::splat(law.kt_over_kn) * kin.k_n * sqrt_d;
        let eta_t = T::splat(law.etat_over_etan) * kin.eta_n * quart_d;
        let trial: [T; 3] = std::array::from_fn(|c| -k_t * xi[c] - eta_t * v_t[c]);
        // Coulomb: cap |F_t| at μ_p max(F_n, 0) and reset ξ to reproduce the capped force.
        let cap = T::splat(law.mu_p) * f_n.max_zero();
        let ft2 = dot(&trial, &trial);
        let shrink = T::select(ft2.gt(zero), cap / ft2.sqrt(), zero);
        let inv_kt = T::splat(1.0) / k_t;
        let slips = ft2.gt(cap * cap);
        for c in 0..3 {
            let capped = trial[c] * shrink;
            xi[c] = T::select(slips, -(capped + eta_t * v_t[c]) * inv_kt, xi[c]);
            f_t[c] = T::select(slips, capped, trial[c]);
        }
        force = std::array::from_fn(|c| force[c] + f_t[c]);
        torque = cross(&n, &f_t).map(|c| -c);
    }
    PairForceLanes {
        force_on_i: force,
        f_n,
        f_t,
        torque_per_radius: torque,
        delta,
    }
}

#[cfg(all(test, target_arch = "x86_64", target_feature = "avx"))]
mod four_lanes {
    use super::*;
    use crate::lanes::F64x4;
    use crate::rng::CaseRng;

    fn law(mu_p: f64, clamped: bool) -> ContactLaw {
        ContactLaw {
            e_eff_pa: 3.0e7,
            g_eff_pa: 1.2e7,
            alpha: 0.6,
            mu_p,
            clamped,
            kt_over_kn: 6.0 * 1.2 / 3.0,
            etat_over_etan: (6.0f64 * 1.2 / 3.0).sqrt(),
        }
    }

    /// A touching pair with random kinematics; `kind` picks the spring: zero, nearly along
    /// the normal (turned through a large angle), small (sticks), long (slips), or exactly
    /// along an exact normal (reset by the rotation: the branch lies on an axis with a
    /// power-of-two length, so that n is exact and the spring's tangential part is 0).
    fn pair(rng: &mut CaseRng, kind: usize) -> (PairKinematics, f64, f64, Vec3) {
        let mut u = |lo: f64, hi: f64| rng.uniform_in(lo, hi);
        let (r_i, r_j) = (u(0.99e-3, 1.2e-3), u(0.99e-3, 1.2e-3));
        let branch = if kind == 4 {
            let mut b = [0.0; 3];
            let sign = if u(-1.0, 1.0) < 0.0 { -1.0 } else { 1.0 };
            b[(u(0.0, 3.0) as usize).min(2)] = sign / 512.0;
            b
        } else {
            let dir = [u(-1.0, 1.0), u(-1.0, 1.0), u(-1.0, 1.0)];
            let len = (dir[0] * dir[0] + dir[1] * dir[1] + dir[2] * dir[2]).sqrt();
            let dist = (r_i + r_j) * (1.0 - u(1e-6, 2e-2));
            dir.map(|c| c / len * dist)
        };
        let mut v = || [u(-0.1, 0.1), u(-0.1, 0.1), u(-0.1, 0.1)];
        let (v_rel, omega_i, omega_j) = (v(), v().map(|c| c * 100.0), v().map(|c| c * 100.0));
        let xi = match kind {
            0 => [0.0; 3],
            1 => branch.map(|c| c * 1e-3),
            2 => v().map(|c| c * 1e-6),
            3 => v().map(|c| c * 1e-2),
            _ => branch.map(|c| c / 1024.0),
        };
        let kin = PairKinematics {
            branch,
            r_i,
            r_j,
            v_rel,
            omega_i,
            omega_j,
        };
        (kin, u(1e5, 1e7), u(0.0, 10.0), xi)
    }

    /// Four pairs at once give each pair's one-lane bits: forces, torques, overlap, spring.
    #[test]
    fn four_lanes_give_the_bits_of_one() {
        let mut rng = CaseRng::new(7);
        let dt = 1e-6;
        for trial in 0..4000 {
            let law = law([0.4, 1e-5, 1.0][trial % 3], trial % 2 == 0);
            let frictional = trial % 7 != 0;
            let pairs: Vec<_> = (0..4).map(|l| pair(&mut rng, (trial + l) % 5)).collect();
            let lanes = PairLanes {
                branch: F64x4::gather3(|c, l| pairs[l].0.branch[c]),
                r_i: F64x4::gather(|l| pairs[l].0.r_i),
                r_j: F64x4::gather(|l| pairs[l].0.r_j),
                v_rel: F64x4::gather3(|c, l| pairs[l].0.v_rel[c]),
                omega_i: F64x4::gather3(|c, l| pairs[l].0.omega_i[c]),
                omega_j: F64x4::gather3(|c, l| pairs[l].0.omega_j[c]),
                k_n: F64x4::gather(|l| pairs[l].1),
                eta_n: F64x4::gather(|l| pairs[l].2),
            };
            let mut springs = F64x4::gather3(|c, l| pairs[l].3[c]);
            let four = pair_forces(&law, &lanes, &mut springs, dt, frictional);
            let bits3 = |v: [F64x4; 3], l: usize| v.map(|x| x.to_array()[l].to_bits());
            for (l, (kin, k_n, eta_n, xi)) in pairs.iter().enumerate() {
                let mut xi = *xi;
                let one = pair_force(&law, *k_n, *eta_n, kin, &mut xi, dt, frictional);
                assert_eq!(bits3(four.force_on_i, l), one.force_on_i.map(f64::to_bits));
                assert_eq!(bits3(four.f_t, l), one.f_t.map(f64::to_bits));
                assert_eq!(
                    bits3(four.torque_per_radius, l),
                    one.torque_per_radius.map(f64::to_bits)
                );
                assert_eq!(four.f_n.to_array()[l].to_bits(), one.f_n.to_bits());
                assert_eq!(four.delta.to_array()[l].to_bits(), one.delta.to_bits());
                assert_eq!(
                    bits3(springs, l),
                    xi.map(f64::to_bits),
                    "trial {trial} lane {l}"
                );
            }
        }
    }
}
