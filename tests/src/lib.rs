//! Shared scenes and helpers for the granrheo integration tests: the paper's material (softened
//! to a stiffness number κ), contact specs, small packings and shear cells, wall-free gases,
//! and recorders that keep what they are given.
#![warn(missing_docs)]

use granrheo_sim::rng::CaseRng;
use granrheo_sim::{
    pack, youngs_from_kappa, CellSpec, ContactLaw, ContactSpec, Dissipation, Material, NormalFloor,
    Numerics, PackSpec, Packing, RecordRequest, Recorder, Sample, ShearSpec, ShearStart,
    SizeDistribution, Snapshot, SphereKind, SphereState, SystemConfig, TopWallMode,
    WallContactMass, WallControl,
};

/// σ_n of the paper's reference case, Pa.
pub const SIGMA_N_PA: f64 = 100.0;

/// The paper's limestone-like material with E softened to stiffness number `kappa` at σ_n = 100 Pa.
pub fn material(kappa: f64) -> Material {
    Material {
        youngs_pa: youngs_from_kappa(kappa, 0.2, SIGMA_N_PA),
        poisson: 0.2,
        density_kg_m3: 2650.0,
    }
}

/// Contact spec with α, floor and μ_p.
pub fn contact(kappa: f64, alpha: f64, floor: NormalFloor, mu_p: f64) -> ContactSpec {
    ContactSpec {
        material: material(kappa),
        dissipation: Dissipation::Alpha(alpha),
        normal_floor: floor,
        mu_p,
    }
}

/// The paper's size distribution, 2.0–2.5 mm.
pub fn sizes() -> SizeDistribution {
    SizeDistribution {
        d_min_m: 2.0e-3,
        d_max_m: 2.5e-3,
    }
}

/// Default numerics: dt = 0.2 t_R, skin 0.25 mm, guard at δ = 0.1 d.
pub fn numerics(threads: usize) -> Numerics {
    Numerics {
        dt_fraction: 0.2,
        skin_m: 0.25e-3,
        threads,
        max_overlap_fraction: 0.1,
    }
}

/// Default wall control: the wall weighs what its spheres weigh, damped at 0.1 of critical (the
/// packing itself is strongly dissipative; a heavier damping biases the time-averaged wall
/// force by c_w ⟨ż⟩ while the packing still dilates).
pub fn wall_control() -> WallControl {
    WallControl {
        mass_factor: 1.0,
        damping_ratio: 0.1,
        contact_mass: WallContactMass::Body,
        layer: granrheo_sim::spec::WallLayer::NO_PASSABLE_HOLES,
    }
}

/// A small pack spec: `n` mobile spheres in an `lx` × `ly` box, κ = 1e4, μ_p = `mu_p`.
pub fn small_pack_spec(
    n: usize,
    lx: f64,
    ly: f64,
    mu_p: f64,
    seed: u64,
    threads: usize,
) -> PackSpec {
    PackSpec {
        contact: contact(1e4, 0.9, NormalFloor::Unclamped, mu_p),
        sizes: sizes(),
        cell: CellSpec {
            lx_m: lx,
            ly_m: ly,
            n_mobile: n,
        },
        sigma_n_pa: SIGMA_N_PA,
        seed,
        numerics: numerics(threads),
        wall: wall_control(),
        ke_per_sphere_tolerance: 1e-5,
        max_steps: 2_000_000,
        settle: granrheo_sim::SettleDynamics::Inertial,
        approach_overlap_fraction: granrheo_sim::pack::APPROACH_OVERLAP_FRACTION,
    }
}

/// A packed small cell (about 150 mobile spheres in 12 × 11 mm), shared by several tests.
pub fn small_packing(seed: u64) -> Packing {
    pack(&small_pack_spec(150, 12e-3, 11e-3, 0.4, seed, 1)).expect("small packing")
}

/// A shear spec for the small cell.
pub fn small_shear_spec(
    mu_p: f64,
    wall_speed: f64,
    strain: f64,
    threads: usize,
    record: RecordRequest,
) -> ShearSpec {
    ShearSpec {
        contact: contact(1e4, 0.9, NormalFloor::Unclamped, mu_p),
        sigma_n_pa: SIGMA_N_PA,
        wall_speed_m_s: wall_speed,
        numerics: numerics(threads),
        wall: wall_control(),
        strain_total: strain,
        record,
    }
}

