//! `granrheo bench engine`: times the sim engine on the reference cell of issue 2.
//!
//! Reference cell: 2000 mobile spheres (2.0–2.5 mm) plus two rough walls (≈ 640 glued spheres)
//! in the paper's 58.3 × 30 mm periodic box, μ_p = 0.4, α = 0.9 (unclamped), σ_n = 100 Pa, E
//! softened to E = 1.92e8 Pa (E_eff = 1e8 Pa; κ = 1.59e4 in DESIGN's convention, see [`YOUNGS_PA`]), dt = 0.2 t_R(d_min) ≈ 3.98e-6 s, skin
//! 0.25 mm, U_w = 0.036 m/s (I ≈ 0.03). The cell is packed and then sheared for
//! [`PREP_STRAIN`] to reach a flowing contact network; that state is cached once in the system
//! temporary directory (file name keyed by blake3 of the preparation specs, content checked by
//! blake3) and reloaded by later runs. Only the timed `steps` of the sheared cell count.
//!
//! Reported: particle-steps per second (wall and mobile spheres counted), ns per contact per
//! step, steps per second, neighbour rebuilds in the timed run, peak RSS (VmHWM of
//! /proc/self/status) and its share per sphere.

use std::time::Instant;

use granrheo_sim::{
    kappa_from_youngs, pack, shear, shear_system, CellSpec, ContactSpec, Dissipation, Material,
    NormalFloor, Numerics, PackSpec, Packing, RecordRequest, Recorder, Sample, ShearSpec,
    SizeDistribution, Snapshot, SphereKind, SphereState, WallContactMass, WallControl,
};

/// Steps timed when none are given.
pub const DEFAULT_STEPS: u64 = 20_000;
/// Shear strain run (untimed) to bring the packed cell into steady flow.
pub const PREP_STRAIN: f64 = 0.25;
/// Bumped whenever the prepared state would change for the same specs.
pub const BENCH_REVISION: u32 = 2;

/// What the benchmark measured.
#[derive(Clone, Debug, PartialEq)]
pub struct EngineBenchReport {
    /// Worker threads.
    pub threads: usize,
    /// Timed steps.
    pub steps: u64,
    /// Mobile spheres.
    pub mobile_spheres: usize,
    /// Glued wall spheres.
    pub wall_spheres: usize,
    /// Friction coefficient of the timed run.
    pub mu_p: f64,
    /// Stiffness number κ.
    pub kappa: f64,
    /// Time step, s.
    pub dt_s: f64,
    /// Mean number of touching pairs over the timed run (start and end averaged).
    pub contacts_mean: f64,
    /// Verlet pairs at the end.
    pub verlet_pairs: usize,
    /// Wall-clock seconds of the timed steps.
    pub seconds: f64,
    /// (mobile + wall spheres) × steps / seconds.
    pub particle_steps_per_s: f64,
    /// seconds / (steps × contacts_mean), ns.
    pub ns_per_contact: f64,
    /// Steps per second.
    pub steps_per_s: f64,
    /// Neighbour-list rebuilds during the timed steps.
    pub neighbour_rebuilds: u64,
    /// Peak resident set size of the process, KiB (0 when /proc is unavailable).
    pub peak_rss_kib: u64,
    /// Bytes held by the engine's arrays at the end, per sphere (mobile and wall).
    pub engine_bytes_per_sphere: f64,
    /// Whether the prepared state came from the cache file.
    pub prepared_from_cache: bool,
}

impl EngineBenchReport {
    /// Peak RSS per sphere, bytes.
    pub fn peak_rss_bytes_per_sphere(&self) -> f64 {
        self.peak_rss_kib as f64 * 1024.0 / (self.mobile_spheres + self.wall_spheres) as f64
    }

