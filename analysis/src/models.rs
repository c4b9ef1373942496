//! The paper's constitutive equations as plain functions (equation numbers as in the paper).
//!
//! All quantities are dimensionless except where a doc comment names a unit. Non-integer powers
//! use `powf` here: these are fit models, not the contact law, and the fits only need to be
//! reproducible on one machine.

/// Eq. (1): μ_eff(I) = μ_s + (μ_1 − μ_s)/(1 + I_0/I).
pub fn mu_of_i(i: f64, mu_s: f64, mu_1: f64, i0: f64) -> f64 {
    mu_s + (mu_1 - mu_s) / (1.0 + i0 / i)
}

/// Gradient of Eq. (1) with respect to (μ_s, μ_1, I_0).
pub fn mu_of_i_gradient(i: f64, mu_s: f64, mu_1: f64, i0: f64) -> [f64; 3] {
    let d = 1.0 + i0 / i;
    let s = 1.0 / d;
    [1.0 - s, s, -(mu_1 - mu_s) / (d * d * i)]
}

/// φ_s(I) = φ_m/(1 + β_φ I^α) (the paper's text below Eq. 1; α often 1).
pub fn phi_of_i(i: f64, phi_m: f64, beta_phi: f64, alpha: f64) -> f64 {
    phi_m / (1.0 + beta_phi * i.powf(alpha))
}

/// Eq. (3): μ_s(μ_p) = μ_c + Δμ/(1 + μ_0/μ_p).
pub fn mu_s_of_mu_p(mu_p: f64, mu_c: f64, delta_mu: f64, mu_0: f64) -> f64 {
    mu_c + delta_mu / (1.0 + mu_0 / mu_p)
}

/// Eq. (4): φ_m(μ_p) = φ_1 − Δφ/(1 + μ_0/μ_p).
pub fn phi_m_of_mu_p(mu_p: f64, phi_1: f64, delta_phi: f64, mu_0: f64) -> f64 {
    phi_1 - delta_phi / (1.0 + mu_0 / mu_p)
}

/// Eq. (7): the general friction μ_g = μ_fl + β μ_p.
pub fn general_friction(mu_p: f64, mu_fl: f64, beta: f64) -> f64 {
    mu_fl + beta * mu_p
}

/// Eqs. (6)–(7): the frictional number M = I/√(μ_fl + β μ_p).
pub fn frictional_number(i: f64, mu_p: f64, mu_fl: f64, beta: f64) -> f64 {
    i / general_friction(mu_p, mu_fl, beta).sqrt()
}

/// Eq. (8a): μ_eff − μ_s = Δμ_m/(1 + M_0/M).
pub fn mu_excess_of_m(m: f64, delta_mu_m: f64, m0: f64) -> f64 {
    delta_mu_m / (1.0 + m0 / m)
}

/// Eq. (8b): φ_m − φ_s = φ_J − φ_J/(1 + β_φ M^α).
pub fn phi_deficit_of_m(m: f64, phi_j: f64, beta_phi: f64, alpha: f64) -> f64 {
    phi_j - phi_j / (1.0 + beta_phi * m.powf(alpha))
}

/// Eq. (9) as printed: η = A (1 + φ_s/φ_m)^(−ζ).
pub fn viscosity_printed(phi_ratio: f64, prefactor: f64, zeta: f64) -> f64 {
    prefactor * (1.0 + phi_ratio).powf(-zeta)
}

/// Eq. (9) in the form that diverges at φ_s → φ_m: η = A (1 − φ_s/φ_m)^(−ζ) (NaN for ratio ≥ 1).
pub fn viscosity_diverging(phi_ratio: f64, prefactor: f64, zeta: f64) -> f64 {
    if phi_ratio < 1.0 {
        prefactor * (1.0 - phi_ratio).powf(-zeta)
    } else {
        f64::NAN
    }
}

/// Dimensionless effective viscosity η* = τ/(γ̇ d̄ √(ρ σ_n)) = μ_eff/I (the normalisation of η_eff
/// = τ/γ̇, Pa·s, by the inertial viscosity scale d̄√(ρσ_n)).
pub fn dimensionless_viscosity(mu_eff: f64, inertial_number: f64) -> f64 {
    mu_eff / inertial_number
}

/// A power law y = c x^k.
pub fn power_law(x: f64, c: f64, k: f64) -> f64 {
    c * x.powf(k)
}

/// A smoothly broken power law in log space: ln y = ln y_t + k_1 u + (k_2 − k_1) w ln(1 + e^{u/w}) −
/// (k_2 − k_1) w ln 2, u = ln(x/x_t): slope k_1 well below x_t, k_2 well above, y(x_t) = y_t
/// exactly; `w` is the transition width in ln x.
pub fn broken_power_law_ln(x: f64, ln_y_t: f64, k1: f64, k2: f64, ln_x_t: f64, w: f64) -> f64 {
    let u = x.ln() - ln_x_t;
    let z = u / w;
    // Stable softplus: ln(1 + e^z).
    let softplus = if z > 0.0 {
        z + (-z).exp().ln_1p()
    } else {
        z.exp().ln_1p()
    };
    ln_y_t + k1 * u + (k2 - k1) * w * (softplus - std::f64::consts::LN_2)
}

