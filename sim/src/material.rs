//! Material and time-scale helpers: shear modulus, Rayleigh time, stiffness number κ, and the
//! relation between the Tsuji damping coefficient α and the coefficient of restitution e.
//!
//! κ = (E / ((1−ν²) σ_n))^{2/3} (the usual Hertz stiffness number), hence E = (1−ν²) σ_n κ^{3/2}.
//! Unclamped Tsuji damping gives a speed-independent e = exp(−π α / √(5 − α²)) (Antypov &
//! Elliott 2011); the inverse is α = √5 (−ln e) / √(π² + ln² e). With the normal force clamped at
//! zero e is larger (≈ 0.36 at α = 0.9); it is computed here from the dimensionless collision
//! ODE ẍ = −max(0, x^{3/2} + α x^{1/4} ẋ) (or without the max), which is exact for this law
//! because e does not depend on the impact speed or the stiffness.

use crate::spec::{Dissipation, Material, NormalFloor};

/// Shear modulus G = E / (2 (1 + ν)), Pa.
pub fn shear_modulus_pa(material: &Material) -> f64 {
    material.youngs_pa / (2.0 * (1.0 + material.poisson))
}

/// Rayleigh time of a sphere of diameter `d_min_m`: t_R = π (d/2) √(ρ/G) / (0.1631 ν + 0.8766), s.
pub fn rayleigh_time_s(material: &Material, d_min_m: f64) -> f64 {
    let g = shear_modulus_pa(material);
    std::f64::consts::PI * (0.5 * d_min_m) * (material.density_kg_m3 / g).sqrt()
        / (0.1631 * material.poisson + 0.8766)
}

/// Young's modulus that gives stiffness number κ at confining stress σ_n:
/// E = (1−ν²) σ_n κ^{3/2}, Pa.
pub fn youngs_from_kappa(kappa: f64, poisson: f64, sigma_n_pa: f64) -> f64 {
    (1.0 - poisson * poisson) * sigma_n_pa * kappa * kappa.sqrt()
}

/// Stiffness number κ = (E / ((1−ν²) σ_n))^{2/3} of a material at confining stress σ_n.
pub fn kappa_from_youngs(material: &Material, sigma_n_pa: f64) -> f64 {
    (material.youngs_pa / ((1.0 - material.poisson * material.poisson) * sigma_n_pa))
        .powf(2.0 / 3.0)
}

/// Unclamped analytic restitution of Hertz + Tsuji damping: e = exp(−π α / √(5 − α²)).
/// Valid for 0 ≤ α < √5.
pub fn restitution_from_alpha(alpha: f64) -> f64 {
    (-std::f64::consts::PI * alpha / (5.0 - alpha * alpha).sqrt()).exp()
}

/// Restitution of the dimensionless Hertz–Tsuji collision, integrated with RK4 (step 2e-5 of
/// the natural time unit; converged to better than 1e-5 in e). `floor` selects whether the
/// normal force may turn attractive while the contact opens.
pub fn restitution_from_alpha_ode(alpha: f64, floor: NormalFloor) -> f64 {
    // Units: m_eff = k = impact speed = 1, x = overlap, u = dx/dt.
    let clamp = floor == NormalFloor::ClampedAtZero;
    let accel = |x: f64, u: f64| -> f64 {
        let xp = x.max(0.0);
        let sx = xp.sqrt();
        let f = xp * sx + alpha * sx.sqrt() * u;
        if clamp {
            -f.max(0.0)
        } else {
            -f
        }
    };
    let h = 2e-5;
    let (mut x, mut u) = (0.0f64, 1.0f64);
    for _ in 0..20_000_000u64 {
        let (k1x, k1u) = (u, accel(x, u));
        let (k2x, k2u) = (
            u + 0.5 * h * k1u,
            accel(x + 0.5 * h * k1x, u + 0.5 * h * k1u),
        );
        let (k3x, k3u) = (
            u + 0.5 * h * k2u,
            accel(x + 0.5 * h * k2x, u + 0.5 * h * k2u),
        );
        let (k4x, k4u) = (u + h * k3u, accel(x + h * k3x, u + h * k3u));
        let xn = x + h / 6.0 * (k1x + 2.0 * k2x + 2.0 * k3x + k4x);
        let un = u + h / 6.0 * (k1u + 2.0 * k2u + 2.0 * k3u + k4u);
        if xn <= 0.0 && un < 0.0 {
            return -un;
        }
        x = xn;
        u = un;
    }
    -u
}

/// α that gives restitution `e` (0 < e ≤ 1) for the chosen normal floor. Unclamped: the
/// analytic inverse α = √5 (−ln e)/√(π² + ln² e). Clamped: bisection on
/// [`restitution_from_alpha_ode`]; returns `None` when e is below what clamping can reach.
pub fn alpha_from_restitution(e: f64, floor: NormalFloor) -> Option<f64> {
    if !(e > 0.0 && e <= 1.0) {
        return None;
    }
    let ln_e = e.ln();
    let analytic = 5f64.sqrt() * (-ln_e) / (std::f64::consts::PI.powi(2) + ln_e * ln_e).sqrt();
    match floor {
        NormalFloor::Unclamped => Some(analytic),
        NormalFloor::ClampedAtZero => {
            if e == 1.0 {
                return Some(0.0);
            }
            // e(α) decreases monotonically from 1 (α = 0); clamping saturates it at large α.
            let (mut lo, mut hi) = (0.0f64, 2.2f64);
            if restitution_from_alpha_ode(hi, floor) > e {
                return None;
            }
            for _ in 0..40 {
                let mid = 0.5 * (lo + hi);
                if restitution_from_alpha_ode(mid, floor) > e {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            Some(0.5 * (lo + hi))
        }
    }
}

/// α of a dissipation spec (solving for it when e is given); `None` when e is unreachable.
pub fn resolve_alpha(dissipation: Dissipation, floor: NormalFloor) -> Option<f64> {
    match dissipation {
        Dissipation::Alpha(a) => Some(a),
        Dissipation::Restitution(e) => alpha_from_restitution(e, floor),
    }
}

/// Mass of a sphere of radius `r_m`, kg.
pub fn sphere_mass_kg(material: &Material, r_m: f64) -> f64 {
    material.density_kg_m3 * 4.0 / 3.0 * std::f64::consts::PI * r_m * r_m * r_m
}
