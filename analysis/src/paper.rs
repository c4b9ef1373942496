//! The paper's reported values, read from one file: `analysis/paper_reference.toml` (a copy
//! of the paper's reported values, embedded at compile time). The fits take their constants
//! from it here, and the pipeline's report (`granrheo_pipeline::reference`) reads the whole
//! table from the same text.

use std::sync::OnceLock;

/// The embedded reference file's text.
pub const PAPER_REFERENCE_TOML: &str = include_str!("../paper_reference.toml");

/// The paper's reported values the fits use, as read from [`PAPER_REFERENCE_TOML`].
#[derive(Clone, Debug, PartialEq)]
pub struct PaperValues {
    /// Eq. 3 μ_c.
    pub mu_c: f64,
    /// Eq. 3 Δμ.
    pub delta_mu: f64,
    /// Eqs. 3–4 μ_0.
    pub mu_0: f64,
    /// Eq. 4 φ_1.
    pub phi_1: f64,
    /// Eq. 4 Δφ.
    pub delta_phi: f64,
    /// Eq. 7 μ_fl.
    pub mu_fl: f64,
    /// Eq. 7 β.
    pub beta: f64,
    /// Eq. 8a Δμ_m.
    pub delta_mu_m: f64,
    /// Eq. 8a M_0.
    pub m0: f64,
    /// Eq. 8b φ_J.
    pub phi_j: f64,
    /// Eq. 8b β_φ.
    pub beta_phi: f64,
    /// Eq. 8b α.
    pub alpha: f64,
    /// Eq. 9 prefactor.
    pub viscosity_prefactor: f64,
    /// Eq. 9 ζ.
    pub zeta: f64,
    /// φ_s(I) α (typical).
    pub alpha_phi_of_i: f64,
    /// Θ ∝ I^ξ: ξ at μ_p = 1e-5.
    pub xi_at_mu_p_1e_5: f64,
    /// Θ ∝ I^ξ: ξ at μ_p = 0.4.
    pub xi_at_mu_p_0_4: f64,
    /// Metastable-to-liquid transition Θ.
    pub liquid_transition_theta: f64,
    /// Z_cΘ^0.5 against M transition.
    pub zc_theta_vs_m_transition: f64,
    /// μ_eff as I → 0 at μ_p = 0.4 (≈ μ_s there).
    pub mu_p_04_mu_eff_at_i_to_0: f64,
}

impl PaperValues {
    /// The values from a reference file's text (`[section] key` as in paper.toml). A missing
    /// or non-numeric key is an error naming it.
    pub fn from_reference_toml(text: &str) -> Result<Self, String> {
        let t: toml::Table = text.parse().map_err(|e| format!("paper reference: {e}"))?;
        // A bare key with a dot is a dotted key in TOML (`xi_at_mu_p_0.4` is xi_at_mu_p_0 → 4).
        let get = |section: &str, key: &str| -> Result<f64, String> {
            let mut v = t
                .get(section)
                .ok_or_else(|| format!("paper reference: no section [{section}]"))?;
            for part in key.split('.') {
                v = v
                    .get(part)
                    .ok_or_else(|| format!("paper reference: no key {section}.{key}"))?;
            }
            v.as_float()
                .ok_or_else(|| format!("paper reference: {section}.{key} is not a number"))
        };
        let mu_0 = get("mu_s_of_mu_p", "mu_0")?;
        if get("phi_m_of_mu_p", "mu_0")? != mu_0 {
            return Err("paper reference: Eqs. 3 and 4 give different μ_0".into());
        }
        Ok(Self {
            mu_c: get("mu_s_of_mu_p", "mu_c")?,
            delta_mu: get("mu_s_of_mu_p", "delta_mu")?,
            mu_0,
            phi_1: get("phi_m_of_mu_p", "phi_1")?,
            delta_phi: get("phi_m_of_mu_p", "delta_phi")?,
            mu_fl: get("frictional_number", "mu_fl")?,
            beta: get("frictional_number", "beta")?,
            delta_mu_m: get("mu_of_M", "delta_mu_m")?,
            m0: get("mu_of_M", "M0")?,
            phi_j: get("phi_of_M", "phi_J")?,
            beta_phi: get("phi_of_M", "beta_phi")?,
            alpha: get("phi_of_M", "alpha")?,
            viscosity_prefactor: get("viscosity", "prefactor")?,
            zeta: get("viscosity", "zeta")?,
            alpha_phi_of_i: get("phi_of_I", "alpha_typical")?,
            xi_at_mu_p_1e_5: get("granular_temperature", "xi_at_mu_p_1e-5")?,
            xi_at_mu_p_0_4: get("granular_temperature", "xi_at_mu_p_0.4")?,
            liquid_transition_theta: get("granular_temperature", "liquid_transition_theta")?,
            zc_theta_vs_m_transition: get("coordination", "zc_theta_vs_M_transition")?,
            mu_p_04_mu_eff_at_i_to_0: get("mu_of_I", "mu_p_04_mu_eff_at_I_to_0")?,
        })
    }
}

impl Default for PaperValues {
    /// The embedded reference file's values.
    fn default() -> Self {
        static VALUES: OnceLock<PaperValues> = OnceLock::new();
        VALUES
            .get_or_init(|| {
                PaperValues::from_reference_toml(PAPER_REFERENCE_TOML)
                    .expect("the embedded paper_reference.toml holds every value")
            })
            .clone()
    }
}
