//! The particle system and its time step: state in structure-of-arrays form, the Verlet pair
//! list with tangential history, the force pass (in `force_pass`: pairs added onto the spheres
//! in pair order, on one thread or one domain of spheres per thread), the walls and the
//! top-wall pressure control, and the numerical guard.
//!
//! Integrator: velocity Verlet (kick ½dt, drift dt, forces, kick ½dt). Forces are evaluated with
//! the half-step velocities, as in LAMMPS; the small velocity lag this causes lowers the measured
//! restitution at coarse dt (see `collision`). Rotations are integrated for ω only (spheres need
//! no orientation).
//!
//! Determinism: every sphere's force is the sum of its pairs' contributions added in the order
//! of the pair list (sorted by tag pair), whatever the thread count (see `force_pass`). Global
//! sums (wall forces, energies) are taken serially in tag order. Contact history ξ lives with
//! the pair and is carried across rebuilds by merging the old and new (i, j)-sorted lists.

// `!(x <= limit)` is deliberate: it is true for NaN as well as for values above the limit.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use crate::checkpoint::{PairOutput, PairRecord, SystemCheckpoint};
use crate::contact::ContactLaw;
use crate::error::SimError;
use crate::force_pass::{force_pass, worst_overlap, Kin, Layout, Motion, PassLaw, PassState};
use crate::integrator;
use crate::material::sphere_mass_kg;
use crate::neighbor::{CellList, Pair, Space};
use crate::parallel::Pool;
use crate::record::{ContactState, SphereKind, SphereState, Spring};
use crate::spec::{Material, WallContactMass};
use crate::vec3::{dot, is_finite, norm2, Vec3};
use crate::wall::step::{NonFiniteWall, WallMotion, WallSpheres, WallState};
use crate::wall::TopWallMode;

/// Everything a [`System`] needs besides its spheres.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SystemConfig {
    /// Periodic length in x, m.
    pub lx_m: f64,
    /// Periodic length in y, m.
    pub ly_m: f64,
    /// Material of every sphere (masses from its density).
    pub material: Material,
    /// Contact law constants.
    pub law: ContactLaw,
    /// Time step, s.
    pub dt_s: f64,
    /// Verlet skin, m.
    pub skin_m: f64,
    /// Worker threads.
    pub threads: usize,
    /// Guard: largest allowed δ / min(d_i, d_j).
    pub max_overlap_fraction: f64,
    /// Guard: largest allowed mobile kinetic energy, J (infinite disables).
    pub kinetic_energy_limit_j: f64,
    /// Relative wall speed U_w, m/s: bottom spheres move at −U_w/2, top at +U_w/2 in x.
    pub wall_speed_m_s: f64,
    /// Top wall z motion.
    pub top_wall: TopWallMode,
    /// Bottom wall reference plane, m.
    pub z_bottom_m: f64,
    /// Top wall reference plane, m.
    pub z_top_m: f64,
    /// Top wall z velocity at the start, m/s.
    pub top_wall_vz_m_s: f64,
    /// Which mass a glued sphere brings to a mobile–wall contact's m_eff.
    pub wall_contact_mass: WallContactMass,
}

const KE_CHECK_EVERY: u64 = 64;

/// The mass sphere `kind` (own mass `own_kg`) brings to the reduced mass of its contacts in
/// this system, kg (see [`crate::wall::contact_mass_kg`]).
pub fn contact_mass_kg(cfg: &SystemConfig, kind: SphereKind, own_kg: f64) -> f64 {
    crate::wall::contact_mass_kg(cfg.wall_contact_mass, &cfg.top_wall, kind, own_kg)
}

/// A periodic box of spheres with optional rough walls. See the module docs for the step.
#[derive(Debug)]
pub struct System {
    cfg: SystemConfig,
    frictional: bool,
    tag: Vec<u32>,
    kind: Vec<SphereKind>,
    mobile: Vec<bool>,
    mass: Vec<f64>,
    /// The mass a sphere brings to a pair's reduced mass: its own if mobile, its wall body's
    /// if glued (see [`contact_mass_kg`]).
    contact_mass: Vec<f64>,
    inv_mass: Vec<f64>,
    inv_inertia: Vec<f64>,
    kin: Vec<Kin>,
    /// Force (0..3) and torque (3..6) on every sphere from the last force evaluation.
    ft: Vec<[f64; 6]>,
    pos_at_build: Vec<Vec3>,
    radius: Vec<f64>,
    walls: WallSpheres,
    // Verlet list
    cells: CellList,
    pairs: Vec<Pair>,
    xi: Vec<Vec3>,
    /// Per pair: the output of its last evaluation.
    pair_out: Vec<PairOutput>,
    /// Domains (one per thread) and cross pairs of the current pair list.
    layout: Layout,
    scratch_pairs: Vec<Pair>,
    scratch_xi: Vec<Vec3>,
    // walls
    z_top: f64,
    vz_top: f64,
    top_fz: f64,
    // counters
    step: u64,
    time_s: f64,
    rebuilds: u64,
    max_disp2: f64,
}

