//! The paper's reported values (`analysis/paper_reference.toml`, embedded at compile time by
//! the analysis crate, whose fits read their constants from the same text), parsed with the
//! toml crate: the constants of the published curves as typed structs for the figures, and the
//! whole table for looking up any parameter the report compares against.

use serde::Deserialize;

use granrheo_analysis::fits::{same_mu_p, Group};
/// The embedded reference file's text.
pub use granrheo_analysis::paper::PAPER_REFERENCE_TOML;

/// Eq. (3): μ_s = μ_c + Δμ/(1 + μ_0/μ_p).
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
pub struct MuSOfMuP {
    /// μ_c, the frictionless static friction.
    pub mu_c: f64,
    /// Δμ.
    pub delta_mu: f64,
    /// μ_0.
    pub mu_0: f64,
    /// R² the paper reports.
    pub r_squared: f64,
}

/// Eq. (4): φ_m = φ_1 − Δφ/(1 + μ_0/μ_p).
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
pub struct PhiMOfMuP {
    /// φ_1.
    pub phi_1: f64,
    /// Δφ.
    pub delta_phi: f64,
    /// μ_0 (shared with Eq. 3).
    pub mu_0: f64,
    /// Random loose packing fraction (context).
    pub phi_rlp: f64,
    /// Random close packing fraction of frictionless spheres (context).
    pub phi_rcp: f64,
}

/// Eqs. (6)–(7): M = I/√(μ_fl + βμ_p).
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
pub struct FrictionalNumber {
    /// μ_fl.
    pub mu_fl: f64,
    /// β.
    pub beta: f64,
}

/// Eq. (8a): μ_eff − μ_s = Δμ_m/(1 + M_0/M).
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
#[allow(non_snake_case)] // field names are the paper's symbols as spelled in paper.toml
pub struct MuOfM {
    /// Δμ_m.
    pub delta_mu_m: f64,
    /// M_0.
    pub M0: f64,
    /// M above which the paper's data scatter.
    pub scatter_above_M: f64,
}

/// Eq. (8b): φ_m − φ_s = φ_J − φ_J/(1 + β_φ M^α).
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
#[allow(non_snake_case)] // φ_J is spelled phi_J in paper.toml
pub struct PhiOfM {
    /// φ_J.
    pub phi_J: f64,
    /// β_φ.
    pub beta_phi: f64,
    /// α.
    pub alpha: f64,
}

/// Eq. (9) as printed: η_eff = A (1 + φ_s/φ_m)^(−ζ).
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
pub struct Viscosity {
    /// A, the prefactor (Pa·s as printed).
    pub prefactor: f64,
    /// ζ.
    pub zeta: f64,
    /// ζ of suspensions the paper compares with.
    pub suspension_zeta: f64,
}

/// The curve constants the figures draw dashed.
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
pub struct PaperCurves {
    /// Eq. (3).
    pub mu_s_of_mu_p: MuSOfMuP,
    /// Eq. (4).
    pub phi_m_of_mu_p: PhiMOfMuP,
    /// Eqs. (6)–(7).
    pub frictional_number: FrictionalNumber,
    /// Eq. (8a).
    #[serde(rename = "mu_of_M")]
    pub mu_of_m: MuOfM,
    /// Eq. (8b).
    #[serde(rename = "phi_of_M")]
    pub phi_of_m: PhiOfM,
    /// Eq. (9).
    pub viscosity: Viscosity,
}

/// The parsed reference: typed curve constants and the whole table.
#[derive(Clone, Debug, PartialEq)]
pub struct PaperReference {
    /// Curve constants.
    pub curves: PaperCurves,
    /// Every section of the file as parsed.
    pub table: toml::Table,
}

/// A reference-file parse failure.
#[derive(Debug)]
pub struct ReferenceError(pub String);

impl std::fmt::Display for ReferenceError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "paper reference values: {}", self.0)
    }
}

impl std::error::Error for ReferenceError {}

impl PaperReference {
    /// Parse a reference file's text.
    pub fn parse(text: &str) -> Result<Self, ReferenceError> {
        let table: toml::Table = toml::from_str(text).map_err(|e| ReferenceError(e.to_string()))?;
        let curves: PaperCurves =
            toml::from_str(text).map_err(|e| ReferenceError(e.to_string()))?;
        Ok(Self { curves, table })
    }

    /// The embedded copy of the paper's values.
    pub fn embedded() -> Self {
        // NOTE: the embedded file is part of the source tree and tested below; a parse failure
        // here is a build defect, not a user input error.
        Self::parse(PAPER_REFERENCE_TOML).expect("embedded paper_reference.toml parses")
    }

    /// A number in `[section] key` (integers widen to f64).
    pub fn number(&self, section: &str, key: &str) -> Option<f64> {
        match self.table.get(section)?.get(key)? {
            toml::Value::Float(v) => Some(*v),
            toml::Value::Integer(v) => Some(*v as f64),
            _ => None,
        }
    }

    /// True when the section marks its values as read from prose (`approx = true`).
    pub fn is_approx(&self, section: &str) -> bool {
        matches!(
            self.table.get(section).and_then(|s| s.get("approx")),
            Some(toml::Value::Boolean(true))
        )
    }