/// A plateau-to-power-law transition: y = y_0 (1 + x/x_t)^k (flat for x ≪ x_t, ∝ x^k for x ≫ x_t).
pub fn plateau_transition(x: f64, y0: f64, x_t: f64, k: f64) -> f64 {
    y0 * (1.0 + x / x_t).powf(k)
}

/// A fitted equation as data: which of the functions above a fit stands for, the names of the
/// reported parameters it reads (in `eval`'s order) and the abscissa it is a function of. The fit
/// stage records it with every fit; the figures draw a curve with [`Model::eval`] and nothing else.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Model {
    /// Eq. (1), x = I: (μ_s, μ_1, I_0).
    MuOfI,
    /// φ_s(I), x = I: (φ_m, β_φ, α); `alpha_free` is false for the fit with α held at 1.
    PhiOfI {
        /// Whether α was fitted (true) or held at 1.
        alpha_free: bool,
    },
    /// Eq. (3), x = μ_p: (μ_c, Δμ, μ_0).
    MuSOfMuP,
    /// Eq. (4), x = μ_p: (φ_1, Δφ, μ_0).
    PhiMOfMuP,
    /// Eq. (8a), x = M: (Δμ_m, M_0), giving μ_eff − μ_s.
    MuExcessOfM,
    /// Eq. (8b), x = M: (φ_J, β_φ, α), giving φ_m − φ_s.
    PhiDeficitOfM,
    /// Eq. (9) as printed, x = φ_s/φ_m: (A, ζ), giving η*.
    ViscosityPrinted,
    /// Eq. (9), diverging form, x = φ_s/φ_m: (A, ζ), giving η*.
    ViscosityDiverging,
    /// Θ = c I^ξ, x = I: (c, ξ).
    ThetaOfI,
    /// y = c x^k: (c, k).
    PowerLaw,
    /// [`broken_power_law_ln`], exponentiated: (k_1, k_2, x_t as `M_t`, y_t, width in ln x).
    BrokenPowerLaw,
    /// [`plateau_transition`], x = Θ: (y_0, Θ_t, k).
    PlateauTransition,
    /// y = a + b (x − x_c) + c (x − x_c)²: (a, b, c, x_c).
    Quadratic,
}

impl Model {
    /// Every model, for parsing and tests.
    pub const ALL: [Model; 14] = [
        Model::MuOfI,
        Model::PhiOfI { alpha_free: true },
        Model::PhiOfI { alpha_free: false },
        Model::MuSOfMuP,
        Model::PhiMOfMuP,
        Model::MuExcessOfM,
        Model::PhiDeficitOfM,
        Model::ViscosityPrinted,
        Model::ViscosityDiverging,
        Model::ThetaOfI,
        Model::PowerLaw,
        Model::BrokenPowerLaw,
        Model::PlateauTransition,
        Model::Quadratic,
    ];

