//! Scalar observables of the rheology and the stresses.
//!
//! Stresses are compression positive. Wall stresses (area A = L_x L_y): σ_n,top = F_z,top/A,
//! σ_n,bottom = −F_z,bottom/A, τ_top = −F_x,top/A, τ_bottom = F_x,bottom/A, with the forces on
//! the walls from the mobile spheres (see [`crate::records`]); in steady shear all four are
//! positive and top and bottom agree on average.
//!
//! Bulk stress (Love–Weber) in a slab of volume V = A·thickness:
//! σ_ab = (1/V) [Σ_c w_c f_a l_b + Σ_i m_i u′_a u′_b], where the first sum runs over contacts
//! with f the force on i, l = r_i − r_j and w_c the fraction of the branch segment lying in the
//! slab, and the second over mobile spheres with centres in the slab, with u′ the velocity
//! fluctuation about ū(z) and m_i = ρ (4/3) π r_i³. In simple shear with the top wall moving
//! in +x the compressive σ_xz is negative, so the shear stress is τ = −(σ_xz + σ_zx)/2 and the
//! normal stress σ_n = σ_zz.

use crate::error::AnalysisError;
use crate::profile::{MeanFlow, VelocityProfile};
use crate::records::{SnapshotFrame, WallSeries, KIND_MOBILE};
use crate::slab::Slab;

/// Gravitational acceleration used as a force unit ⟨m_p⟩g for the histograms, m/s².
pub const GRAVITY_M_S2: f64 = 9.81;

/// Wall stress columns, Pa (compression and forward drag positive).
#[derive(Clone, Debug, PartialEq, Default)]
pub struct WallStresses {
    /// σ_n on the top wall.
    pub sigma_n_top_pa: Vec<f64>,
    /// σ_n on the bottom wall.
    pub sigma_n_bottom_pa: Vec<f64>,
    /// Mean of top and bottom σ_n.
    pub sigma_n_pa: Vec<f64>,
    /// τ on the top wall.
    pub tau_top_pa: Vec<f64>,
    /// τ on the bottom wall.
    pub tau_bottom_pa: Vec<f64>,
    /// Mean of top and bottom τ.
    pub tau_pa: Vec<f64>,
}

/// Wall stresses of every sample of `series` over the area `lx_m · ly_m`.
pub fn wall_stresses(
    series: &WallSeries,
    lx_m: f64,
    ly_m: f64,
) -> Result<WallStresses, AnalysisError> {
    series.validate()?;
    let area = crate::error::require_positive("lx_m", lx_m)?
        * crate::error::require_positive("ly_m", ly_m)?;
    let sigma_n_top_pa: Vec<f64> = series.top_force_z_n.iter().map(|f| f / area).collect();
    let sigma_n_bottom_pa: Vec<f64> = series.bottom_force_z_n.iter().map(|f| -f / area).collect();
    let tau_top_pa: Vec<f64> = series.top_force_x_n.iter().map(|f| -f / area).collect();
    let tau_bottom_pa: Vec<f64> = series.bottom_force_x_n.iter().map(|f| f / area).collect();
    let mean = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| 0.5 * (x + y)).collect();
    Ok(WallStresses {
        sigma_n_pa: mean(&sigma_n_top_pa, &sigma_n_bottom_pa),
        tau_pa: mean(&tau_top_pa, &tau_bottom_pa),
        sigma_n_top_pa,
        sigma_n_bottom_pa,
        tau_top_pa,
        tau_bottom_pa,
    })
}

/// Nominal shear rate γ̇ = U_w/H, 1/s.
pub fn nominal_shear_rate(wall_speed_m_s: f64, height_m: f64) -> f64 {
    wall_speed_m_s / height_m
}

/// Inertial number I = γ̇ d̄ / √(σ_n/ρ).
pub fn inertial_number(
    shear_rate_per_s: f64,
    mean_diameter_m: f64,
    sigma_n_pa: f64,
    density_kg_m3: f64,
) -> f64 {
    shear_rate_per_s * mean_diameter_m / (sigma_n_pa / density_kg_m3).sqrt()
}

/// Effective friction μ_eff = τ/σ_n.
pub fn mu_eff(tau_pa: f64, sigma_n_pa: f64) -> f64 {
    tau_pa / sigma_n_pa
}

/// Effective viscosity η_eff = τ/γ̇, Pa·s.
pub fn eta_eff(tau_pa: f64, shear_rate_per_s: f64) -> f64 {
    tau_pa / shear_rate_per_s
}

/// Frictional number M = I/√(μ_fl + β μ_p) (the paper's Eqs. 6–7).
pub fn frictional_number(inertial_number: f64, mu_fl: f64, beta: f64, mu_p: f64) -> f64 {
    inertial_number / (mu_fl + beta * mu_p).sqrt()
}

/// Dimensionless granular temperature Θ = ρ T_g/σ_n.
pub fn theta(density_kg_m3: f64, granular_temperature_m2_s2: f64, sigma_n_pa: f64) -> f64 {
    density_kg_m3 * granular_temperature_m2_s2 / sigma_n_pa
}