    /// One JSON object (keys in a fixed order).
    pub fn to_json(&self) -> String {
        format!(
            concat!(
                "{{\"benchmark\":\"engine\",\"threads\":{},\"steps\":{},\"mobile_spheres\":{},",
                "\"wall_spheres\":{},\"mu_p\":{},\"kappa\":{},\"dt_s\":{:e},\"contacts_mean\":{:.1},",
                "\"verlet_pairs\":{},\"seconds\":{:.6},\"particle_steps_per_s\":{:.1},",
                "\"ns_per_contact\":{:.3},\"steps_per_s\":{:.3},\"neighbour_rebuilds\":{},",
                "\"peak_rss_kib\":{},\"peak_rss_bytes_per_sphere\":{:.1},\"engine_bytes_per_sphere\":{:.1},",
                "\"prepared_from_cache\":{}}}"
            ),
            self.threads,
            self.steps,
            self.mobile_spheres,
            self.wall_spheres,
            self.mu_p,
            self.kappa,
            self.dt_s,
            self.contacts_mean,
            self.verlet_pairs,
            self.seconds,
            self.particle_steps_per_s,
            self.ns_per_contact,
            self.steps_per_s,
            self.neighbour_rebuilds,
            self.peak_rss_kib,
            self.peak_rss_bytes_per_sphere(),
            self.engine_bytes_per_sphere,
            self.prepared_from_cache
        )
    }

    /// Human-readable lines.
    pub fn to_text(&self) -> String {
        format!(
            "engine benchmark: reference cell, {} mobile + {} wall spheres, μ_p = {}, κ = {:.0}, dt = {:.3e} s\n\
             threads {}: {} steps in {:.3} s\n\
             particle-steps/s  {:.3e}\n\
             ns per contact    {:.2} (mean {:.0} contacts, {} Verlet pairs)\n\
             steps/s           {:.1}\n\
             neighbour rebuilds {}\n\
             peak RSS          {} KiB ({:.0} B per sphere; engine arrays {:.0} B per sphere){}\n",
            self.mobile_spheres,
            self.wall_spheres,
            self.mu_p,
            self.kappa,
            self.dt_s,
            self.threads,
            self.steps,
            self.seconds,
            self.particle_steps_per_s,
            self.ns_per_contact,
            self.contacts_mean,
            self.verlet_pairs,
            self.steps_per_s,
            self.neighbour_rebuilds,
            self.peak_rss_kib,
            self.peak_rss_bytes_per_sphere(),
            self.engine_bytes_per_sphere,
            if self.prepared_from_cache { "\nprepared state: from cache" } else { "\nprepared state: built now" }
        )
    }
}

/// The reference cell's Young's modulus, Pa: issue 2 fixes E = 1.92e8 Pa (E_eff = E/(2(1−ν²))
/// = 1e8 Pa, "κ = 1e4" in the E_eff convention (E_eff/σ_n)^{2/3}). In DESIGN's convention
/// κ = (E/((1−ν²)σ_n))^{2/3} this is κ = 2^{2/3} × 1e4 ≈ 1.59e4, which the report states.
pub const YOUNGS_PA: f64 = 1.92e8;

fn contact(mu_p: f64) -> ContactSpec {
    ContactSpec {
        material: Material {
            youngs_pa: YOUNGS_PA,
            poisson: 0.2,
            density_kg_m3: 2650.0,
        },
        dissipation: Dissipation::Alpha(0.9),
        normal_floor: NormalFloor::Unclamped,
        mu_p,
    }
}

fn numerics(threads: usize) -> Numerics {
    Numerics {
        dt_fraction: 0.2,
        skin_m: 0.25e-3,
        threads,
        max_overlap_fraction: 0.1,
    }
}

const WALL: WallControl = WallControl {
    mass_factor: 1.0,
    damping_ratio: 0.1,
    contact_mass: WallContactMass::Body,
    layer: granrheo_sim::spec::WallLayer::NO_PASSABLE_HOLES,
};