    /// The paper's value for a fitted parameter of an equation group (fits.rs naming) and, for a
    /// per-μ_p fit, its μ_p, where the paper gives one. Besides a direct `[group] name` match
    /// this knows one renaming: the fit group `theta` lives in `[granular_temperature]` with ξ
    /// given per μ_p (`xi` of the fit at μ_p = 1e-5 is `xi_at_mu_p_1e-5`).
    pub fn paper_value(&self, group: Group, mu_p: Option<f64>, name: &str) -> Option<f64> {
        if group == Group::Theta {
            if name == "xi" {
                let mu_p = mu_p?;
                // NOTE: `xi_at_mu_p_0.4` is a dotted TOML key (table `xi_at_mu_p_0`, key `4`);
                // flattening the section restores the spelled name.
                let mut flat = Vec::new();
                flatten(
                    "",
                    self.table.get("granular_temperature")?.as_table()?,
                    &mut flat,
                );
                for (key, value) in flat {
                    if let Some(v) = key.strip_prefix("xi_at_mu_p_") {
                        let Ok(at) = v.parse::<f64>() else { continue };
                        if same_mu_p(at, mu_p) {
                            return Some(value);
                        }
                    }
                }
                return None;
            }
            return self.number("granular_temperature", name);
        }
        let direct = self.number(group.name(), name);
        if direct.is_some() {
            return direct;
        }
        // Case-insensitive fallback (I0 / i0, M0 / m0, phi_J / phi_j).
        let section = self.table.get(group.name())?.as_table()?;
        section
            .iter()
            .find(|(k, _)| k.eq_ignore_ascii_case(name))
            .and_then(|(_, v)| v.as_float().or_else(|| v.as_integer().map(|i| i as f64)))
    }
}

/// Numbers of a table with nested keys joined by `.` (in the table's order).
fn flatten(prefix: &str, table: &toml::Table, out: &mut Vec<(String, f64)>) {
    for (key, value) in table {
        let name = if prefix.is_empty() {
            key.clone()
        } else {
            format!("{prefix}.{key}")
        };
        match value {
            toml::Value::Table(inner) => flatten(&name, inner, out),
            toml::Value::Float(v) => out.push((name, *v)),
            toml::Value::Integer(v) => out.push((name, *v as f64)),
            _ => {}
        }
    }
}

/// Half a unit in the last printed digit of a quoted value (its shortest round-trip decimal
/// form): the rounding uncertainty of a number the paper prints as "≈ 0.13" is 0.005.
pub fn quoted_half_unit(value: f64) -> f64 {
    if !value.is_finite() || value == 0.0 {
        return 0.0;
    }
    let text = format!("{:e}", value.abs()); // e.g. "1.3e-1", "3.5e0", "6.34e-1"
    let (mantissa, exponent) = text.split_once('e').unwrap_or((text.as_str(), "0"));
    let exponent: i32 = exponent.parse().unwrap_or(0);
    let decimals = mantissa.split_once('.').map_or(0, |(_, d)| d.len()) as i32;
    0.5 * 10f64.powi(exponent - decimals)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn embedded_reference_parses_with_the_paper_constants() {
        let r = PaperReference::embedded();
        assert_eq!(r.curves.mu_s_of_mu_p.mu_c, 0.13);
        assert_eq!(r.curves.mu_s_of_mu_p.delta_mu, 0.28);
        assert_eq!(r.curves.phi_m_of_mu_p.phi_1, 0.625);
        assert_eq!(r.curves.frictional_number.beta, 3.5);
        assert_eq!(r.curves.mu_of_m.M0, 0.45);
        assert_eq!(r.curves.phi_of_m.alpha, 0.7);
        assert_eq!(r.curves.viscosity.zeta, 1.25);
        assert!(r.is_approx("mu_of_I"));
        assert!(!r.is_approx("mu_s_of_mu_p"));
    }

    #[test]
    fn paper_values_are_found_by_group_label_and_name() {
        let r = PaperReference::embedded();
        assert_eq!(r.paper_value(Group::MuSOfMuP, None, "mu_0"), Some(0.1));
        assert_eq!(r.paper_value(Group::MuOfM, None, "m0"), Some(0.45));
        assert_eq!(r.paper_value(Group::PhiOfM, None, "phi_J"), Some(0.634));
        assert_eq!(r.paper_value(Group::Theta, Some(1e-5), "xi"), Some(1.0));
        assert_eq!(r.paper_value(Group::Theta, Some(0.4), "xi"), Some(2.0));
        assert_eq!(r.paper_value(Group::Theta, Some(0.1), "xi"), None);
        assert_eq!(r.paper_value(Group::Theta, None, "xi"), None);
        assert_eq!(r.paper_value(Group::MuOfI, Some(0.1), "mu_s"), None);
    }

    #[test]
    fn quoted_precision() {
        assert!((quoted_half_unit(0.13) - 0.005).abs() < 1e-15);
        assert!((quoted_half_unit(3.5) - 0.05).abs() < 1e-15);
        assert!((quoted_half_unit(0.634) - 0.0005).abs() < 1e-15);
        assert!((quoted_half_unit(0.1) - 0.05).abs() < 1e-15);
        assert!((quoted_half_unit(2.0) - 0.5).abs() < 1e-15);
    }

    #[test]
    fn malformed_reference_is_an_error_not_a_panic() {
        assert!(PaperReference::parse("[mu_s_of_mu_p]\nmu_c = ").is_err());
        assert!(PaperReference::parse("[viscosity]\nzeta = 1.0").is_err());
    }
}