/// FIRE's measures of a synchronised state ([`System::descent_power`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Descent {
    /// P = Σ (F·v + T·ω) over the mobile spheres + (F_z − σ_n L_x L_y − c_w ż) ż of a
    /// pressure-controlled top wall, W.
    pub power_w: f64,
    /// |v| over the mobile spheres' translational components, m/s.
    pub speed_m_s: f64,
    /// |F| over the same components, N.
    pub force_n: f64,
}

impl System {
    /// Builds a system from spheres sorted by unique tag; computes the initial forces.
    /// Wall spheres get the wall velocities; top-wall spheres keep their z offset from the
    /// top plane.
    ///
    /// The initial force evaluation also applies its half kick and spring increment to the
    /// given state (a first-step error of O(dt) that every packing start has always had; kept
    /// so that no existing key's bytes change). [`System::from_state`] takes the state as given.
    pub fn new(cfg: SystemConfig, spheres: &[SphereState]) -> Result<System, SimError> {
        let mut s = Self::unforced(cfg, spheres)?;
        s.compute_forces(false, &Pool::new(1))?;
        Ok(s)
    }

    /// A system continuing an earlier run's state: spheres as given, tangential springs
    /// carried over (sorted by tag pair; a spring whose pair is not in the new pair list is
    /// dropped, as at a rebuild; ignored when μ_p = 0). The initial forces include the springs,
    /// and evaluating them changes neither the velocities nor the springs.
    pub fn from_state(
        cfg: SystemConfig,
        spheres: &[SphereState],
        springs: &[Spring],
    ) -> Result<System, SimError> {
        let mut s = Self::unforced(cfg, spheres)?;
        if s.frictional && !springs.is_empty() {
            s.seed_springs(springs);
        }
        let (kin, xi, vz_top) = (s.kin.clone(), s.xi.clone(), s.vz_top);
        s.compute_forces(false, &Pool::new(1))?;
        for (k, given) in s.kin.iter_mut().zip(&kin) {
            k.vel = given.vel;
            k.omega = given.omega;
        }
        s.xi = xi;
        s.vz_top = vz_top;
        Ok(s)
    }

    /// The system with its pair list built and no forces evaluated yet.
    fn unforced(cfg: SystemConfig, spheres: &[SphereState]) -> Result<System, SimError> {
        for w in spheres.windows(2) {
            if w[0].tag >= w[1].tag {
                return Err(SimError::InvalidPacking {
                    reason: format!("sphere tags not strictly increasing at tag {}", w[1].tag),
                });
            }
        }
        let n = spheres.len();
        let mut s = System {
            cfg,
            frictional: cfg.law.mu_p > 0.0,
            tag: Vec::with_capacity(n),
            kind: Vec::with_capacity(n),
            mobile: Vec::with_capacity(n),
            mass: Vec::with_capacity(n),
            contact_mass: Vec::with_capacity(n),
            inv_mass: Vec::with_capacity(n),
            inv_inertia: Vec::with_capacity(n),
            kin: Vec::with_capacity(n),
            ft: vec![[0.0; 6]; n],
            pos_at_build: Vec::with_capacity(n),
            radius: Vec::with_capacity(n),
            walls: WallSpheres::default(),
            cells: CellList::default(),
            pairs: Vec::new(),
            xi: Vec::new(),
            pair_out: Vec::new(),
            layout: Layout::default(),
            scratch_pairs: Vec::new(),
            scratch_xi: Vec::new(),
            z_top: cfg.z_top_m,
            vz_top: cfg.top_wall_vz_m_s,
            top_fz: 0.0,
            step: 0,
            time_s: 0.0,
            rebuilds: 0,
            max_disp2: 0.0,
        };
        let half_u = 0.5 * cfg.wall_speed_m_s;
        for (idx, sp) in spheres.iter().enumerate() {
            let m = sphere_mass_kg(&cfg.material, sp.radius_m);
            let is_mobile = sp.kind == SphereKind::Mobile;
            s.tag.push(sp.tag);
            s.kind.push(sp.kind);
            s.mobile.push(is_mobile);
            s.mass.push(m);
            s.contact_mass.push(contact_mass_kg(&cfg, sp.kind, m));
            s.inv_mass.push(if is_mobile { 1.0 / m } else { 0.0 });
            s.inv_inertia.push(if is_mobile {
                1.0 / (0.4 * m * sp.radius_m * sp.radius_m)
            } else {
                0.0
            });
            s.radius.push(sp.radius_m);
            let (vel, omega) = match sp.kind {
                SphereKind::Mobile => (sp.vel_m_s, sp.omega_rad_s),
                SphereKind::BottomWall => {
                    s.walls.bottom.push(idx as u32);
                    ([-half_u, 0.0, 0.0], [0.0; 3])
                }
                SphereKind::TopWall => {
                    s.walls.top.push(idx as u32);
                    ([half_u, 0.0, s.vz_top], [0.0; 3])
                }
            };
            s.walls.top_dz_m.push(if sp.kind == SphereKind::TopWall {
                sp.pos_m[2] - cfg.z_top_m
            } else {
                0.0
            });
            s.kin.push(Kin {
                pos: sp.pos_m,
                vel,
                omega,
                radius: sp.radius_m,
            });
            if !is_finite(sp.pos_m) || !is_finite(vel) || !is_finite(omega) {
                return Err(SimError::InvalidPacking {
                    reason: format!("non-finite state of sphere tag {}", sp.tag),
                });
            }
        }
        s.rebuild(&Pool::new(1));
        s.rebuilds = 0;
        Ok(s)
    }