/// The reference cell's pack spec.
pub fn reference_pack_spec(threads: usize) -> PackSpec {
    PackSpec {
        contact: contact(0.4),
        sizes: SizeDistribution {
            d_min_m: 2.0e-3,
            d_max_m: 2.5e-3,
        },
        cell: CellSpec {
            lx_m: 58.3e-3,
            ly_m: 30e-3,
            n_mobile: 2000,
        },
        sigma_n_pa: 100.0,
        seed: 2024,
        numerics: numerics(threads),
        wall: WALL,
        ke_per_sphere_tolerance: 1e-5,
        max_steps: 5_000_000,
        settle: granrheo_sim::SettleDynamics::Inertial,
        approach_overlap_fraction: granrheo_sim::pack::APPROACH_OVERLAP_FRACTION,
    }
}

/// The reference cell's shear spec for `strain` with friction `mu_p`.
pub fn reference_shear_spec(threads: usize, mu_p: f64, strain: f64) -> ShearSpec {
    ShearSpec {
        contact: contact(mu_p),
        sigma_n_pa: 100.0,
        wall_speed_m_s: 0.036,
        numerics: numerics(threads),
        wall: WALL,
        strain_total: strain,
        record: RecordRequest::default(),
    }
}

struct LastSnapshot(Option<Snapshot>);

impl Recorder for LastSnapshot {
    fn on_sample(&mut self, _sample: &Sample) {}
    fn on_snapshot(&mut self, snapshot: &Snapshot) {
        self.0 = Some(snapshot.clone());
    }
}

/// Packs the reference cell and shears it for [`PREP_STRAIN`]; returns the sheared state as a
/// packing whose velocities have the start-of-shear profile removed (so that `shear` adding it
/// back restores them).
pub fn prepare_reference_cell(threads: usize) -> Result<Packing, String> {
    let packed = pack(&reference_pack_spec(threads)).map_err(|e| e.to_string())?;
    let mut spec = reference_shear_spec(threads, 0.4, PREP_STRAIN);
    let (_, total) = shear_system(&packed, &spec).map_err(|e| e.to_string())?;
    spec.record = RecordRequest {
        snapshot_every_steps: total,
        snapshot_particles: true,
        ..Default::default()
    };
    let mut last = LastSnapshot(None);
    shear(&packed, &spec, &mut last).map_err(|e| e.to_string())?;
    let snap = last.0.ok_or("preparation produced no snapshot")?;
    let h0 = snap.z_top_m - snap.z_bottom_m;
    let z_mid = 0.5 * (snap.z_top_m + snap.z_bottom_m);
    let mut spheres = snap.spheres;
    for s in &mut spheres {
        if s.kind == SphereKind::Mobile {
            s.vel_m_s[0] -= spec.wall_speed_m_s * (s.pos_m[2] - z_mid) / h0;
        }
    }
    Ok(Packing {
        lx_m: packed.lx_m,
        ly_m: packed.ly_m,
        z_bottom_m: snap.z_bottom_m,
        z_top_m: snap.z_top_m,
        top_wall_vz_m_s: 0.0,
        spheres,
        steps: packed.steps,
        final_kinetic_energy_j: packed.final_kinetic_energy_j,
    })
}

fn encode(p: &Packing) -> Vec<u8> {
    let mut b = Vec::new();
    for v in [
        p.lx_m,
        p.ly_m,
        p.z_bottom_m,
        p.z_top_m,
        p.top_wall_vz_m_s,
        p.final_kinetic_energy_j,
    ] {
        b.extend_from_slice(&v.to_le_bytes());
    }
    b.extend_from_slice(&p.steps.to_le_bytes());
    b.extend_from_slice(&(p.spheres.len() as u64).to_le_bytes());
    for s in &p.spheres {
        b.extend_from_slice(&s.tag.to_le_bytes());
        b.push(s.kind as u8);
        b.extend_from_slice(&s.radius_m.to_le_bytes());
        for v in s.pos_m.iter().chain(&s.vel_m_s).chain(&s.omega_rad_s) {
            b.extend_from_slice(&v.to_le_bytes());
        }
    }
    let h = blake3::hash(&b);
    b.extend_from_slice(h.as_bytes());
    b
}

