//! Test support: seeded Gaussian and exponential samples from ChaCha (Box–Muller on raw
//! uniforms), so that synthetic-data tests are reproducible.

use rand_chacha::rand_core::{RngCore, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// A seeded stream of uniforms, standard normals and exponentials.
pub struct GaussianStream {
    rng: ChaCha8Rng,
    spare: Option<f64>,
}

impl GaussianStream {
    /// A stream from `seed`.
    pub fn new(seed: u64) -> Self {
        GaussianStream {
            rng: ChaCha8Rng::seed_from_u64(seed),
            spare: None,
        }
    }

    /// Uniform in [0, 1) with 53 random bits.
    pub fn uniform(&mut self) -> f64 {
        (self.rng.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// Standard normal (Box–Muller).
    pub fn next(&mut self) -> f64 {
        if let Some(z) = self.spare.take() {
            return z;
        }
        let u1 = 1.0 - self.uniform(); // (0, 1]
        let u2 = self.uniform();
        let r = (-2.0 * u1.ln()).sqrt();
        let theta = 2.0 * std::f64::consts::PI * u2;
        self.spare = Some(r * theta.sin());
        r * theta.cos()
    }

    /// Exponential with unit mean (inverse CDF).
    pub fn exponential(&mut self) -> f64 {
        -(1.0 - self.uniform()).ln()
    }
}

/// Periodic lengths of the synthetic wall series' cell, m.
pub const LX: f64 = 0.05;
/// See [`LX`].
pub const LY: f64 = 0.02;

/// The case the synthetic wall series belong to (μ_p = 0.4, U_w = 0.04 m/s).
pub fn case_meta() -> crate::observe::CaseMeta {
    crate::observe::CaseMeta {
        case_id: "test".into(),
        mu_p: 0.4,
        sigma_n_target_pa: 100.0,
        wall_speed_m_s: 0.04,
        density_kg_m3: 2650.0,
        mean_diameter_m: 2e-3,
        lx_m: LX,
        ly_m: LY,
    }
}

/// `n` wall samples over `strain_total` strain: σ_n = 100 Pa, τ = 40 Pa × `tau_excess(γ)`
/// (μ_eff = 0.4 where the excess is 1), H = 20 mm × `height_factor(γ)` with 0.1 % noise, and
/// 5 % white noise on every force.
pub fn synthetic_walls(
    n: usize,
    strain_total: f64,
    tau_excess: impl Fn(f64) -> f64,
    height_factor: impl Fn(f64) -> f64,
    seed: u64,
) -> crate::records::WallSeries {
    let mut g = GaussianStream::new(seed);
    let area = LX * LY;
    let mut s = crate::records::WallSeries::default();
    for k in 0..n {
        let strain = strain_total * k as f64 / n as f64;
        let excess = tau_excess(strain);
        s.time_s.push(strain * 0.02 / 0.04);
        s.strain.push(strain);
        s.height_m
            .push(0.02 * height_factor(strain) * (1.0 + 0.001 * g.next()));
        s.top_force_x_n
            .push(-40.0 * excess * area * (1.0 + 0.05 * g.next()));
        s.top_force_y_n.push(0.0);
        s.top_force_z_n.push(100.0 * area * (1.0 + 0.05 * g.next()));
        s.bottom_force_x_n
            .push(40.0 * excess * area * (1.0 + 0.05 * g.next()));
        s.bottom_force_y_n.push(0.0);
        s.bottom_force_z_n
            .push(-100.0 * area * (1.0 + 0.05 * g.next()));
        s.kinetic_translational_j.push(0.0);
        s.kinetic_rotational_j.push(0.0);
        s.contacts.push(0);
    }
    s
}