    /// Puts carried-over springs on the pairs of the current list: both are sorted by index
    /// pair, and spheres are sorted by tag, so one merge walk finds them.
    fn seed_springs(&mut self, springs: &[Spring]) {
        let index = |tag: u32| self.tag.binary_search(&tag).ok();
        let mut wanted: Vec<((u32, u32), Vec3)> = springs
            .iter()
            .filter_map(|sp| Some(((index(sp.tag_i)? as u32, index(sp.tag_j)? as u32), sp.xi_m)))
            .collect();
        wanted.sort_by_key(|w| w.0);
        let mut o = 0usize;
        for (k, p) in self.pairs.iter().enumerate() {
            while o < wanted.len() && wanted[o].0 < (p.i, p.j) {
                o += 1;
            }
            if o < wanted.len() && wanted[o].0 == (p.i, p.j) {
                self.xi[k] = wanted[o].1;
            }
        }
    }

    /// Steps taken since construction.
    pub fn step_index(&self) -> u64 {
        self.step
    }

    /// Simulated time since construction, s.
    pub fn time_s(&self) -> f64 {
        self.time_s
    }

    /// Neighbour-list rebuilds since construction (the initial build not counted).
    pub fn neighbour_rebuilds(&self) -> u64 {
        self.rebuilds
    }

    /// Time step, s.
    pub fn dt_s(&self) -> f64 {
        self.cfg.dt_s
    }

    /// The configuration.
    pub fn config(&self) -> &SystemConfig {
        &self.cfg
    }

    /// Number of spheres (mobile and wall).
    pub fn len(&self) -> usize {
        self.tag.len()
    }

    /// True when there are no spheres.
    pub fn is_empty(&self) -> bool {
        self.tag.is_empty()
    }

    /// Bytes held by the engine's per-sphere and per-pair arrays (capacities, scratch included).
    pub fn heap_bytes(&self) -> usize {
        use crate::capacity_bytes as cap;
        cap(&self.tag)
            + cap(&self.kind)
            + cap(&self.mobile)
            + cap(&self.mass)
            + cap(&self.contact_mass)
            + cap(&self.inv_mass)
            + cap(&self.inv_inertia)
            + cap(&self.walls.top_dz_m)
            + cap(&self.kin)
            + cap(&self.ft)
            + cap(&self.pos_at_build)
            + cap(&self.radius)
            + cap(&self.walls.top)
            + cap(&self.walls.bottom)
            + cap(&self.pairs)
            + cap(&self.xi)
            + cap(&self.pair_out)
            + self.layout.heap_bytes()
            + cap(&self.scratch_pairs)
            + cap(&self.scratch_xi)
            + self.cells.heap_bytes()
    }

    /// Number of Verlet pairs currently listed.
    pub fn verlet_pair_count(&self) -> usize {
        self.pairs.len()
    }

    /// Top wall reference plane z, m.
    pub fn z_top_m(&self) -> f64 {
        self.z_top
    }

    /// Top wall z velocity, m/s.
    pub fn top_wall_vz_m_s(&self) -> f64 {
        self.vz_top
    }

    /// Sets the top wall's z velocity while it is in [`TopWallMode::Fixed`] (kinematic driving);
    /// ignored under pressure control. Takes effect from the next step's drift.
    pub fn set_fixed_top_wall_vz(&mut self, vz_m_s: f64) {
        if self.cfg.top_wall == TopWallMode::Fixed {
            self.vz_top = vz_m_s;
        }
    }

    /// Sets the mobile velocities (tag order of mobile spheres) — used to impose the initial
    /// shear profile. Forces are not recomputed (they depend on velocities only through damping
    /// and are recomputed at the next step).
    pub fn set_mobile_velocity(&mut self, f: impl Fn(Vec3) -> Vec3) {
        for k in self.kin.iter_mut().zip(self.mobile.iter()) {
            if *k.1 {
                k.0.vel = f(k.0.pos);
            }
        }
    }

    /// Advances `steps` steps. On return positions, velocities and forces are synchronised
    /// (the half kicks of consecutive steps are fused internally, with bitwise the same result).
    pub fn advance(&mut self, steps: u64) -> Result<(), SimError> {
        if steps == 0 {
            return Ok(());
        }
        self.with_pool(|sys, pool| sys.advance_with(steps, pool))
    }

    /// Advances one step at a time, calling `after_step` with the synchronised system after
    /// each, until it returns `Ok(false)` or an error; returns the steps taken. The worker
    /// threads start once for the whole loop, not once per step (a per-step start made a
    /// two-thread packing many times slower than one thread on a loaded machine). Each step is
    /// exactly `advance(1)`, so the result is bitwise that of calling it in a loop.
    pub fn advance_each(
        &mut self,
        mut after_step: impl FnMut(&mut System) -> Result<bool, SimError>,
    ) -> Result<u64, SimError> {
        self.with_pool(|sys, pool| {
            let mut steps = 0u64;
            loop {
                sys.advance_with(1, pool)?;
                steps += 1;
                if !after_step(sys)? {
                    return Ok(steps);
                }
            }
        })
    }