fn decode(b: &[u8]) -> Option<Packing> {
    if b.len() < 32 {
        return None;
    }
    let (body, sum) = b.split_at(b.len() - 32);
    if blake3::hash(body).as_bytes() != sum {
        return None;
    }
    let mut at = 0usize;
    let f64_at = |at: &mut usize| -> Option<f64> {
        let v = f64::from_le_bytes(body.get(*at..*at + 8)?.try_into().ok()?);
        *at += 8;
        Some(v)
    };
    let head: Vec<f64> = (0..6).map(|_| f64_at(&mut at)).collect::<Option<_>>()?;
    let steps = u64::from_le_bytes(body.get(at..at + 8)?.try_into().ok()?);
    let n = u64::from_le_bytes(body.get(at + 8..at + 16)?.try_into().ok()?) as usize;
    at += 16;
    let mut spheres = Vec::with_capacity(n);
    for _ in 0..n {
        let tag = u32::from_le_bytes(body.get(at..at + 4)?.try_into().ok()?);
        let kind = match *body.get(at + 4)? {
            0 => SphereKind::Mobile,
            1 => SphereKind::BottomWall,
            2 => SphereKind::TopWall,
            _ => return None,
        };
        at += 5;
        let radius_m = f64_at(&mut at)?;
        let mut v = [0.0; 9];
        for x in &mut v {
            *x = f64_at(&mut at)?;
        }
        spheres.push(SphereState {
            tag,
            kind,
            radius_m,
            pos_m: [v[0], v[1], v[2]],
            vel_m_s: [v[3], v[4], v[5]],
            omega_rad_s: [v[6], v[7], v[8]],
        });
    }
    Some(Packing {
        lx_m: head[0],
        ly_m: head[1],
        z_bottom_m: head[2],
        z_top_m: head[3],
        top_wall_vz_m_s: head[4],
        final_kinetic_energy_j: head[5],
        steps,
        spheres,
    })
}

fn cache_path() -> std::path::PathBuf {
    let key = blake3::hash(
        format!(
            "granrheo bench engine rev {BENCH_REVISION} prep strain {PREP_STRAIN}\n{:?}\n{:?}",
            reference_pack_spec(1),
            reference_shear_spec(1, 0.4, PREP_STRAIN)
        )
        .as_bytes(),
    );
    std::env::temp_dir().join(format!("granrheo-bench-{}.bin", &key.to_hex()[..16]))
}

/// The prepared reference cell, from the cache file when it is there and intact, built (and
/// cached, atomically) otherwise. Returns (packing, from_cache).
pub fn reference_cell(threads: usize) -> Result<(Packing, bool), String> {
    let path = cache_path();
    if let Ok(bytes) = std::fs::read(&path) {
        if let Some(p) = decode(&bytes) {
            return Ok((p, true));
        }
    }
    let p = prepare_reference_cell(threads)?;
    // A cache of the prepared state only: failing to keep it costs the next run its time.
    let _ = crate::cache::store::write_atomic(&path, &encode(&p));
    Ok((p, false))
}

/// Peak resident set size (VmHWM), KiB; 0 when unavailable.
pub fn peak_rss_kib() -> u64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("VmHWM:"))
                .and_then(|l| l.split_whitespace().nth(1).and_then(|v| v.parse().ok()))
        })
        .unwrap_or(0)
}

/// One cache line of its own, so that [`core_link_round_trip_ns`] times one line's transfers.
#[repr(align(128))]
struct Line(std::sync::atomic::AtomicU64);