/// Mass of a sphere of radius `r` and density `rho`, kg.
pub fn sphere_mass_kg(radius_m: f64, density_kg_m3: f64) -> f64 {
    density_kg_m3 * 4.0 / 3.0 * std::f64::consts::PI * radius_m * radius_m * radius_m
}

/// Love–Weber stress tensor, Pa, split into its contact and kinetic parts.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct BulkStress {
    /// Σ w f ⊗ l / V.
    pub contact_pa: [[f64; 3]; 3],
    /// Σ m u′ ⊗ u′ / V.
    pub kinetic_pa: [[f64; 3]; 3],
}

impl BulkStress {
    /// Contact + kinetic.
    pub fn total_pa(&self) -> [[f64; 3]; 3] {
        let mut t = [[0.0; 3]; 3];
        for (a, row) in t.iter_mut().enumerate() {
            for (b, v) in row.iter_mut().enumerate() {
                *v = self.contact_pa[a][b] + self.kinetic_pa[a][b];
            }
        }
        t
    }

    /// Shear stress τ = −(σ_xz + σ_zx)/2, Pa.
    pub fn shear_stress_pa(&self) -> f64 {
        let t = self.total_pa();
        -0.5 * (t[0][2] + t[2][0])
    }

    /// Normal stress σ_zz, Pa.
    pub fn normal_stress_pa(&self) -> f64 {
        self.total_pa()[2][2]
    }
}

/// t += w · u ⊗ v.
fn add_outer(t: &mut [[f64; 3]; 3], w: f64, u: [f64; 3], v: [f64; 3]) {
    for (row, ua) in t.iter_mut().zip(u) {
        for (cell, vb) in row.iter_mut().zip(v) {
            *cell += w * ua * vb;
        }
    }
}