    /// The name stored in fits.parquet's `model` column.
    pub fn name(self) -> &'static str {
        match self {
            Model::MuOfI => "mu_of_I",
            Model::PhiOfI { alpha_free: true } => "phi_of_I",
            Model::PhiOfI { alpha_free: false } => "phi_of_I_alpha_1",
            Model::MuSOfMuP => "mu_s_of_mu_p",
            Model::PhiMOfMuP => "phi_m_of_mu_p",
            Model::MuExcessOfM => "mu_excess_of_M",
            Model::PhiDeficitOfM => "phi_deficit_of_M",
            Model::ViscosityPrinted => "viscosity_printed",
            Model::ViscosityDiverging => "viscosity_diverging",
            Model::ThetaOfI => "theta_of_I",
            Model::PowerLaw => "power_law",
            Model::BrokenPowerLaw => "broken_power_law",
            Model::PlateauTransition => "plateau_transition",
            Model::Quadratic => "quadratic",
        }
    }

    /// The model of a stored name.
    pub fn from_name(name: &str) -> Option<Model> {
        Model::ALL.into_iter().find(|m| m.name() == name)
    }

    /// The reported parameters [`Model::eval`] reads, in its order.
    pub fn param_names(self) -> &'static [&'static str] {
        match self {
            Model::MuOfI => &["mu_s", "mu_1", "I0"],
            Model::PhiOfI { .. } => &["phi_m", "beta_phi", "alpha"],
            Model::MuSOfMuP => &["mu_c", "delta_mu", "mu_0"],
            Model::PhiMOfMuP => &["phi_1", "delta_phi", "mu_0"],
            Model::MuExcessOfM => &["delta_mu_m", "M0"],
            Model::PhiDeficitOfM => &["phi_J", "beta_phi", "alpha"],
            Model::ViscosityPrinted | Model::ViscosityDiverging => &["prefactor", "zeta"],
            Model::ThetaOfI => &["c", "xi"],
            Model::PowerLaw => &["c", "k"],
            Model::BrokenPowerLaw => &["k1", "k2", "M_t", "y_t", "width_ln"],
            Model::PlateauTransition => &["y0", "theta_t", "k"],
            Model::Quadratic => &["a", "b", "c", "x_centre"],
        }
    }

    /// y(x) with `p` the values of [`Model::param_names`], in order.
    pub fn eval(self, x: f64, p: &[f64]) -> f64 {
        match self {
            Model::MuOfI => mu_of_i(x, p[0], p[1], p[2]),
            Model::PhiOfI { .. } => phi_of_i(x, p[0], p[1], p[2]),
            Model::MuSOfMuP => mu_s_of_mu_p(x, p[0], p[1], p[2]),
            Model::PhiMOfMuP => phi_m_of_mu_p(x, p[0], p[1], p[2]),
            Model::MuExcessOfM => mu_excess_of_m(x, p[0], p[1]),
            Model::PhiDeficitOfM => phi_deficit_of_m(x, p[0], p[1], p[2]),
            Model::ViscosityPrinted => viscosity_printed(x, p[0], p[1]),
            Model::ViscosityDiverging => viscosity_diverging(x, p[0], p[1]),
            Model::ThetaOfI | Model::PowerLaw => power_law(x, p[0], p[1]),
            Model::BrokenPowerLaw => {
                broken_power_law_ln(x, p[3].ln(), p[0], p[1], p[2].ln(), p[4]).exp()
            }
            Model::PlateauTransition => plateau_transition(x, p[0], p[1], p[2]),
            Model::Quadratic => {
                let u = x - p[3];
                p[0] + p[1] * u + p[2] * u * u
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn limits_of_the_paper_equations() {
        // Eq. 1: μ → μ_s as I → 0, μ → μ_1 as I → ∞, midpoint at I = I_0.
        assert!((mu_of_i(1e-12, 0.2, 0.5, 0.3) - 0.2).abs() < 1e-10);
        assert!((mu_of_i(1e12, 0.2, 0.5, 0.3) - 0.5).abs() < 1e-10);
        assert!((mu_of_i(0.3, 0.2, 0.5, 0.3) - 0.35).abs() < 1e-15);
        // Eq. 3 with the paper's constants: μ_s(∞) = 0.41, μ_s(μ_0) = μ_c + Δμ/2.
        assert!((mu_s_of_mu_p(1e12, 0.13, 0.28, 0.1) - 0.41).abs() < 1e-10);
        assert!((mu_s_of_mu_p(0.1, 0.13, 0.28, 0.1) - 0.27).abs() < 1e-15);
        // Eq. 4: φ_m(0) = φ_1.
        assert!((phi_m_of_mu_p(1e-15, 0.625, 0.048, 0.1) - 0.625).abs() < 1e-12);
        // M at μ_p = 0.1 with (0.1, 3.5): I/√0.45.
        assert!((frictional_number(0.3, 0.1, 0.1, 3.5) - 0.3 / 0.45f64.sqrt()).abs() < 1e-15);
        // Eq. 8b vanishes at M = 0 and tends to φ_J.
        assert_eq!(phi_deficit_of_m(0.0, 0.634, 0.12, 0.7), 0.0);
        assert!(viscosity_diverging(1.0, 1.0, 1.0).is_nan());
        assert!((dimensionless_viscosity(0.3, 0.01) - 30.0).abs() < 1e-12);
    }

    #[test]
    fn analytic_gradient_of_eq1_matches_differences() {
        let (i, p) = (0.05, [0.2, 0.55, 0.3]);
        let g = mu_of_i_gradient(i, p[0], p[1], p[2]);
        for k in 0..3 {
            let h = 1e-6;
            let mut a = p;
            let mut b = p;
            a[k] += h;
            b[k] -= h;
            let num = (mu_of_i(i, a[0], a[1], a[2]) - mu_of_i(i, b[0], b[1], b[2])) / (2.0 * h);
            assert!((num - g[k]).abs() < 1e-8, "k={k}: {num} vs {}", g[k]);
        }
    }

    #[test]
    fn broken_power_law_has_both_slopes() {
        let f = |x: f64| broken_power_law_ln(x, 0.0, 0.5, 2.0, 0.1f64.ln(), 0.1);
        let slope = |a: f64, b: f64| (f(b) - f(a)) / (b.ln() - a.ln());
        assert!((slope(1e-4, 2e-4) - 0.5).abs() < 1e-9);
        assert!((slope(10.0, 20.0) - 2.0).abs() < 1e-9);
        assert!(f(0.1).abs() < 1e-15);
    }
}