/// The round trip in ns of one cache line passed between two spinning threads, up to `trips`
/// times or for 20 ms, whichever ends first (the median of 5 such runs): what every line
/// written on one core and read on the other costs the engine's two threads. On the build VM
/// it is ~75 ns or ~500 ns depending on where the hypervisor has put the two virtual CPUs, and
/// the two-thread speed-up follows it (docs/measurements.md §27). The threads are not pinned
/// and yield after a while: on a machine whose other work shares their cores the figure is
/// mostly scheduling, and the time limits keep the call short (≤ 0.15 s) even then.
pub fn core_link_round_trip_ns(trips: u64) -> f64 {
    use std::sync::atomic::{AtomicU64, Ordering};
    const STOP: u64 = u64::MAX;
    const LIMIT: std::time::Duration = std::time::Duration::from_millis(20);
    const WARM_UP: std::time::Duration = std::time::Duration::from_millis(10);
    // Spins before a waiting thread yields its core (a partner descheduled on the same CPU).
    const SPINS: u32 = 2_000;
    let wait_for = |line: &AtomicU64, want: u64| {
        let mut spins = 0u32;
        loop {
            let v = line.load(Ordering::Acquire);
            if v == want || v == STOP {
                return v;
            }
            spins += 1;
            if spins < SPINS {
                std::hint::spin_loop();
            } else {
                spins = 0;
                std::thread::yield_now();
            }
        }
    };
    let trips = trips.max(1);
    let mut runs: Vec<f64> = (0..5)
        .map(|_| {
            let line = Line(AtomicU64::new(0));
            let line = &line.0;
            std::thread::scope(|s| {
                s.spawn(move || {
                    let mut k = 0u64;
                    while wait_for(line, 2 * k + 1) != STOP {
                        line.store(2 * k + 2, Ordering::Release);
                        k += 1;
                    }
                });
                // Unpinned, the new thread may start on this thread's CPU: a warm-up gives the
                // scheduler time to move it before the timing starts.
                let mut k = 0u64;
                let trip = |k: &mut u64| {
                    line.store(2 * *k + 1, Ordering::Release);
                    wait_for(line, 2 * *k + 2);
                    *k += 1;
                };
                let warm = Instant::now();
                while !k.is_multiple_of(64) || warm.elapsed() < WARM_UP {
                    trip(&mut k);
                }
                let (t0, k0) = (Instant::now(), k);
                while k - k0 < trips && (!(k - k0).is_multiple_of(64) || t0.elapsed() < LIMIT) {
                    trip(&mut k);
                }
                let ns = t0.elapsed().as_secs_f64() * 1e9 / (k - k0).max(1) as f64;
                line.store(STOP, Ordering::Release);
                ns
            })
        })
        .collect();
    runs.sort_by(f64::total_cmp);
    runs[2]
}

/// A case of a manifest sheared from a cached packing for `strain` (the probes in `examples/`):
/// the packing, the case's shear spec, the system after the strain and the wall seconds that
/// took.
pub fn sheared_case(
    manifest: &std::path::Path,
    case_id: &str,
    packing_file: &std::path::Path,
    strain: f64,
) -> Result<(Packing, ShearSpec, granrheo_sim::System, f64), String> {
    let campaign = crate::manifest::load_campaign(manifest).map_err(|e| e.to_string())?;
    let case = campaign
        .case(case_id)
        .ok_or_else(|| format!("no case {case_id} in {}", manifest.display()))?;
    let table = crate::parquet_io::read_table(packing_file).map_err(|e| e.to_string())?;
    let packing = crate::stages::pack::packing_from_table(&table).map_err(|e| e.to_string())?;
    let spec = case.shear_spec(&packing);
    let (mut sys, total) = shear_system(&packing, &spec).map_err(|e| e.to_string())?;
    let start = Instant::now();
    sys.advance((total as f64 * strain / spec.strain_total) as u64)
        .map_err(|e| e.to_string())?;
    Ok((packing, spec, sys, start.elapsed().as_secs_f64()))
}

/// Particle-steps per second of `steps` steps of the reference shear (μ_p = 0.4) on `cell` at
/// `threads` engine threads: the probes' one timed run (`examples/`), without the report.
pub fn reference_rate(cell: &Packing, threads: usize, steps: u64) -> Result<f64, String> {
    shear_rate(cell, &reference_shear_spec(threads, 0.4, 1e3), steps)
}