/// Love–Weber stress of `frame` in `slab` (module docs). `profile` gives ū(z) for the kinetic
/// part; pass None to leave the kinetic part zero.
pub fn bulk_stress(
    frame: &SnapshotFrame,
    slab: Slab,
    profile: Option<&VelocityProfile>,
    density_kg_m3: f64,
) -> Result<BulkStress, AnalysisError> {
    let volume = frame.lx_m * frame.ly_m * slab.thickness_m();
    if volume <= 0.0 {
        return Err(AnalysisError::InvalidInput {
            name: "bulk slab thickness",
            value: format!("{}", slab.thickness_m()),
            allowed: "> 0 (wall bands narrower than half the gap)",
        });
    }
    let s = &frame.spheres;
    let c = &frame.contacts;
    let index = s.tag_index();
    let mut out = BulkStress::default();
    for k in 0..c.len() {
        let z_i = s.pos_m[index.row(c.tag_i[k])?][2];
        index.row(c.tag_j[k])?;
        let l = c.branch_m[k];
        let w = slab.segment_fraction(z_i - l[2], z_i);
        if w == 0.0 {
            continue;
        }
        add_outer(&mut out.contact_pa, w, c.force_on_i(k), l);
    }
    if let Some(profile) = profile {
        let flow = MeanFlow::new(profile);
        for i in (0..s.len()).filter(|&i| s.kind[i] == KIND_MOBILE && slab.contains(s.pos_m[i][2]))
        {
            let m = sphere_mass_kg(s.radius_m[i], density_kg_m3);
            let u = flow.fluctuation(frame, i);
            add_outer(&mut out.kinetic_pa, m, u, u);
        }
    }
    for a in 0..3 {
        for b in 0..3 {
            out.contact_pa[a][b] /= volume;
            out.kinetic_pa[a][b] /= volume;
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::profile::velocity_profile;
    use crate::records::{ContactColumns, SphereColumns};

    fn frame_with(spheres: &[([f64; 3], [f64; 3])], contacts: ContactColumns) -> SnapshotFrame {
        let mut s = SphereColumns::default();
        for (i, &(p, v)) in spheres.iter().enumerate() {
            s.tag.push(i as u32);
            s.kind.push(KIND_MOBILE);
            s.radius_m.push(1e-3);
            s.pos_m.push(p);
            s.vel_m_s.push(v);
            s.omega_rad_s.push([0.0; 3]);
        }
        SnapshotFrame {
            lx_m: 0.01,
            ly_m: 0.02,
            z_bottom_m: 0.0,
            z_top_m: 0.01,
            spheres: s,
            contacts,
            ..SnapshotFrame::default()
        }
    }

    #[test]
    fn love_weber_of_one_loaded_pair_matches_hand_calculation() {
        // Sphere 0 at (2, 1, 5.6) mm, sphere 1 at (3.2, 1, 4) mm: l = r0 − r1 = (−1.2, 0, 1.6)
        // mm, |l| = 2 mm, n = (−0.6, 0, 0.8). f_n = 3 N, f_t = (0.8, 0.5, 0.6) N (⊥ n).
        // Force on 0: f = 3 n + f_t = (−1.0, 0.5, 3.0) N. V = 10·20·(8 − 2) mm³ = 1.2e-6 m³.
        let mut c = ContactColumns::default();
        c.tag_i.push(0);
        c.tag_j.push(1);
        c.f_n_n.push(3.0);
        c.f_t_n.push([0.8, 0.5, 0.6]);
        c.delta_m.push(1e-6);
        c.branch_m.push([-1.2e-3, 0.0, 1.6e-3]);
        let frame = frame_with(
            &[
                ([2e-3, 1e-3, 5.6e-3], [0.0; 3]),
                ([3.2e-3, 1e-3, 4e-3], [0.0; 3]),
            ],
            c,
        );
        let slab = Slab {
            z_low_m: 2e-3,
            z_high_m: 8e-3,
        };
        let st = bulk_stress(&frame, slab, None, 2650.0).unwrap();
        let v = 1.2e-6;
        let f = [-1.0, 0.5, 3.0];
        let l = [-1.2e-3, 0.0, 1.6e-3];
        for (a, fa) in f.iter().enumerate() {
            for (b, lb) in l.iter().enumerate() {
                let hand = fa * lb / v;
                assert!(
                    (st.contact_pa[a][b] - hand).abs() < 1e-12 * 5000.0,
                    "({a},{b})"
                );
            }
        }
        // σ_zz = 3.0 · 1.6e-3 / 1.2e-6 = 4000 Pa; τ = −(f_x l_z + f_z l_x)/2V = 2166.67 Pa.
        assert!((st.normal_stress_pa() - 4000.0).abs() < 1e-9);
        assert!((st.shear_stress_pa() - (1.0 * 1.6e-3 + 3.0 * 1.2e-3) / 2.0 / v).abs() < 1e-9);
        // The same pair cut in half by the slab's upper plane (at z = 4.8 mm) counts half.
        let half = Slab {
            z_low_m: 2e-3,
            z_high_m: 4.8e-3,
        };
        let sh = bulk_stress(&frame, half, None, 2650.0).unwrap();
        let v_half = 0.01 * 0.02 * 2.8e-3;
        assert!((sh.contact_pa[2][2] - 0.5 * 3.0 * 1.6e-3 / v_half).abs() < 1e-9);
    }

    #[test]
    fn kinetic_stress_of_two_opposite_movers_matches_hand_calculation() {
        // Two spheres at the same height moving ±0.1 m/s in x about a zero mean: σ_xx =
        // 2 m 0.01 / V (one bin, so ū is their mean = 0).
        let frame = frame_with(
            &[
                ([2e-3, 1e-3, 5e-3], [0.1, 0.0, 0.0]),
                ([6e-3, 1e-3, 5e-3], [-0.1, 0.0, 0.0]),
            ],
            ContactColumns::default(),
        );
        let profile = velocity_profile(&frame, 1);
        let slab = Slab {
            z_low_m: 2e-3,
            z_high_m: 8e-3,
        };
        let st = bulk_stress(&frame, slab, Some(&profile), 2650.0).unwrap();
        let m = sphere_mass_kg(1e-3, 2650.0);
        let hand = 2.0 * m * 0.01 / 1.2e-6;
        assert!((st.kinetic_pa[0][0] / hand - 1.0).abs() < 1e-12);
        assert_eq!(st.kinetic_pa[2][2], 0.0);
    }

    #[test]
    fn wall_stress_signs_follow_the_shear() {
        let series = WallSeries {
            time_s: vec![0.0],
            strain: vec![0.0],
            height_m: vec![0.02],
            top_force_x_n: vec![-0.03],
            top_force_y_n: vec![0.0],
            top_force_z_n: vec![0.1],
            bottom_force_x_n: vec![0.05],
            bottom_force_y_n: vec![0.0],
            bottom_force_z_n: vec![-0.12],
            kinetic_translational_j: vec![0.0],
            kinetic_rotational_j: vec![0.0],
            contacts: vec![0],
            bulk_stress_pa: None,
        };
        let w = wall_stresses(&series, 0.05, 0.02).unwrap();
        assert!((w.sigma_n_pa[0] - 110.0).abs() < 1e-12);
        assert!((w.tau_pa[0] - 40.0).abs() < 1e-12);
        assert!((w.tau_top_pa[0] - 30.0).abs() < 1e-12);
        assert!((w.sigma_n_bottom_pa[0] - 120.0).abs() < 1e-12);
    }

    #[test]
    fn dimensionless_numbers_match_definitions() {
        // γ̇ = 1, d = 2.25 mm, σ_n = 100 Pa, ρ = 2650: I = 2.25e-3/√(100/2650).
        let i = inertial_number(1.0, 2.25e-3, 100.0, 2650.0);
        assert!((i - 2.25e-3 / (100.0f64 / 2650.0).sqrt()).abs() < 1e-15);
        assert!((frictional_number(0.1, 0.1, 3.5, 0.4) - 0.1 / 1.5f64.sqrt()).abs() < 1e-15);
        assert!((theta(2650.0, 1e-4, 100.0) - 2.65e-3).abs() < 1e-15);
    }
}