/// A wall-free configuration: `n` spheres in an `l` × `l` periodic layer of thickness `h`,
/// placed without overlap, random velocities of scale `v` (in-plane) and `vz`, random spins
/// of scale `w`. Sorted by tag.
pub fn random_gas(
    seed: u64,
    n: usize,
    l: f64,
    h: f64,
    v: f64,
    vz: f64,
    w: f64,
) -> Vec<SphereState> {
    let mut rng = CaseRng::new(seed);
    let s = sizes();
    let mut out: Vec<SphereState> = Vec::new();
    let mut attempts = 0;
    while out.len() < n {
        attempts += 1;
        assert!(attempts < 10_000_000, "gas insertion failed");
        let r = 0.5 * rng.uniform_in(s.d_min_m, s.d_max_m);
        let p = [
            rng.uniform_in(0.0, l),
            rng.uniform_in(0.0, l),
            rng.uniform_in(0.0, h),
        ];
        let free = out.iter().all(|o| {
            let dx = granrheo_sim::neighbor::min_image(p[0] - o.pos_m[0], l);
            let dy = granrheo_sim::neighbor::min_image(p[1] - o.pos_m[1], l);
            let dz = p[2] - o.pos_m[2];
            dx * dx + dy * dy + dz * dz >= (r + o.radius_m) * (r + o.radius_m)
        });
        if !free {
            continue;
        }
        let vel = [
            v * rng.uniform_in(-1.0, 1.0),
            v * rng.uniform_in(-1.0, 1.0),
            vz * rng.uniform_in(-1.0, 1.0),
        ];
        let omega = [
            w * rng.uniform_in(-1.0, 1.0),
            w * rng.uniform_in(-1.0, 1.0),
            w * rng.uniform_in(-1.0, 1.0),
        ];
        out.push(SphereState {
            tag: out.len() as u32,
            kind: SphereKind::Mobile,
            radius_m: r,
            pos_m: p,
            vel_m_s: vel,
            omega_rad_s: omega,
        });
    }
    out
}

/// System config of a wall-free periodic layer `l` × `l` with contact `c` at dt = `dt_fraction` t_R(d_min).
pub fn gas_config(c: &ContactSpec, l: f64, dt_fraction: f64, threads: usize) -> SystemConfig {
    let alpha = match c.dissipation {
        Dissipation::Alpha(a) => a,
        Dissipation::Restitution(e) => {
            granrheo_sim::alpha_from_restitution(e, c.normal_floor).expect("alpha")
        }
    };
    SystemConfig {
        lx_m: l,
        ly_m: l,
        material: c.material,
        law: ContactLaw::new(c, alpha),
        dt_s: dt_fraction * granrheo_sim::rayleigh_time_s(&c.material, sizes().d_min_m),
        skin_m: 0.25e-3,
        threads,
        max_overlap_fraction: 0.3,
        kinetic_energy_limit_j: f64::INFINITY,
        wall_speed_m_s: 0.0,
        top_wall: TopWallMode::Fixed,
        z_bottom_m: -1.0,
        z_top_m: 1.0,
        top_wall_vz_m_s: 0.0,
        wall_contact_mass: WallContactMass::Body,
    }
}

/// A recorder that keeps everything.
#[derive(Debug, Default)]
pub struct KeepAll {
    /// Samples in order.
    pub samples: Vec<Sample>,
    /// Snapshots in order.
    pub snapshots: Vec<Snapshot>,
    /// Progress fractions reported.
    pub progress: Vec<f64>,
    /// The final state, when the spec asked for it.
    pub final_state: Option<ShearStart>,
    /// Stop after this many samples (adaptive-stop tests); None: never.
    pub stop_after_samples: Option<usize>,
}

impl Recorder for KeepAll {
    fn should_stop(&mut self) -> bool {
        self.stop_after_samples
            .is_some_and(|n| self.samples.len() >= n)
    }
    fn on_final_state(&mut self, state: &ShearStart) {
        self.final_state = Some(state.clone());
    }
    fn on_sample(&mut self, sample: &Sample) {
        self.samples.push(*sample);
    }
    fn on_snapshot(&mut self, snapshot: &Snapshot) {
        self.snapshots.push(snapshot.clone());
    }
    fn on_progress(&mut self, fraction_done: f64) {
        self.progress.push(fraction_done);
    }
}

/// Relative difference |a − b| / max(|a|, |b|, tiny).
pub fn rel_diff(a: f64, b: f64) -> f64 {
    (a - b).abs() / a.abs().max(b.abs()).max(1e-300)
}