/// Particle-steps per second of `steps` steps of `spec` from `cell` (the probes' timed run).
pub fn shear_rate(cell: &Packing, spec: &ShearSpec, steps: u64) -> Result<f64, String> {
    let (mut sys, _) = shear_system(cell, spec).map_err(|e| e.to_string())?;
    let start = Instant::now();
    sys.advance(steps).map_err(|e| e.to_string())?;
    Ok(cell.spheres.len() as f64 * steps as f64 / start.elapsed().as_secs_f64())
}

/// Runs the benchmark: `steps` timed steps at `threads` threads, μ_p = 0.4.
pub fn engine_bench(threads: usize, steps: u64) -> Result<EngineBenchReport, String> {
    engine_bench_with(threads, steps, 0.4)
}

/// As [`engine_bench`] with another μ_p for the timed run (μ_p = 0 measures what skipping the
/// tangential path saves; the prepared state is the same).
pub fn engine_bench_with(
    threads: usize,
    steps: u64,
    mu_p: f64,
) -> Result<EngineBenchReport, String> {
    engine_bench_tiled(threads, steps, mu_p, (1, 1))
}

/// As [`engine_bench_with`] on the reference cell repeated `tile` = (nx, ny) times in x and
/// y (`granrheo_sim::pack::tile`): the same state per sphere in a cell nx·ny times larger, so
/// that the ratio to (1, 1) measures what the cell's size alone costs.
pub fn engine_bench_tiled(
    threads: usize,
    steps: u64,
    mu_p: f64,
    tile: (usize, usize),
) -> Result<EngineBenchReport, String> {
    if threads == 0 || steps == 0 || tile.0 == 0 || tile.1 == 0 {
        return Err(format!(
            "threads ({threads}), steps ({steps}) and tile ({}x{}) must be ≥ 1",
            tile.0, tile.1
        ));
    }
    let (small, from_cache) = reference_cell(threads)?;
    let cell = if tile == (1, 1) {
        small
    } else {
        granrheo_sim::pack::tile(&small, tile.0, tile.1)
    };
    let spec = reference_shear_spec(threads, mu_p, 1e3);
    let (mut sys, _) = shear_system(&cell, &spec).map_err(|e| e.to_string())?;
    let c0 = sys.contact_stats().0;
    let start = Instant::now();
    sys.advance(steps).map_err(|e| e.to_string())?;
    let seconds = start.elapsed().as_secs_f64();
    let c1 = sys.contact_stats().0;
    let contacts_mean = 0.5 * (c0 + c1) as f64;
    let n_mobile = cell
        .spheres
        .iter()
        .filter(|s| s.kind == SphereKind::Mobile)
        .count();
    let n_total = cell.spheres.len();
    Ok(EngineBenchReport {
        threads,
        steps,
        mobile_spheres: n_mobile,
        wall_spheres: n_total - n_mobile,
        mu_p,
        kappa: kappa_from_youngs(&contact(mu_p).material, 100.0),
        dt_s: sys.dt_s(),
        contacts_mean,
        verlet_pairs: sys.verlet_pair_count(),
        seconds,
        particle_steps_per_s: n_total as f64 * steps as f64 / seconds,
        ns_per_contact: seconds * 1e9 / (steps as f64 * contacts_mean.max(1.0)),
        steps_per_s: steps as f64 / seconds,
        neighbour_rebuilds: sys.neighbour_rebuilds(),
        peak_rss_kib: peak_rss_kib(),
        engine_bytes_per_sphere: sys.heap_bytes() as f64 / n_total as f64,
        prepared_from_cache: from_cache,
    })
}

/// One variant of the skip benchmark: what the engine is asked to do beyond stepping.
#[derive(Clone, Debug)]
pub struct SkipVariant {
    /// Name in the table.
    pub name: &'static str,
    /// What it measures.
    pub what: &'static str,
    /// μ_p of the run.
    pub mu_p: f64,
    /// What is recorded.
    pub record: RecordRequest,
}