    /// Runs `f` with this system's worker pool (threads started and stopped around it).
    fn with_pool<R>(&mut self, f: impl FnOnce(&mut System, &Pool) -> R) -> R {
        let threads = self.cfg.threads.max(1);
        if threads == 1 {
            return f(self, &Pool::new(1));
        }
        let pool = Pool::new(threads);
        struct Shutdown<'a>(&'a Pool);
        impl Drop for Shutdown<'_> {
            fn drop(&mut self) {
                self.0.shutdown();
            }
        }
        std::thread::scope(|s| {
            for k in 1..threads {
                let p = &pool;
                s.spawn(move || p.worker(k));
            }
            let _stop = Shutdown(&pool);
            f(self, &pool)
        })
    }

    fn advance_with(&mut self, steps: u64, pool: &Pool) -> Result<(), SimError> {
        self.first_half_and_drift();
        for s in 0..steps {
            if self.max_disp2 > 0.25 * self.cfg.skin_m * self.cfg.skin_m {
                self.rebuild(pool);
            }
            let last = s + 1 == steps;
            self.compute_forces(!last, pool)?;
            self.step += 1;
            self.time_s = self.step as f64 * self.cfg.dt_s;
            if self.step.is_multiple_of(KE_CHECK_EVERY) {
                self.check_kinetic_energy()?;
            }
        }
        Ok(())
    }

    /// First half kick (mobile spheres and top wall) and drift (all spheres).
    fn first_half_and_drift(&mut self) {
        let h = 0.5 * self.cfg.dt_s;
        let dt = self.cfg.dt_s;
        let mut md2 = self.max_disp2;
        for i in 0..self.kin.len() {
            if self.mobile[i] {
                let k = &mut self.kin[i];
                integrator::half_kick(
                    k,
                    &self.ft[i],
                    self.inv_mass[i] * h,
                    self.inv_inertia[i] * h,
                );
                integrator::drift(k, dt);
                md2 = md2.max(integrator::displacement2(&k.pos, &self.pos_at_build[i]));
            }
        }
        self.max_disp2 = md2;
        self.walls_first_half_and_drift();
    }

    /// Top wall: first half kick and drift; wall spheres moved to the new wall positions.
    fn walls_first_half_and_drift(&mut self) {
        let walls = wall_motion(&self.cfg, &self.walls, &self.pos_at_build);
        let mut st = self.wall_state();
        let md2 = walls.start(&mut st, &mut self.kin, 0);
        self.set_wall_state(st);
        self.max_disp2 = self.max_disp2.max(md2);
    }

    fn wall_state(&self) -> WallState {
        WallState {
            z_top_m: self.z_top,
            vz_top_m_s: self.vz_top,
            top_fz_n: self.top_fz,
        }
    }

    fn set_wall_state(&mut self, st: WallState) {
        self.z_top = st.z_top_m;
        self.vz_top = st.vz_top_m_s;
        self.top_fz = st.top_fz_n;
    }

    /// Rebuilds the Verlet list (wrapping x, y into the box) and carries the history over.
    fn rebuild(&mut self, pool: &Pool) {
        let (lx, ly) = (self.cfg.lx_m, self.cfg.ly_m);
        for k in &mut self.kin {
            if k.pos[0] >= lx {
                k.pos[0] -= lx;
            } else if k.pos[0] < 0.0 {
                k.pos[0] += lx;
            }
            if k.pos[1] >= ly {
                k.pos[1] -= ly;
            } else if k.pos[1] < 0.0 {
                k.pos[1] += ly;
            }
        }
        self.pos_at_build.clear();
        self.pos_at_build.extend(self.kin.iter().map(|k| k.pos));
        // The old list is kept only for the history merge, then freed; the new one is sized
        // from the old one (pair counts change little between rebuilds).
        let expected = self.pairs.len() + self.pairs.len() / 8 + 16;
        self.scratch_pairs = std::mem::replace(&mut self.pairs, Vec::with_capacity(expected));
        self.scratch_xi = std::mem::take(&mut self.xi);
        let law = self.cfg.law;
        let (radius, mass) = (&self.radius, &self.contact_mass);
        let space = Space {
            pos: &self.pos_at_build,
            radius,
            mobile: &self.mobile,
            lx,
            ly,
            skin_m: self.cfg.skin_m,
        };
        let chunks = pool.threads();
        if chunks <= 1 {
            let pairs = &mut self.pairs;
            self.cells.build(&space, |i, j, sx, sy| {
                pairs.push(verlet_pair(&law, radius, mass, i, j, sx, sy))
            });
        } else {
            // The search of each run of spheres on its own member (the pairs come out in the
            // same order: runs in order, each sorted).
            self.cells.bin(&space);
            let (cells, n) = (&self.cells, self.kin.len());
            let runs = pool.for_each(chunks, |c| {
                let mut pairs = Vec::with_capacity(expected / chunks + 16);
                let mut row = Vec::new();
                cells.search(
                    c * n / chunks..(c + 1) * n / chunks,
                    &space,
                    &mut row,
                    |i, j, sx, sy| pairs.push(verlet_pair(&law, radius, mass, i, j, sx, sy)),
                );
                pairs
            });
            for run in runs {
                self.pairs.extend_from_slice(&run);
            }
        }
        if self.frictional {
            self.xi = vec![[0.0; 3]; self.pairs.len()];
            let old = &self.scratch_pairs;
            let mut o = 0usize;
            for (k, p) in self.pairs.iter().enumerate() {
                while o < old.len() && (old[o].i, old[o].j) < (p.i, p.j) {
                    o += 1;
                }
                if o < old.len() && (old[o].i, old[o].j) == (p.i, p.j) {
                    self.xi[k] = self.scratch_xi[o];
                }
            }
        }
        self.scratch_pairs = Vec::new();
        self.scratch_xi = Vec::new();
        self.pair_out = vec![PairOutput::default(); self.pairs.len()];
        self.layout
            .build(&self.pairs, self.kin.len(), self.cfg.threads);
        self.max_disp2 = 0.0;
        self.rebuilds += 1;
    }

    /// Pair forces, the second half kick (and when `fuse_next` the next step's first half
    /// kick and drift), then the walls.
    fn compute_forces(&mut self, fuse_next: bool, pool: &Pool) -> Result<(), SimError> {
        let dt = self.cfg.dt_s;
        let limit = self.cfg.max_overlap_fraction;
        let (walls, wall_state) = (
            wall_motion(&self.cfg, &self.walls, &self.pos_at_build),
            self.wall_state(),
        );
        let reports = force_pass(
            &mut self.layout,
            pool,
            PassLaw {
                law: self.cfg.law,
                dt,
                frictional: self.frictional,
                limit,
            },
            PassState {
                pairs: &self.pairs,
                kin: &mut self.kin,
                ft: &mut self.ft,
                xi: &mut self.xi,
                out: &mut self.pair_out,
            },
            &Motion {
                mobile: &self.mobile,
                inv_mass: &self.inv_mass,
                inv_inertia: &self.inv_inertia,
                pos_at_build: &self.pos_at_build,
                dt,
                fuse_next,
                walls: Some((walls, wall_state)),
            },
        );
        if let Some((ratio, k)) = worst_overlap(&reports) {
            let p = self.pairs[k];
            return Err(SimError::Unstable {
                step: self.step + 1,
                tags: vec![self.tag[p.i as usize], self.tag[p.j as usize]],
                quantity: "overlap/diameter",
                value: ratio,
                limit,
            });
        }
        let mut md2 = 0.0f64;
        for r in &reports {
            if let Some(i) = r.first_non_finite {
                return Err(SimError::Unstable {
                    step: self.step + 1,
                    tags: vec![self.tag[i]],
                    quantity: "non-finite state",
                    value: f64::NAN,
                    limit: f64::MAX,
                });
            }
            md2 = md2.max(r.max_disp2);
        }
        self.max_disp2 = md2;
        // Walls: force on the top wall, its second half kick, then (fused) the next first half
        // (done by the pass's domain jobs when they could).
        let stepped = match reports.last().and_then(|r| r.walls) {
            Some(done) => done.map(|st| self.set_wall_state(st)),
            None => {
                let mut st = wall_state;
                let done = walls.finish_top(&mut st, &mut self.kin, &self.ft, 0);
                let md2 = match done {
                    Ok(()) if fuse_next => walls.start(&mut st, &mut self.kin, 0),
                    _ => 0.0,
                };
                self.set_wall_state(st);
                self.max_disp2 = self.max_disp2.max(md2);
                done
            }
        };
        if let Err(NonFiniteWall(vz)) = stepped {
            return Err(SimError::Unstable {
                step: self.step + 1,
                tags: self
                    .walls
                    .top
                    .first()
                    .map(|&t| vec![self.tag[t as usize]])
                    .unwrap_or_default(),
                quantity: "non-finite state",
                value: vz,
                limit: f64::MAX,
            });
        }
        Ok(())
    }

    fn check_kinetic_energy(&self) -> Result<(), SimError> {
        let limit = self.cfg.kinetic_energy_limit_j;
        if !limit.is_finite() {
            return Ok(());
        }
        let ke = self.kinetic_energy_j().0;
        if !(ke <= limit) {
            // Name the sphere with the largest kinetic energy.
            let mut best = (0.0f64, 0usize);
            for i in 0..self.kin.len() {
                if self.mobile[i] {
                    let e = 0.5 * self.mass[i] * norm2(self.kin[i].vel);
                    if !(e <= best.0) {
                        best = (e, i);
                    }
                }
            }
            return Err(SimError::Unstable {
                step: self.step,
                tags: vec![self.tag[best.1]],
                quantity: "kinetic energy",
                value: ke,
                limit,
            });
        }
        Ok(())
    }

    /// (translational, rotational) kinetic energy of the mobile spheres, J, summed in tag order.
    pub fn kinetic_energy_j(&self) -> (f64, f64) {
        let (mut et, mut er) = (0.0, 0.0);
        for i in 0..self.kin.len() {
            if self.mobile[i] {
                let k = &self.kin[i];
                et += 0.5 * self.mass[i] * norm2(k.vel);
                er += 0.5 * (0.4 * self.mass[i] * k.radius * k.radius) * norm2(k.omega);
            }
        }
        (et, er)
    }

    /// FIRE's measures of the synchronised state, summed in tag order (`relax`).
    pub(crate) fn descent_power(&self) -> Descent {
        let (mut p, mut v2, mut f2) = (0.0, 0.0, 0.0);
        for i in 0..self.kin.len() {
            if self.mobile[i] {
                let (k, f) = (&self.kin[i], &self.ft[i]);
                p += f[0] * k.vel[0] + f[1] * k.vel[1] + f[2] * k.vel[2];
                p += f[3] * k.omega[0] + f[4] * k.omega[1] + f[5] * k.omega[2];
                v2 += norm2(k.vel);
                f2 += f[0] * f[0] + f[1] * f[1] + f[2] * f[2];
            }
        }
        if let TopWallMode::Pressure {
            sigma_n_pa,
            damping_n_s_m,
            ..
        } = self.cfg.top_wall
        {
            let load_n = sigma_n_pa * self.cfg.lx_m * self.cfg.ly_m;
            p += (self.top_fz - load_n - damping_n_s_m * self.vz_top) * self.vz_top;
        }
        Descent {
            power_w: p,
            speed_m_s: v2.sqrt(),
            force_n: f2.sqrt(),
        }
    }

    /// FIRE's steering: v ← (1 − a) v + a |v| F̂ for every mobile sphere, with the global norms
    /// of `d` ([`System::descent_power`] of this state; translation only: spin is left to its
    /// torques).
    pub(crate) fn steer_velocities(&mut self, a: f64, d: &Descent) {
        if d.force_n <= 0.0 {
            return;
        }
        let g = a * d.speed_m_s / d.force_n;
        for i in 0..self.kin.len() {
            if self.mobile[i] {
                let (k, f) = (&mut self.kin[i], &self.ft[i]);
                for (v, fc) in k.vel.iter_mut().zip(f) {
                    *v = (1.0 - a) * *v + g * fc;
                }
            }
        }
    }

    /// Changes the time step from the next step on (FIRE's adaptive step). `time_s` stays
    /// step × dt, so it is not a physical time after a change: only the pack stage uses this.
    pub(crate) fn set_dt_s(&mut self, dt_s: f64) {
        self.cfg.dt_s = dt_s;
    }

    /// Stops every mobile sphere (velocity and spin) and the top wall: FIRE's answer to an
    /// uphill step.
    pub(crate) fn halt(&mut self) {
        for i in 0..self.kin.len() {
            if self.mobile[i] {
                self.kin[i].vel = [0.0; 3];
                self.kin[i].omega = [0.0; 3];
            }
        }
        if self.cfg.top_wall != TopWallMode::Fixed {
            self.vz_top = 0.0;
            for &t in &self.walls.top {
                self.kin[t as usize].vel[2] = 0.0;
            }
        }
    }

    /// Total linear momentum of the mobile spheres, kg m/s, summed in tag order.
    pub fn momentum_kg_m_s(&self) -> Vec3 {
        let mut p = [0.0; 3];
        for i in 0..self.kin.len() {
            if self.mobile[i] {
                for (c, pc) in p.iter_mut().enumerate() {
                    *pc += self.mass[i] * self.kin[i].vel[c];
                }
            }
        }
        p
    }

    /// Elastic energy stored in the touching pairs' normal springs, (2/5) k_n δ^{5/2}, J
    /// (the tangential springs are not included).
    pub fn normal_elastic_energy_j(&self) -> f64 {
        let mut e = 0.0;
        for p in &self.pairs {
            let (b, reach) = self.branch(p);
            let r2 = norm2(b);
            if r2 < reach * reach {
                let d = reach - r2.sqrt();
                e += 0.4 * p.k_n * d * d * d.sqrt();
            }
        }
        e
    }

    /// Sum of the contact forces on the spheres of one wall body (in tag order), N.
    pub fn wall_force_n(&self, kind: SphereKind) -> Vec3 {
        let idx = match kind {
            SphereKind::TopWall => &self.walls.top,
            SphereKind::BottomWall => &self.walls.bottom,
            SphereKind::Mobile => return [0.0; 3],
        };
        let mut f = [0.0; 3];
        for &i in idx {
            for (c, fc) in f.iter_mut().enumerate() {
                *fc += self.ft[i as usize][c];
            }
        }
        f
    }

    /// Force on sphere i of pair k from the last evaluation, N.
    fn force_on_i(&self, k: usize) -> Vec3 {
        self.pair_out[k].force_on_i_n
    }

    #[inline]
    fn branch(&self, p: &Pair) -> (Vec3, f64) {
        let a = &self.kin[p.i as usize];
        let b = &self.kin[p.j as usize];
        (
            [
                a.pos[0] - b.pos[0] + p.shift_x,
                a.pos[1] - b.pos[1] + p.shift_y,
                a.pos[2] - b.pos[2],
            ],
            a.radius + b.radius,
        )
    }

    /// (touching pairs, largest overlap δ in m).
    pub fn contact_stats(&self) -> (u64, f64) {
        let mut n = 0u64;
        let mut max_d = 0.0f64;
        for p in &self.pairs {
            let (b, reach) = self.branch(p);
            let r2 = norm2(b);
            if r2 < reach * reach {
                n += 1;
                max_d = max_d.max(reach - r2.sqrt());
            }
        }
        (n, max_d)
    }

    /// Touching pairs as (tag_i, tag_j), sorted.
    pub fn touching_pairs(&self) -> Vec<(u32, u32)> {
        self.pairs
            .iter()
            .filter(|p| {
                let (b, reach) = self.branch(p);
                norm2(b) < reach * reach
            })
            .map(|p| (self.tag[p.i as usize], self.tag[p.j as usize]))
            .collect()
    }

    /// Every listed Verlet pair as (tag_i, tag_j), sorted.
    pub fn verlet_pairs(&self) -> Vec<(u32, u32)> {
        self.pairs
            .iter()
            .map(|p| (self.tag[p.i as usize], self.tag[p.j as usize]))
            .collect()
    }

    /// Touching pairs with their forces from the last evaluation, sorted by (tag_i, tag_j).
    pub fn contacts(&self) -> Vec<ContactState> {
        let mut out = Vec::new();
        for (k, p) in self.pairs.iter().enumerate() {
            let (b, reach) = self.branch(p);
            let r2 = norm2(b);
            if r2 >= reach * reach {
                continue;
            }
            let r = r2.sqrt();
            let n = [b[0] / r, b[1] / r, b[2] / r];
            let f = self.force_on_i(k);
            let f_n = dot(f, n);
            out.push(ContactState {
                tag_i: self.tag[p.i as usize],
                tag_j: self.tag[p.j as usize],
                f_n_n: f_n,
                f_t_n: [f[0] - f_n * n[0], f[1] - f_n * n[1], f[2] - f_n * n[2]],
                delta_m: reach - r,
                branch_m: b,
            });
        }
        out
    }

    /// Contact part of the Love–Weber stress: Σ over touching pairs of f_a b_b (f on i,
    /// b = r_i − r_j), N m, row-major; compressive positive.
    pub fn contact_virial_n_m(&self) -> [f64; 9] {
        let mut s = [0.0; 9];
        for (k, p) in self.pairs.iter().enumerate() {
            let (b, reach) = self.branch(p);
            if norm2(b) >= reach * reach {
                continue;
            }
            let o = self.force_on_i(k);
            for a in 0..3 {
                for c in 0..3 {
                    s[3 * a + c] += o[a] * b[c];
                }
            }
        }
        s
    }

    /// Every sphere's state, sorted by tag (positions as stored: x, y wrapped at the last
    /// rebuild, so within one skin of [0, L)). `wrap` wraps x, y into [0, L).
    pub fn spheres(&self, wrap: bool) -> Vec<SphereState> {
        let (lx, ly) = (self.cfg.lx_m, self.cfg.ly_m);
        (0..self.kin.len())
            .map(|i| {
                let k = &self.kin[i];
                let mut pos = k.pos;
                if wrap {
                    pos[0] = pos[0].rem_euclid(lx);
                    pos[1] = pos[1].rem_euclid(ly);
                    if pos[0] >= lx {
                        pos[0] = 0.0;
                    }
                    if pos[1] >= ly {
                        pos[1] = 0.0;
                    }
                }
                SphereState {
                    tag: self.tag[i],
                    kind: self.kind[i],
                    radius_m: k.radius,
                    pos_m: pos,
                    vel_m_s: k.vel,
                    omega_rad_s: k.omega,
                }
            })
            .collect()
    }

    /// Mass of each sphere in tag order, kg.
    pub fn masses_kg(&self) -> &[f64] {
        &self.mass
    }

    /// The full dynamic state as bytes, for hashing: every sphere's position, velocity and
    /// spin, the top wall's z and ż, and every nonzero tangential spring with its tag pair.
    pub fn state_bytes(&self) -> Vec<u8> {
        let mut out = Vec::with_capacity(self.kin.len() * 72 + self.xi.len() * 32 + 32);
        out.extend_from_slice(&self.step.to_le_bytes());
        for (i, k) in self.kin.iter().enumerate() {
            out.extend_from_slice(&self.tag[i].to_le_bytes());
            for v in k.pos.iter().chain(k.vel.iter()).chain(k.omega.iter()) {
                out.extend_from_slice(&v.to_le_bytes());
            }
        }
        out.extend_from_slice(&self.z_top.to_le_bytes());
        out.extend_from_slice(&self.vz_top.to_le_bytes());
        for (k, x) in self.xi.iter().enumerate() {
            if x[0] != 0.0 || x[1] != 0.0 || x[2] != 0.0 {
                let p = &self.pairs[k];
                out.extend_from_slice(&self.tag[p.i as usize].to_le_bytes());
                out.extend_from_slice(&self.tag[p.j as usize].to_le_bytes());
                for v in x {
                    out.extend_from_slice(&v.to_le_bytes());
                }
            }
        }
        out
    }

    /// The complete dynamic state between two steps (see [`SystemCheckpoint`]).
    pub fn checkpoint(&self) -> SystemCheckpoint {
        SystemCheckpoint {
            step: self.step,
            rebuilds: self.rebuilds,
            max_disp2_m2: self.max_disp2,
            z_top_m: self.z_top,
            vz_top_m_s: self.vz_top,
            top_fz_n: self.top_fz,
            tags: self.tag.clone(),
            radius_m: self.radius.clone(),
            pos_m: self.kin.iter().map(|k| k.pos).collect(),
            vel_m_s: self.kin.iter().map(|k| k.vel).collect(),
            omega_rad_s: self.kin.iter().map(|k| k.omega).collect(),
            force_torque: self.ft.clone(),
            pos_at_build_m: self.pos_at_build.clone(),
            pairs: self
                .pairs
                .iter()
                .map(|p| PairRecord {
                    i: p.i,
                    j: p.j,
                    shift_x_m: p.shift_x,
                    shift_y_m: p.shift_y,
                })
                .collect(),
            xi_m: self.xi.clone(),
            pair_out: self.pair_out.clone(),
        }
    }

    /// Puts a checkpoint of this same system (same spheres, same configuration) back, so the
    /// next step is bitwise the one the checkpointed run took next. A checkpoint of other
    /// spheres, or one whose arrays do not fit together, is refused and changes nothing.
    pub fn restore(&mut self, c: &SystemCheckpoint) -> Result<(), SimError> {
        let n = self.kin.len();
        let bad = |reason: String| Err(SimError::InvalidCheckpoint { reason });
        if c.tags != self.tag || c.radius_m != self.radius {
            return bad("checkpoint of other spheres (tags or radii differ)".into());
        }
        let per_sphere = [
            c.pos_m.len(),
            c.vel_m_s.len(),
            c.omega_rad_s.len(),
            c.force_torque.len(),
            c.pos_at_build_m.len(),
        ];
        if per_sphere.iter().any(|&l| l != n) {
            return bad(format!(
                "checkpoint per-sphere arrays of lengths {per_sphere:?} for {n} spheres"
            ));
        }
        let m = c.pairs.len();
        let want_xi = if self.frictional { m } else { 0 };
        if c.pair_out.len() != m || c.xi_m.len() != want_xi {
            return bad(format!(
                "checkpoint of {m} pairs with {} springs and {} outputs",
                c.xi_m.len(),
                c.pair_out.len()
            ));
        }
        let sorted = c
            .pairs
            .windows(2)
            .all(|w| (w[0].i, w[0].j) < (w[1].i, w[1].j));
        if !sorted || c.pairs.iter().any(|p| p.i >= p.j || p.j as usize >= n) {
            return bad("checkpoint pair list not sorted (i < j < n)".into());
        }
        let law = self.cfg.law;
        let (radius, mass) = (&self.radius, &self.contact_mass);
        self.pairs = c
            .pairs
            .iter()
            .map(|p| verlet_pair(&law, radius, mass, p.i, p.j, p.shift_x_m, p.shift_y_m))
            .collect();
        for (k, kin) in self.kin.iter_mut().enumerate() {
            kin.pos = c.pos_m[k];
            kin.vel = c.vel_m_s[k];
            kin.omega = c.omega_rad_s[k];
        }
        self.ft.clone_from(&c.force_torque);
        self.pos_at_build.clone_from(&c.pos_at_build_m);
        self.xi.clone_from(&c.xi_m);
        self.pair_out.clone_from(&c.pair_out);
        self.layout.build(&self.pairs, n, self.cfg.threads);
        self.step = c.step;
        self.time_s = self.step as f64 * self.cfg.dt_s;
        self.rebuilds = c.rebuilds;
        self.max_disp2 = c.max_disp2_m2;
        self.z_top = c.z_top_m;
        self.vz_top = c.vz_top_m_s;
        self.top_fz = c.top_fz_n;
        Ok(())
    }

    /// Tangential springs of the touching pairs, ((tag_i, tag_j), ξ in m), sorted.
    pub fn springs(&self) -> Vec<((u32, u32), Vec3)> {
        self.xi
            .iter()
            .enumerate()
            .filter(|(_, x)| x[0] != 0.0 || x[1] != 0.0 || x[2] != 0.0)
            .map(|(k, x)| {
                (
                    (
                        self.tag[self.pairs[k].i as usize],
                        self.tag[self.pairs[k].j as usize],
                    ),
                    *x,
                )
            })
            .collect()
    }
}

/// The Verlet pair (i, j) with its image shift and contact constants (from the radii and the
/// contact masses): the one constructor of a rebuild and of a restored checkpoint.
#[inline]
fn verlet_pair(
    law: &ContactLaw,
    radius: &[f64],
    contact_mass: &[f64],
    i: u32,
    j: u32,
    shift_x: f64,
    shift_y: f64,
) -> Pair {
    let (a, b) = (i as usize, j as usize);
    let (k_n, eta_n) = law.pair_constants(radius[a], radius[b], contact_mass[a], contact_mass[b]);
    Pair {
        i,
        j,
        shift_x,
        shift_y,
        k_n,
        eta_n,
    }
}

/// The walls' part of a step for `cfg`'s walls and these spheres.
fn wall_motion<'a>(
    cfg: &SystemConfig,
    spheres: &'a WallSpheres,
    pos_at_build: &'a [Vec3],
) -> WallMotion<'a> {
    WallMotion {
        mode: cfg.top_wall,
        lx_m: cfg.lx_m,
        ly_m: cfg.ly_m,
        dt_s: cfg.dt_s,
        wall_speed_m_s: cfg.wall_speed_m_s,
        spheres,
        pos_at_build,
    }
}
