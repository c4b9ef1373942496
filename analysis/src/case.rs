//! The per-case steady-state row: what the observe stage produces and the fit stage reads.

/// A steady-state mean with its uncertainty.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Estimate {
    /// Mean over the steady state.
    pub mean: f64,
    /// Standard error of the mean (block averaging).
    pub se: f64,
    /// Effective number of independent samples.
    pub n_eff: f64,
}

/// The DeGiuli et al. (2016) flow regime of a case.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum FlowRegime {
    /// Frictionless-like (μ_p small enough that sliding dissipation is irrelevant).
    Frictionless,
    /// Frictional, dissipation dominated by sliding.
    FrictionalSliding,
    /// Frictional, dissipation dominated by rolling (low I, high μ_p).
    Rolling,
}

/// One case's steady-state observables (one row of the observe stage's Parquet).
#[derive(Clone, Debug, PartialEq, Default)]
pub struct ObservedCase {
    /// Case identifier (stable, from the manifest).
    pub case_id: String,
    /// Inter-particle friction μ_p.
    pub mu_p: f64,
    /// Imposed normal stress σ_n, Pa.
    pub sigma_n_target_pa: f64,
    /// Wall speed U_w, m/s.
    pub wall_speed_m_s: f64,
    /// Mean mobile diameter d̄, m.
    pub mean_diameter_m: f64,
    /// Strain at which the steady state starts.
    pub onset_strain: f64,
    /// False when block means still drift beyond their error (too short to trust).
    pub trusted: bool,
    /// Where the shear run started: `packing`, or the upstream case id of a chained case.
    pub start_from: String,
    /// Strain run past the discarded strain (the whole sampled strain unless an adaptive run
    /// stopped early).
    pub strain_sampled: f64,
    /// Why the run ended (`fixed_strain`, `target_met`, `cap_reached`, `drifting_at_cap`).
    pub stop_reason: String,
    /// Measured normal stress on the walls (mean of top and bottom), Pa.
    pub sigma_n_pa: Estimate,
    /// Normal stress on the top wall, Pa.
    pub sigma_n_top_pa: Estimate,
    /// Normal stress on the bottom wall, Pa.
    pub sigma_n_bottom_pa: Estimate,
    /// Shear stress on the walls (mean of top and bottom), Pa.
    pub tau_pa: Estimate,
    /// Shear stress on the top wall, Pa.
    pub tau_top_pa: Estimate,
    /// Shear stress on the bottom wall, Pa.
    pub tau_bottom_pa: Estimate,
    /// μ_eff = τ/σ_n.
    pub mu_eff: Estimate,
    /// Nominal shear rate U_w/H, 1/s.
    pub shear_rate_per_s: Estimate,
    /// Inertial number from the nominal shear rate.
    pub inertial_number: Estimate,
    /// Inertial number from the bulk velocity-profile slope (NaN when no snapshots).
    pub inertial_number_bulk: Estimate,
    /// Bulk shear rate from the slope of the mean velocity profile in the bulk slab, 1/s
    /// (NaN when no snapshots).
    pub bulk_shear_rate_per_s: Estimate,
    /// Frictional number M = I/√(μ_fl + β μ_p) with the observe settings' μ_fl and β (the
    /// fit stage refits them; this column is for a first look).
    pub frictional_number: Estimate,
    /// Solid fraction in the bulk slab.
    pub phi_s: Estimate,
    /// Whole-gap solid fraction.
    pub phi_gap: Estimate,
    /// Effective viscosity τ/γ̇, Pa·s.
    pub eta_eff_pa_s: Estimate,
    /// Granular temperature T_g, m²/s².
    pub granular_temperature_m2_s2: Estimate,
    /// Θ = ρ T_g / σ_n.
    pub theta: Estimate,
    /// Coordination number Z_c in the bulk slab.
    pub z_c: Estimate,
    /// Solid fraction of non-rattlers (≥ 3 contacts).
    pub phi_nr: Estimate,
    /// Fraction of rattlers (< 3 contacts) among bulk spheres.
    pub rattler_fraction: Estimate,
    /// Bulk Love–Weber shear stress σ_xz, Pa (cross-check of `tau_pa`).
    pub bulk_tau_pa: Estimate,
    /// Bulk Love–Weber normal stress σ_zz, Pa (cross-check of `sigma_n_pa`).
    pub bulk_sigma_n_pa: Estimate,
    /// Exponential tail rate of P(f/⟨f⟩) (|f| contact force).
    pub force_tail_rate: f64,
    /// Flow regime.
    pub regime: Option<FlowRegime>,
}

impl ObservedCase {
    /// Every estimate with its column name in the observe table's order. The destructuring is
    /// exhaustive, so a new field fails to compile here until it is given a column or marked as
    /// not an estimate: this is the one list of the estimated observables.
    pub fn estimates_mut(&mut self) -> Vec<(&'static str, &mut Estimate)> {
        let ObservedCase {
            case_id: _,
            mu_p: _,
            sigma_n_target_pa: _,
            wall_speed_m_s: _,
            mean_diameter_m: _,
            onset_strain: _,
            trusted: _,
            start_from: _,
            strain_sampled: _,
            stop_reason: _,
            sigma_n_pa,
            sigma_n_top_pa,
            sigma_n_bottom_pa,
            tau_pa,
            tau_top_pa,
            tau_bottom_pa,
            mu_eff,
            shear_rate_per_s,
            inertial_number,
            inertial_number_bulk,
            bulk_shear_rate_per_s,
            frictional_number,
            phi_s,
            phi_gap,
            eta_eff_pa_s,
            granular_temperature_m2_s2,
            theta,
            z_c,
            phi_nr,
            rattler_fraction,
            bulk_tau_pa,
            bulk_sigma_n_pa,
            force_tail_rate: _,
            regime: _,
        } = self;
        vec![
            ("sigma_n_pa", sigma_n_pa),
            ("sigma_n_top_pa", sigma_n_top_pa),
            ("sigma_n_bottom_pa", sigma_n_bottom_pa),
            ("tau_pa", tau_pa),
            ("tau_top_pa", tau_top_pa),
            ("tau_bottom_pa", tau_bottom_pa),
            ("mu_eff", mu_eff),
            ("shear_rate_per_s", shear_rate_per_s),
            ("inertial_number", inertial_number),
            ("inertial_number_bulk", inertial_number_bulk),
            ("bulk_shear_rate_per_s", bulk_shear_rate_per_s),
            ("frictional_number", frictional_number),
            ("phi_s", phi_s),
            ("phi_gap", phi_gap),
            ("eta_eff_pa_s", eta_eff_pa_s),
            ("granular_temperature_m2_s2", granular_temperature_m2_s2),
            ("theta", theta),
            ("z_c", z_c),
            ("phi_nr", phi_nr),
            ("rattler_fraction", rattler_fraction),
            ("bulk_tau_pa", bulk_tau_pa),
            ("bulk_sigma_n_pa", bulk_sigma_n_pa),
        ]
    }

    /// Every estimate (by value) with its column name, in [`ObservedCase::estimates_mut`]'s order.
    pub fn estimates(&self) -> Vec<(&'static str, Estimate)> {
        let mut copy = self.clone();
        copy.estimates_mut()
            .into_iter()
            .map(|(name, e)| (name, *e))
            .collect()
    }

    /// The estimate of column `name`, if it is one.
    pub fn estimate_mut(&mut self, name: &str) -> Option<&mut Estimate> {
        self.estimates_mut()
            .into_iter()
            .find(|(n, _)| *n == name)
            .map(|(_, e)| e)
    }
}