/// The skip benchmark's result for one variant: the median over rounds.
#[derive(Clone, Debug)]
pub struct SkipRow {
    /// The variant.
    pub variant: SkipVariant,
    /// Median wall seconds of the timed run.
    pub seconds: f64,
    /// Particle-steps per second at that median.
    pub particle_steps_per_s: f64,
    /// Pair-list rebuilds in the run.
    pub neighbour_rebuilds: u64,
    /// Samples the recorder received.
    pub samples: u64,
    /// Snapshots the recorder received.
    pub snapshots: u64,
}

/// Counts what a run records.
#[derive(Default)]
struct Counting {
    samples: u64,
    snapshots: u64,
}

impl Recorder for Counting {
    fn on_sample(&mut self, _sample: &Sample) {
        self.samples += 1;
    }
    fn on_snapshot(&mut self, _snapshot: &Snapshot) {
        self.snapshots += 1;
    }
}

/// The variants of `granrheo bench skips`, for runs of `steps` steps on the reference cell
/// (`steps_per_strain` of its shear rate): the bare engine; samples at the standard manifest's
/// rate (every 0.002 strain), with the bulk stress, and every 10 steps (what computing the
/// observables every few steps would cost); snapshots with contacts at the standard's rate
/// (every 0.1 strain) but at least twice per run; the μ_p = 0 path against the frictional path
/// at μ_p = 1e-12 (same contacts, no friction to speak of).
pub fn skip_variants(steps: u64, steps_per_strain: f64) -> Vec<SkipVariant> {
    let every = |strain: f64| ((strain * steps_per_strain).round() as u64).max(1);
    let samples = RecordRequest {
        sample_every_steps: every(0.002),
        ..RecordRequest::default()
    };
    vec![
        SkipVariant {
            name: "bare",
            what: "stepping only (μ_p = 0.4, nothing recorded)",
            mu_p: 0.4,
            record: RecordRequest::default(),
        },
        SkipVariant {
            name: "samples",
            what: "wall-stress samples every 0.002 strain (the standard's rate)",
            mu_p: 0.4,
            record: samples,
        },
        SkipVariant {
            name: "samples+bulk",
            what: "the same samples with the bulk (Love–Weber) stress",
            mu_p: 0.4,
            record: RecordRequest {
                bulk_stress: true,
                ..samples
            },
        },
        SkipVariant {
            name: "dense-samples",
            what: "samples with the bulk stress every 10 steps",
            mu_p: 0.4,
            record: RecordRequest {
                sample_every_steps: 10,
                bulk_stress: true,
                ..RecordRequest::default()
            },
        },
        SkipVariant {
            name: "snapshots",
            what: "samples plus snapshots with particles and contacts every 0.1 strain",
            mu_p: 0.4,
            record: RecordRequest {
                snapshot_every_steps: every(0.1).min(steps / 2).max(1),
                snapshot_particles: true,
                snapshot_contacts: true,
                ..samples
            },
        },
        SkipVariant {
            name: "mu_p=0",
            what: "the frictionless path (no tangential springs)",
            mu_p: 0.0,
            record: RecordRequest::default(),
        },
        SkipVariant {
            name: "mu_p=1e-12",
            what: "the frictional path with no friction to speak of",
            mu_p: 1e-12,
            record: RecordRequest::default(),
        },
    ]
}

/// `granrheo bench skips`: every [`skip_variants`] run for `steps` steps from the prepared
/// reference cell, the variants alternated in each of `rounds` rounds (so that a drifting
/// machine affects them alike, the order rotated from round to round); the median per variant
/// (the upper one for an even count). A run's time includes building its system and first pair
/// list, the same for every variant, which pulls short runs' ratios towards 1.
pub fn skip_bench(
    threads: usize,
    steps: u64,
    rounds: usize,
    only: Option<&str>,
) -> Result<Vec<SkipRow>, String> {
    if threads == 0 || steps == 0 || rounds == 0 {
        return Err(format!(
            "threads ({threads}), steps ({steps}) and rounds ({rounds}) must be ≥ 1"
        ));
    }
    let (cell, _) = reference_cell(threads)?;
    let (_, per_strain) =
        shear_system(&cell, &reference_shear_spec(threads, 0.4, 1.0)).map_err(|e| e.to_string())?;
    let steps_per_strain = per_strain as f64;
    let strain = steps as f64 / steps_per_strain;
    let mut variants = skip_variants(steps, steps_per_strain);
    if let Some(name) = only {
        variants.retain(|v| v.name == name);
        if variants.is_empty() {
            let known: Vec<&str> = skip_variants(steps, steps_per_strain)
                .iter()
                .map(|v| v.name)
                .collect();
            return Err(format!(
                "unknown variant `{name}` (known: {})",
                known.join(", ")
            ));
        }
    }
    let mut times = vec![Vec::new(); variants.len()];
    let mut last: Vec<Option<(u64, u64, u64, u64)>> = vec![None; variants.len()];
    for round in 0..rounds {
        // Each round starts one variant later, so no variant is always first (cold) or last.
        for k in (0..variants.len()).map(|j| (j + round) % variants.len()) {
            let v = &variants[k];
            let mut spec = reference_shear_spec(threads, v.mu_p, strain);
            spec.record = v.record;
            let mut rec = Counting::default();
            let start = Instant::now();
            let summary = shear(&cell, &spec, &mut rec).map_err(|e| e.to_string())?;
            times[k].push(start.elapsed().as_secs_f64());
            last[k] = Some((
                summary.steps,
                summary.neighbour_rebuilds,
                rec.samples,
                rec.snapshots,
            ));
        }
    }
    let n_total = cell.spheres.len() as f64;
    Ok(variants
        .into_iter()
        .zip(times)
        .zip(last)
        .map(|((variant, mut t), counts)| {
            t.sort_by(f64::total_cmp);
            let seconds = t[t.len() / 2];
            let (run_steps, rebuilds, samples, snapshots) = counts.unwrap_or_default();
            SkipRow {
                variant,
                seconds,
                particle_steps_per_s: n_total * run_steps as f64 / seconds,
                neighbour_rebuilds: rebuilds,
                samples,
                snapshots,
            }
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cache_encoding_round_trips_and_detects_corruption() {
        let p = Packing {
            lx_m: 1.0,
            ly_m: 2.0,
            z_bottom_m: 0.0,
            z_top_m: 0.5,
            top_wall_vz_m_s: -1e-3,
            spheres: vec![SphereState {
                tag: 7,
                kind: SphereKind::TopWall,
                radius_m: 1e-3,
                pos_m: [0.1, 0.2, 0.3],
                vel_m_s: [1.0, 2.0, 3.0],
                omega_rad_s: [4.0, 5.0, 6.0],
            }],
            steps: 42,
            final_kinetic_energy_j: 1e-9,
        };
        let mut b = encode(&p);
        assert_eq!(decode(&b), Some(p));
        b[10] ^= 1;
        assert_eq!(decode(&b), None);
    }

    #[test]
    fn json_has_the_documented_keys() {
        let r = EngineBenchReport {
            threads: 2,
            steps: 10,
            mobile_spheres: 2000,
            wall_spheres: 640,
            mu_p: 0.4,
            kappa: 1e4,
            dt_s: 4e-6,
            contacts_mean: 5000.0,
            verlet_pairs: 9000,
            seconds: 1.0,
            particle_steps_per_s: 26400.0,
            ns_per_contact: 20.0,
            steps_per_s: 10.0,
            neighbour_rebuilds: 1,
            peak_rss_kib: 4096,
            engine_bytes_per_sphere: 700.0,
            prepared_from_cache: true,
        };
        let j = r.to_json();
        assert!(j.starts_with('{') && j.ends_with('}'));
        assert!(j.contains("\"particle_steps_per_s\":26400.0"));
        assert!(j.contains("\"ns_per_contact\":20.000"));
        assert!(r.to_text().contains("particle-steps/s"));
    }
}
