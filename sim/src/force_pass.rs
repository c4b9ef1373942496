//! The force pass of one step: every pair's contact force added onto its two spheres in pair
//! order, then the second half kick of the spheres, on one thread or on one contiguous domain
//! of spheres per thread.
//!
//! Order of the additions. Pairs (i, j) have i < j and are sorted by (i, j), so the pairs that
//! touch a sphere x come, in pair order, as: every (k, x) with k < x by increasing k, then every
//! (x, j) by increasing j; no pair after the last (x, j) touches x. The one-thread pass adds
//! them in exactly that order, and so does the domain pass below, so the bytes never depend on
//! the number of threads.
//!
//! Domains. The spheres are split into D contiguous runs (D = threads), balanced by estimated
//! cost; domain m holds the pairs whose i lies in it. A pair whose j lies in a later domain is a
//! *cross* pair. For a sphere x of domain m, the cross pairs ending in x ((k, x) with k in an
//! earlier domain) come first of all its pairs, and its own cross pairs ((x, j) with j in a
//! later domain) come last. Domain m's job, one region per step:
//! 1. evaluate its cross pairs (the only pairs that read spheres of later domains, listed at
//!    each build), and sum the j sides of the touching ones per later sphere, in pair order
//!    from zero (the *pre-sum*, one 48-byte record per sphere); publish that it is done
//!    (`evaluated[m]`);
//! 2. sweep all its pairs in pair order, block by block: evaluate every pair but the cross
//!    pairs, and list the touching ones, cross pairs included. A sphere's sum must start with
//!    the cross pairs ending in it, which earlier domains evaluate in their step 1: once every
//!    earlier domain has published, start each such sphere's sum as a copy of its pre-sum
//!    (exactly the additions the one-thread pass makes first; with three or more domains, the
//!    cross pairs of a domain after the sphere's first one are then added one by one, from
//!    copies of their outputs), then add each block's listed pairs right after the block is
//!    evaluated (while its outputs are in the L1 cache), a cross pair on its i side only;
//!    blocks evaluated before that wait in the list;
//! 3. wait until every earlier domain has published (running any that no thread has claimed
//!    yet, so one thread alone, or a thread whose partner is late, never deadlocks), and add
//!    whatever is left: the cross pairs ending here, then the waiting blocks. For each sphere
//!    this is the one-thread pass's order;
//! 4. integrate its spheres.
//!
//! Step 1 is only the cross pairs (≈ 950 of the first domain's ≈ 4 100 in the reference cell),
//! so a later domain can start its sums early and add its blocks while they are in L1; an
//! earlier layout evaluated a domain's whole *tail* (its pairs from its first cross pair on,
//! ≈ 3 200 of them, the order of the tags being mixed by packing and shear) first and added
//! it last (docs/measurements.md §28).
//!
//! A job that unwinds (a bug: the pool catches the panic and re-raises it on the caller once
//! every job is done) marks the pass abandoned, and a domain waiting for its `evaluated`
//! unwinds too instead of spinning for ever.
//!
//! Only an earlier domain reads a domain's spheres (a pair's i is never in a later domain than
//! its j), and only in its step 1, which step 3 waits for; the first domain waits for nobody.
//! Each pair is evaluated once, and its spring and output are written and read only by the
//! domain of its i, so checkpoints hold the one-thread bytes. What crosses between the cores
//! each step is then the later domains' spheres that the cross pairs read, the pre-sums and
//! (with three or more domains) the copies of the outputs added one by one: with two domains of
//! the reference cell, ≈ 565 + 296 cache lines, where reading each cross pair's output had cost
//! 1 100 lines instead of the 296 (docs/measurements.md §27: when the two cores share no
//! cache, each such line costs a transfer of ≈ 250 ns, and the pre-sum gave 1.28× at two
//! threads). (docs/measurements.md §26: this replaced a scheme in which the domain of j
//! evaluated a cross pair and the domain of i read its output, which cost a serial gather and
//! scatter per step and a skip list in the sweep, and one in which both domains evaluated
//! every cross pair.)
//!
//! Evaluation. A run of pairs is taken [`BLOCK`] pairs at a time in three sweeps: the distance
//! test (which lists the touching pairs), the contact law for the listed pairs four at a time
//! in AVX registers (`contact::pair_forces` over `lanes::F64x4`; a build without AVX takes
//! them one at a time, with the same bits), and the additions in pair order. Evaluating a
//! pair reads only kinematics and its own spring, never a force, so evaluating a block before
//! adding it changes no sum's order. (docs/measurements.md §21: 1.16–1.40× the one-pair loop
//! at one thread, depending on the machine's noise.)

// `!(x <= limit)` is deliberate: it is true for NaN as well as for values above the limit.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::{Duration, Instant};

use crate::checkpoint::PairOutput;
use crate::contact::{pair_force, ContactLaw, PairKinematics};
use crate::integrator;
use crate::neighbor::Pair;
use crate::parallel::{Disjoint, Pool};
use crate::vec3::{is_finite, norm2, Vec3};
use crate::wall::step::{NonFiniteWall, WallMotion, WallState};

/// Kinematic state of one sphere, packed for the pair pass.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) struct Kin {
    pub pos: Vec3,
    pub vel: Vec3,
    pub omega: Vec3,
    pub radius: f64,
}

/// Result of the force pass for one domain.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct DomainReport {
    /// Worst δ / min(d) above the limit among the pairs evaluated: (ratio, pair index).
    pub worst_overlap: Option<(f64, usize)>,
    pub first_non_finite: Option<usize>,
    pub max_disp2: f64,
    /// The walls' new state, from the job that stepped the top wall (see [`Motion::walls`]).
    pub walls: Option<Result<WallState, NonFiniteWall>>,
}

/// Whether overlap candidate `w` ranks above `b`: NaN first, then the larger ratio, then the
/// lower pair index (what one pass in pair order keeps).
pub(crate) fn outranks(w: (f64, usize), b: (f64, usize)) -> bool {
    match (w.0.is_nan(), b.0.is_nan()) {
        (true, false) => true,
        (false, true) => false,
        _ => w.0 > b.0 || (!(w.0 < b.0) && w.1 < b.1),
    }
}

/// The worst overlap over all the domains' reports: what one pass in pair order finds, whatever
/// the split ([`outranks`]).
pub(crate) fn worst_overlap(reports: &[DomainReport]) -> Option<(f64, usize)> {
    reports
        .iter()
        .filter_map(|r| r.worst_overlap)
        .fold(None, |worst, w| match worst {
            Some(b) if !outranks(w, b) => Some(b),
            _ => Some(w),
        })
}

/// Pairs per block of the force pass ([`Batch::add_pairs`]): its touching list (1 KiB) and
/// outputs (≤ 14 KiB) stay in the L1 cache between the law and the additions.
const BLOCK: usize = 256;

/// Which sides of its pairs [`add_touching`] adds: both (one domain), or both except the j
/// side of a pair whose j lies past the forces given (a domain's own pairs).
const BOTH_SIDES: u8 = 0;
const OWN_SIDES: u8 = 1;

/// Spins a domain waits for an earlier one before it yields its core to the thread it waits
/// for.
const SPINS_BEFORE_YIELD: u32 = 20_000;

/// Estimated cost of integrating a sphere, relative to one pair evaluation (from a profile of
/// `granrheo bench engine`).
const SPHERE_COST: f64 = 0.4;

/// Estimated cost to the domain of j of a cross pair ending in it: its share of the pre-sum
/// that domain copies from the other core's cache. (Charging it to the domain of i instead,
/// which adds it into the pre-sum, measured no better: docs/measurements.md §27. The adaptive
/// shares correct what the model misses.)
const ADD_COST: f64 = 0.1;

/// One flag per cache line: a domain spinning on another's flag does not bounce the line that
/// holds its own.
#[derive(Debug, Default)]
#[repr(align(128))]
struct Flag(AtomicU64);

/// Per-domain runs of one list: domain m's run is `items[bounds[m]..bounds[m + 1]]`.
#[derive(Debug)]
struct Runs<T> {
    items: Vec<T>,
    bounds: Vec<usize>,
}

impl<T> Default for Runs<T> {
    fn default() -> Self {
        Runs {
            items: Vec::new(),
            bounds: vec![0],
        }
    }
}

impl<T> Runs<T> {
    /// Domain m's run.
    fn of(&self, m: usize) -> &[T] {
        &self.items[self.bounds[m]..self.bounds[m + 1]]
    }

    /// Where domain m's run lies in `items` (indices into lists kept beside it).
    fn span(&self, m: usize) -> (usize, usize) {
        (self.bounds[m], self.bounds[m + 1])
    }

    /// Appends the next domain's run.
    fn push_run(&mut self, run: impl IntoIterator<Item = T>) {
        self.items.extend(run);
        self.bounds.push(self.items.len());
    }

    /// The runs of `lists`, one per domain, in order.
    fn from_lists(lists: Vec<Vec<T>>) -> Self {
        let mut runs = Runs::default();
        for list in lists {
            runs.push_run(list);
        }
        runs
    }

    fn heap_bytes(&self) -> usize {
        crate::capacity_bytes(&self.items) + crate::capacity_bytes(&self.bounds)
    }
}

/// The domains of the current Verlet list and their cross pairs (module docs), with the
/// pass's scratch: the scratch is written by the domain jobs while the domains are shared
/// read-only among them.
#[derive(Debug, Default)]
pub(crate) struct Layout {
    domains: Domains,
    scratch: Scratch,
    /// Number of the current multi-domain pass (never 0).
    epoch: u64,
}

/// What the domain jobs of a pass write besides the system's own arrays, one range per domain.
#[derive(Debug, Default)]
struct Scratch {
    /// Per ghost (`Domains::ghosts`), the copy of its sphere the domain's cross pairs read, made
    /// at the start of its job: one short run of its own memory instead of lines scattered
    /// through the other core's.
    ghost_kin: Vec<Kin>,
    /// Per ghost, its sum of the j sides of the domain's touching cross pairs ending in it,
    /// in pair order from zero, when that domain is the first whose pairs end in it
    /// (`Domains::presum`): the start of the sphere's sum, which the sphere's own domain
    /// copies instead of reading every cross pair's output from the other core's cache.
    ghost_ft: Vec<[f64; 6]>,
    /// Each domain's touching pairs, listed from its first pair's index on.
    touching: Vec<u32>,
    /// Copies of the outputs of the cross pairs that the domain of their j adds one by one
    /// (`Domains::cross_in`; only with three or more domains), written by the domain of their
    /// i in its step 1: no job reads another's pair outputs.
    cross_copy: Vec<PairOutput>,
}

/// The split of the spheres into domains, and what each domain's job reads of it.
#[derive(Debug, Default)]
struct Domains {
    /// Domain m: spheres `sphere_bounds[m]..[m + 1]`, pairs `pair_bounds[m]..[m + 1]`.
    sphere_bounds: Vec<usize>,
    pair_bounds: Vec<usize>,
    /// Per domain, the other domains' spheres its cross pairs read (increasing): its
    /// *ghosts*. A ghost's index into `ghosts.items` also indexes `presum` and the scratch's
    /// `ghost_kin` and `ghost_ft`.
    ghosts: Runs<u32>,
    /// Per domain, its cross pairs in pair order, with sphere j renumbered
    /// s1 + (its position among the domain's ghosts), and their pair indices.
    cross_pairs: Runs<Pair>,
    cross_index: Runs<u32>,
    /// Per cross pair, its slot in the scratch's `cross_copy` when the domain of its j adds
    /// it one by one (one slot per entry of `cross_in`), else `u32::MAX`.
    copy_slot: Runs<u32>,
    /// Per ghost, whether its domain is the first whose cross pairs end in the sphere (and so
    /// makes its pre-sum).
    presum: Vec<bool>,
    /// Per domain, its spheres whose sums start with a ghost's pre-sum, as (sphere, ghost).
    presum_in: Runs<(u32, u32)>,
    /// Per domain, the cross pairs ending in it that no pre-sum holds (their i lies in a
    /// later domain than the sphere's first; only with three or more domains), in pair
    /// order, as (sphere j, slot in the scratch's `cross_copy`).
    cross_in: Runs<(u32, u32)>,
    /// Per domain, the pass that last claimed it and the pass in which it last finished step 1.
    claim: Vec<Flag>,
    evaluated: Vec<Flag>,
    /// Per domain, its share of the estimated cost (summing to 1). Each build adapts the
    /// shares to the busy times measured since the previous one, so that every domain's work
    /// takes as long whatever the cost model misses (a wall, a core that reads more of the
    /// other's memory). Where the cut falls never changes a result.
    share: Vec<f64>,
    /// Per domain, its estimated cost under the current split, and the ns its job has been
    /// busy since (not waiting).
    split_cost: Vec<f64>,
    busy_ns: Vec<Flag>,
}

impl Layout {
    /// Splits `n` spheres with the sorted pair list `pairs` into `d` domains of equal estimated
    /// cost (see [`Domains::build`]) and sizes the pass's scratch for them.
    pub fn build(&mut self, pairs: &[Pair], n: usize, d: usize) {
        self.domains.build(pairs, n, d);
        if self.domains.count() > 1 {
            let ghosts = self.domains.ghosts.items.len();
            self.scratch = Scratch {
                ghost_kin: vec![Kin::default(); ghosts],
                ghost_ft: vec![[0.0; 6]; ghosts],
                touching: vec![0; pairs.len()],
                cross_copy: vec![PairOutput::default(); self.domains.cross_in.items.len()],
            };
        }
    }

    /// Number of domains.
    pub fn domains(&self) -> usize {
        self.domains.count()
    }

    /// Heap bytes held.
    pub fn heap_bytes(&self) -> usize {
        use crate::capacity_bytes as cap;
        let (d, s) = (&self.domains, &self.scratch);
        cap(&d.sphere_bounds)
            + cap(&d.pair_bounds)
            + d.ghosts.heap_bytes()
            + d.cross_pairs.heap_bytes()
            + d.cross_index.heap_bytes()
            + d.copy_slot.heap_bytes()
            + cap(&d.presum)
            + d.presum_in.heap_bytes()
            + d.cross_in.heap_bytes()
            + cap(&d.claim)
            + cap(&d.evaluated)
            + cap(&s.ghost_kin)
            + cap(&s.ghost_ft)
            + cap(&s.touching)
            + cap(&s.cross_copy)
    }
}

impl Domains {
    /// Splits `n` spheres with the sorted pair list `pairs` into `d` domains of equal estimated
    /// cost. Which pairs are cross depends on the split, so it is made twice, the second time
    /// costing the cross pairs of the first.
    fn build(&mut self, pairs: &[Pair], n: usize, d: usize) {
        let d = d.clamp(1, n.max(1));
        if d == 1 {
            // One domain: no cross pairs, nothing to allocate.
            self.sphere_bounds.clear();
            self.sphere_bounds.extend([0, n]);
            self.pair_bounds.clear();
            self.pair_bounds.extend([0, pairs.len()]);
            return;
        }
        self.adapt_shares(d);
        self.split(pairs, n, d, None);
        let cross = self.cross_flags(pairs);
        self.split(pairs, n, d, Some(&cross));
        let (sb, pb) = (&self.sphere_bounds, &self.pair_bounds);
        let mut cross_in: Vec<Vec<(u32, u32)>> = vec![Vec::new(); d];
        let mut presum_in: Vec<Vec<(u32, u32)>> = vec![Vec::new(); d];
        // The domain of each sphere's first cross pair ending in it, whose pre-sum starts the
        // sphere's sum; the domains come in order, so the first to claim a sphere is it.
        let mut first_source = vec![u32::MAX; n];
        self.ghosts = Runs::default();
        self.cross_pairs = Runs::default();
        self.cross_index = Runs::default();
        self.copy_slot = Runs::default();
        let mut copies = 0u32;
        self.presum.clear();
        for m in 0..d {
            let s1 = sb[m + 1];
            let index: Vec<u32> = (pb[m]..pb[m + 1])
                .filter(|&k| pairs[k].j as usize >= s1)
                .map(|k| k as u32)
                .collect();
            let copy: Vec<u32> = index
                .iter()
                .map(|&k| {
                    let j = pairs[k as usize].j;
                    let source = &mut first_source[j as usize];
                    if *source == u32::MAX {
                        *source = m as u32;
                    }
                    if *source == m as u32 {
                        return u32::MAX;
                    }
                    cross_in[domain_of(sb, j as usize)].push((j, copies));
                    copies += 1;
                    copies - 1
                })
                .collect();
            let mut ghosts: Vec<u32> = index.iter().map(|&k| pairs[k as usize].j).collect();
            ghosts.sort_unstable();
            ghosts.dedup();
            let g0 = self.ghosts.items.len();
            for (slot, &x) in ghosts.iter().enumerate() {
                let here = first_source[x as usize] == m as u32;
                if here {
                    presum_in[domain_of(sb, x as usize)].push((x, (g0 + slot) as u32));
                }
                self.presum.push(here);
            }
            self.cross_pairs.push_run(index.iter().map(|&k| {
                let mut q = pairs[k as usize];
                let slot = ghosts.binary_search(&q.j).expect("listed");
                q.j = (s1 + slot) as u32;
                q
            }));
            self.cross_index.push_run(index);
            self.copy_slot.push_run(copy);
            self.ghosts.push_run(ghosts);
        }
        self.presum_in = Runs::from_lists(presum_in);
        self.cross_in = Runs::from_lists(cross_in);
        self.claim = (0..d).map(|_| Flag::default()).collect();
        self.evaluated = (0..d).map(|_| Flag::default()).collect();
    }

    /// Number of domains.
    fn count(&self) -> usize {
        self.sphere_bounds.len().saturating_sub(1)
    }

    /// New shares from the busy times since the last build: each domain's speed (estimated
    /// cost per busy ns), normalised, averaged with the old shares against the noise of a
    /// shared machine. Equal shares at the first build.
    fn adapt_shares(&mut self, d: usize) {
        let busy: Vec<f64> = self
            .busy_ns
            .iter()
            .map(|b| b.0.swap(0, Ordering::Relaxed) as f64)
            .collect();
        if self.share.len() != d || busy.len() != d || self.split_cost.len() != d {
            self.share = vec![1.0 / d as f64; d];
            self.busy_ns = (0..d).map(|_| Flag::default()).collect();
            return;
        }
        if busy.iter().any(|&b| !(b > 0.0)) || self.split_cost.iter().any(|&c| !(c > 0.0)) {
            return;
        }
        let speed: Vec<f64> = self
            .split_cost
            .iter()
            .zip(&busy)
            .map(|(c, b)| c / b)
            .collect();
        let total: f64 = speed.iter().sum();
        for (w, v) in self.share.iter_mut().zip(&speed) {
            // A floor keeps every domain in the measurements.
            *w = (0.5 * *w + 0.5 * v / total).max(0.1 / d as f64);
        }
        let sum: f64 = self.share.iter().sum();
        for w in &mut self.share {
            *w /= sum;
        }
    }

    /// Whether each pair is a cross pair under the current split.
    fn cross_flags(&self, pairs: &[Pair]) -> Vec<bool> {
        let sb = &self.sphere_bounds;
        let mut flags = vec![false; pairs.len()];
        for m in 0..sb.len() - 1 {
            let (lo, hi) = (self.pair_bounds[m], self.pair_bounds[m + 1]);
            for (flag, p) in flags[lo..hi].iter_mut().zip(&pairs[lo..hi]) {
                *flag = p.j as usize >= sb[m + 1];
            }
        }
        flags
    }

    /// Splits into `d` runs with the estimated costs in the ratios of `share`: [`SPHERE_COST`]
    /// per sphere, 1 per pair to its i, and for a pair flagged in `cross` [`ADD_COST`] to its
    /// j.
    fn split(&mut self, pairs: &[Pair], n: usize, d: usize, cross: Option<&[bool]>) {
        let mut cost = vec![SPHERE_COST; n];
        for (k, p) in pairs.iter().enumerate() {
            cost[p.i as usize] += 1.0;
            if cross.is_some_and(|f| f[k]) {
                cost[p.j as usize] += ADD_COST;
            }
        }
        let mut cost_before = Vec::with_capacity(n + 1);
        cost_before.push(0.0f64);
        for (s, c) in cost.iter().enumerate() {
            cost_before.push(cost_before[s] + c);
        }
        let total = cost_before[n];
        let (sb, pb) = (&mut self.sphere_bounds, &mut self.pair_bounds);
        sb.clear();
        pb.clear();
        sb.push(0);
        pb.push(0);
        let mut before = 0.0;
        for m in 1..d {
            before += self.share[m - 1];
            let target = total * before;
            let sphere = cost_before.partition_point(|&c| c < target).min(n);
            let sphere = sphere.max(sb[m - 1]);
            sb.push(sphere);
            pb.push(pairs.partition_point(|p| (p.i as usize) < sphere));
        }
        sb.push(n);
        pb.push(pairs.len());
        self.split_cost = sb
            .windows(2)
            .map(|w| cost_before[w[1]] - cost_before[w[0]])
            .collect();
    }
}

/// The domain of sphere `s` under the bounds `sb`: the last whose start is ≤ s (empty
/// domains are skipped).
fn domain_of(sb: &[usize], s: usize) -> usize {
    sb.partition_point(|&b| b <= s) - 1
}

/// Per-pass constants of the contact law and the guard.
#[derive(Clone, Copy, Debug)]
pub(crate) struct PassLaw {
    pub law: ContactLaw,
    pub dt: f64,
    /// μ_p > 0: springs exist and are updated.
    pub frictional: bool,
    /// Guard: largest allowed δ / min(d_i, d_j).
    pub limit: f64,
}

/// What the second half kick needs besides the spheres' forces and kinematics.
pub(crate) struct Motion<'a> {
    pub mobile: &'a [bool],
    pub inv_mass: &'a [f64],
    pub inv_inertia: &'a [f64],
    pub pos_at_build: &'a [Vec3],
    pub dt: f64,
    /// Also the next step's first half kick and drift.
    pub fuse_next: bool,
    /// The walls, with their state before this pass: stepped by the domain jobs when every
    /// bottom wall sphere lies in the first domain and every top wall sphere in the last (then
    /// the last domain's report holds their new state), else left to the caller. Their spheres'
    /// memory then stays with the core that integrates them.
    pub walls: Option<(WallMotion<'a>, WallState)>,
}

impl Motion<'_> {
    /// Torques from per-radius to N m, the second half kick of the mobile spheres (and when
    /// fused the next first half kick and drift) for the spheres from `s0` on. Returns the
    /// first sphere with a non-finite state and the largest squared displacement since the
    /// last rebuild.
    fn second_half(&self, s0: usize, ft: &mut [[f64; 6]], kin: &mut [Kin]) -> (Option<usize>, f64) {
        let (h, dt) = (0.5 * self.dt, self.dt);
        let mut first_bad = None;
        let mut md2 = 0.0f64;
        for (local, (f, k)) in ft.iter_mut().zip(kin.iter_mut()).enumerate() {
            let i = s0 + local;
            f[3] *= k.radius;
            f[4] *= k.radius;
            f[5] *= k.radius;
            if !self.mobile[i] {
                continue;
            }
            let im = self.inv_mass[i] * h;
            let ii = self.inv_inertia[i] * h;
            integrator::half_kick(k, f, im, ii);
            if !(is_finite(k.vel) && is_finite(k.omega) && is_finite(k.pos)) && first_bad.is_none()
            {
                first_bad = Some(i);
            }
            if self.fuse_next {
                integrator::half_kick(k, f, im, ii);
                integrator::drift(k, dt);
                md2 = md2.max(integrator::displacement2(&k.pos, &self.pos_at_build[i]));
            }
        }
        (first_bad, md2)
    }
}

/// The state the force pass works on.
pub(crate) struct PassState<'a> {
    pub pairs: &'a [Pair],
    pub kin: &'a mut [Kin],
    /// Force (0..3) and torque (3..6) per sphere, overwritten.
    pub ft: &'a mut [[f64; 6]],
    /// Springs, one per pair (empty when not frictional).
    pub xi: &'a mut [Vec3],
    /// Output per pair (see `System::pair_out`).
    pub out: &'a mut [PairOutput],
}

/// Runs the force pass (module docs); returns one report per domain, in domain order.
pub(crate) fn force_pass(
    layout: &mut Layout,
    pool: &Pool,
    law: PassLaw,
    state: PassState<'_>,
    motion: &Motion<'_>,
) -> Vec<DomainReport> {
    let domains = layout.domains();
    if domains <= 1 {
        for f in state.ft.iter_mut() {
            *f = [0.0; 6];
        }
        let mut slots = Slices {
            xi: state.xi,
            out: state.out,
        };
        let batch = Batch::<false> {
            law: &law,
            pairs: state.pairs,
            kin: state.kin,
            base: 0,
            ghost: &[],
        };
        let mut worst = None;
        batch.add_pairs(0..state.pairs.len(), &mut slots, state.ft, &mut worst);
        let (first_non_finite, max_disp2) = motion.second_half(0, state.ft, state.kin);
        return vec![DomainReport {
            worst_overlap: worst,
            first_non_finite,
            max_disp2,
            walls: None,
        }];
    }
    layout.epoch += 1;
    let Layout {
        domains: plan,
        scratch,
        epoch,
    } = layout;
    let sb = &plan.sphere_bounds;
    let walls = motion.walls.filter(|(w, _)| {
        w.spheres
            .bottom
            .last()
            .is_none_or(|&b| (b as usize) < sb[1])
            && w.spheres
                .top
                .first()
                .is_none_or(|&t| t as usize >= sb[domains - 1])
    });
    let mut reports = vec![DomainReport::default(); domains];
    let shared = Shared {
        law,
        epoch: *epoch,
        pairs: state.pairs,
        plan,
        ghost_kin: Disjoint::new(&mut scratch.ghost_kin),
        ghost_ft: Disjoint::new(&mut scratch.ghost_ft),
        kin: Disjoint::new(state.kin),
        ft: Disjoint::new(state.ft),
        xi: Disjoint::new(&mut *state.xi),
        out: Disjoint::new(&mut *state.out),
        touching: Disjoint::new(&mut scratch.touching),
        cross_copy: Disjoint::new(&mut scratch.cross_copy),
        reports: Disjoint::new(&mut reports),
        motion,
        walls,
        abandoned: AtomicBool::new(false),
    };
    pool.for_each(domains, |m| shared.try_run(m));
    reports
}

/// Where the pass keeps each pair's spring and output.
trait PairSlots {
    fn spring(&mut self, k: usize) -> &mut Vec3;
    fn output(&mut self, k: usize) -> &mut PairOutput;
}

/// Every pair's spring and output, as plain slices (the one-thread pass).
struct Slices<'a> {
    xi: &'a mut [Vec3],
    out: &'a mut [PairOutput],
}

impl PairSlots for Slices<'_> {
    #[inline(always)]
    fn spring(&mut self, k: usize) -> &mut Vec3 {
        &mut self.xi[k]
    }
    #[inline(always)]
    fn output(&mut self, k: usize) -> &mut PairOutput {
        &mut self.out[k]
    }
}

/// The springs and outputs of a domain's own pairs `base..`, as plain slices (`xi` is empty
/// when not frictional). Kept apart from [`Slices`] so that the one-thread pass indexes
/// without the offset (≈ 3 % of its time, `bench engine --threads 1`).
struct OwnSlices<'a> {
    xi: &'a mut [Vec3],
    out: &'a mut [PairOutput],
    base: usize,
}

impl PairSlots for OwnSlices<'_> {
    #[inline(always)]
    fn spring(&mut self, k: usize) -> &mut Vec3 {
        &mut self.xi[k - self.base]
    }
    #[inline(always)]
    fn output(&mut self, k: usize) -> &mut PairOutput {
        &mut self.out[k - self.base]
    }
}

/// A domain's cross pairs, numbered by their position c in its cross list: pair c's spring
/// and output are those of pair `index[c]` among the domain's own.
struct CrossSlots<'a> {
    own: OwnSlices<'a>,
    index: &'a [u32],
}

impl PairSlots for CrossSlots<'_> {
    #[inline(always)]
    fn spring(&mut self, c: usize) -> &mut Vec3 {
        self.own.spring(self.index[c] as usize)
    }
    #[inline(always)]
    fn output(&mut self, c: usize) -> &mut PairOutput {
        self.own.output(self.index[c] as usize)
    }
}

/// A run of pairs and the kinematics of the spheres they touch (`kin[s - base]` for sphere s).
/// With `G` (a domain's cross pairs), a sphere past the end of `kin` is a ghost:
/// `ghost[s - base - kin.len()]`, a copy of another domain's sphere.
struct Batch<'a, const G: bool> {
    law: &'a PassLaw,
    pairs: &'a [Pair],
    kin: &'a [Kin],
    base: usize,
    ghost: &'a [Kin],
}

impl<const G: bool> Batch<'_, G> {
    #[inline(always)]
    fn pair(&self, k: usize) -> &Pair {
        &self.pairs[k]
    }

    #[inline(always)]
    fn sphere(&self, s: u32) -> &Kin {
        let l = s as usize - self.base;
        if G && l >= self.kin.len() {
            &self.ghost[l - self.kin.len()]
        } else {
            &self.kin[l]
        }
    }

    /// Evaluates the pairs `range` and adds each touching one onto both its spheres, [`BLOCK`]
    /// pairs at a time, so that the touching list and the outputs just written are still in
    /// the L1 cache when they are added ([`Self::evaluate_run`], [`add_touching`]). Each
    /// sphere's sum keeps the order of one sweep in pair order. Inlined into its caller:
    /// compiled on its own it ran 1.2–1.36× slower (docs/measurements.md §23).
    #[inline(always)]
    fn add_pairs(
        &self,
        range: std::ops::Range<usize>,
        slots: &mut Slices<'_>,
        ft: &mut [[f64; 6]],
        worst: &mut Option<(f64, usize)>,
    ) {
        let mut touching = [0u32; BLOCK];
        for lo in range.clone().step_by(BLOCK) {
            let block = lo..(lo + BLOCK).min(range.end);
            let count = self.evaluate_run(block, &mut touching, slots, worst);
            add_touching::<BOTH_SIDES>(self.pairs, &touching[..count], (slots.out, 0), ft, 0);
        }
    }

    /// Evaluates the pairs `range` in sweeps of at most [`BLOCK`] pairs: the distance test (a
    /// pair that does not touch has its spring reset and its output marked), then the law for
    /// the touching ones, four at a time where the CPU can (the same bits as one at a time:
    /// `lanes`). Lists the touching pairs in `touching` (at least as long as `range`) and
    /// returns their number; `worst` goes on from the pairs evaluated before (the worst
    /// overlap above the limit, as `note_overlap` keeps it).
    #[inline(always)]
    fn evaluate_run(
        &self,
        range: std::ops::Range<usize>,
        touching: &mut [u32],
        slots: &mut impl PairSlots,
        worst: &mut Option<(f64, usize)>,
    ) -> usize {
        let mut count = 0usize;
        for lo in range.clone().step_by(BLOCK) {
            let block = lo..(lo + BLOCK).min(range.end);
            let listed = &mut touching[count..];
            let n = self.sift(block, listed, slots);
            evaluate(self, &listed[..n], slots, worst);
            count += n;
        }
        count
    }

    /// As [`Self::evaluate_run`] for one block of a domain's pairs whose cross pairs (sphere j
    /// from `s1` on) were evaluated already: those are only listed, when touching, in
    /// `touching`, the pairs to add; the others are tested and evaluated.
    #[inline(always)]
    fn evaluate_own(
        &self,
        block: std::ops::Range<usize>,
        s1: usize,
        touching: &mut [u32],
        slots: &mut impl PairSlots,
        worst: &mut Option<(f64, usize)>,
    ) -> usize {
        let mut fresh = [0u32; BLOCK];
        let (mut n, mut count) = (0usize, 0usize);
        for k in block {
            let p = self.pair(k);
            if p.j as usize >= s1 {
                if slots.output(k).is_touching() {
                    touching[count] = k as u32;
                    count += 1;
                }
            } else if self.sift_one(k, p, slots) {
                fresh[n] = k as u32;
                touching[count] = k as u32;
                n += 1;
                count += 1;
            }
        }
        evaluate(self, &fresh[..n], slots, worst);
        count
    }

    /// The distance test of pair k: whether it touches; if not, its spring is reset and its
    /// output marked not touching.
    #[inline(always)]
    fn sift_one(&self, k: usize, p: &Pair, slots: &mut impl PairSlots) -> bool {
        let (a, b) = (self.sphere(p.i), self.sphere(p.j));
        if touches(p, a, b) {
            return true;
        }
        if self.law.frictional {
            *slots.spring(k) = [0.0; 3];
        }
        slots.output(k).touching = 0.0;
        false
    }

    /// The distance test: writes the touching pairs of `ks` into `touching` (at least as
    /// long as `ks`); resets the others' springs and marks them not touching. Returns the
    /// number of touching pairs.
    #[inline(always)]
    fn sift(
        &self,
        ks: impl Iterator<Item = usize>,
        touching: &mut [u32],
        slots: &mut impl PairSlots,
    ) -> usize {
        let mut count = 0usize;
        for k in ks {
            if self.sift_one(k, self.pair(k), slots) {
                touching[count] = k as u32;
                count += 1;
            }
        }
        count
    }

    /// The law for the touching pairs `touching`, one at a time: writes each one's output
    /// (and spring) and notes its overlap in `worst`, in pair order. What a build without
    /// AVX runs. Its law is bitwise the four-lane one (`contact::four_lanes`;
    /// `the_one_pair_path_gives_the_four_lane_bits`), and smoke gives the same bytes with
    /// either build (docs/measurements.md §21).
    #[inline(always)]
    #[cfg_attr(all(target_arch = "x86_64", target_feature = "avx"), allow(dead_code))]
    fn evaluate_one_by_one(
        &self,
        touching: &[u32],
        slots: &mut impl PairSlots,
        worst: &mut Option<(f64, usize)>,
    ) {
        let law = self.law;
        let mut dummy = [0.0; 3];
        for &k in touching {
            let k = k as usize;
            let p = self.pair(k);
            let (a, b) = (self.sphere(p.i), self.sphere(p.j));
            let spring = if law.frictional {
                slots.spring(k)
            } else {
                &mut dummy
            };
            if let Some((o, ratio)) = eval_pair(&law.law, law.dt, law.frictional, p, a, b, spring) {
                *slots.output(k) = o;
                note_overlap(worst, ratio, k, law.limit);
            }
        }
    }

    /// As [`Self::evaluate_one_by_one`], four pairs at a time in AVX registers (the same
    /// bits: `lanes` module docs).
    #[cfg(all(target_arch = "x86_64", target_feature = "avx"))]
    #[inline(always)]
    fn evaluate_by_four(
        &self,
        touching: &[u32],
        slots: &mut impl PairSlots,
        worst: &mut Option<(f64, usize)>,
    ) {
        use crate::contact::{pair_forces, PairLanes};
        use crate::lanes::{F64x4, Lane};
        let law = self.law;
        for chunk in touching.chunks(4) {
            // A short last chunk repeats its last pair in the spare lanes, whose results are
            // dropped.
            let idx: [usize; 4] = [0, 1, 2, 3].map(|l| chunk[l.min(chunk.len() - 1)] as usize);
            let p = idx.map(|k| self.pair(k));
            let a = p.map(|p| self.sphere(p.i));
            let b = p.map(|p| self.sphere(p.j));
            let branch = [0, 1, 2, 3].map(|l| branch_vector(p[l], a[l], b[l]));
            let lanes = PairLanes {
                branch: F64x4::gather3(|c, l| branch[l][c]),
                r_i: F64x4::gather(|l| a[l].radius),
                r_j: F64x4::gather(|l| b[l].radius),
                v_rel: F64x4::gather3(|c, l| a[l].vel[c] - b[l].vel[c]),
                omega_i: F64x4::gather3(|c, l| a[l].omega[c]),
                omega_j: F64x4::gather3(|c, l| b[l].omega[c]),
                k_n: F64x4::gather(|l| p[l].k_n),
                eta_n: F64x4::gather(|l| p[l].eta_n),
            };
            let mut springs = if law.frictional {
                let xi = idx.map(|k| *slots.spring(k));
                F64x4::gather3(|c, l| xi[l][c])
            } else {
                [F64x4::splat(0.0); 3]
            };
            let f = pair_forces(&law.law, &lanes, &mut springs, law.dt, law.frictional);
            let force = f.force_on_i.map(F64x4::to_array);
            let torque = f.torque_per_radius.map(F64x4::to_array);
            let spring = springs.map(F64x4::to_array);
            let delta = f.delta.to_array();
            for (l, &k) in idx.iter().enumerate().take(chunk.len()) {
                *slots.output(k) = PairOutput {
                    force_on_i_n: [force[0][l], force[1][l], force[2][l]],
                    torque_per_radius_n: [torque[0][l], torque[1][l], torque[2][l]],
                    touching: 1.0,
                };
                if law.frictional {
                    *slots.spring(k) = [spring[0][l], spring[1][l], spring[2][l]];
                }
                let ratio = overlap_ratio(delta[l], a[l], b[l]);
                note_overlap(worst, ratio, k, law.limit);
            }
        }
    }
}

/// Adds the evaluated pairs `touching` (indices into `pairs`; pair k's output is
/// `out[k - out_base]`) onto their spheres (`ft[s - ft_base]`), in the order given: both
/// sides, or with [`OWN_SIDES`] the j side only when j is among the spheres of `ft` (else it
/// belongs to a later domain). Pair order gives
/// each sphere's sum the order one sweep in pair order would.
#[inline(always)]
fn add_touching<const SIDES: u8>(
    pairs: &[Pair],
    touching: &[u32],
    (out, out_base): (&[PairOutput], usize),
    ft: &mut [[f64; 6]],
    ft_base: usize,
) {
    for &k in touching {
        let k = k as usize;
        let p = &pairs[k];
        let o = &out[k - out_base];
        let (i, j) = (p.i as usize - ft_base, p.j as usize - ft_base);
        add_i_side(&mut ft[i], o);
        if SIDES == OWN_SIDES {
            if let Some(f) = ft.get_mut(j) {
                add_j_side(f, o);
            }
        } else {
            add_j_side(&mut ft[j], o);
        }
    }
}

/// [`Batch::evaluate_by_four`] in a build for CPUs with AVX (the default: `.cargo/config.toml`),
/// else [`Batch::evaluate_one_by_one`]; the same bits either way. Kept out of line so that
/// its loop is compiled on its own (inlined into the pass, the one-pair loop ran 8–25 %
/// slower, `granrheo bench engine --threads 1`).
#[inline(never)]
fn evaluate<const G: bool>(
    batch: &Batch<'_, G>,
    touching: &[u32],
    slots: &mut impl PairSlots,
    worst: &mut Option<(f64, usize)>,
) {
    #[cfg(all(target_arch = "x86_64", target_feature = "avx"))]
    batch.evaluate_by_four(touching, slots, worst);
    #[cfg(not(all(target_arch = "x86_64", target_feature = "avx")))]
    batch.evaluate_one_by_one(touching, slots, worst);
}

/// δ / min(d_i, d_j), what the guard limits.
#[inline(always)]
fn overlap_ratio(delta: f64, a: &Kin, b: &Kin) -> f64 {
    delta / (2.0 * a.radius.min(b.radius))
}

/// r_i − r_j of pair `p` (minimum image), m.
#[inline(always)]
fn branch_vector(p: &Pair, a: &Kin, b: &Kin) -> Vec3 {
    [
        a.pos[0] - b.pos[0] + p.shift_x,
        a.pos[1] - b.pos[1] + p.shift_y,
        a.pos[2] - b.pos[2],
    ]
}

/// Whether pair `p` overlaps (also when its distance is NaN, so that the guard sees it).
#[inline(always)]
fn touches(p: &Pair, a: &Kin, b: &Kin) -> bool {
    let reach = a.radius + b.radius;
    !(norm2(branch_vector(p, a, b)) >= reach * reach)
}

/// Keeps pair k as the worst overlap when its ratio is above `limit` (or NaN) and it
/// outranks the worst so far.
#[inline(always)]
fn note_overlap(worst: &mut Option<(f64, usize)>, ratio: f64, k: usize, limit: f64) {
    // `outranks`, which also merges the domains' reports: NaN first, then the larger ratio,
    // then the lower index (a pass in pair order meets the lower index first), so that one
    // thread and several report the same pair, NaN included.
    if !(ratio <= limit) && worst.is_none_or(|w| outranks((ratio, k), w)) {
        *worst = Some((ratio, k));
    }
}

#[inline(always)]
fn add_i_side(f: &mut [f64; 6], o: &PairOutput) {
    f[0] += o.force_on_i_n[0];
    f[1] += o.force_on_i_n[1];
    f[2] += o.force_on_i_n[2];
    f[3] += o.torque_per_radius_n[0];
    f[4] += o.torque_per_radius_n[1];
    f[5] += o.torque_per_radius_n[2];
}

#[inline(always)]
fn add_j_side(f: &mut [f64; 6], o: &PairOutput) {
    f[0] -= o.force_on_i_n[0];
    f[1] -= o.force_on_i_n[1];
    f[2] -= o.force_on_i_n[2];
    f[3] += o.torque_per_radius_n[0];
    f[4] += o.torque_per_radius_n[1];
    f[5] += o.torque_per_radius_n[2];
}

/// The force of pair `p` from the kinematics `a` of sphere i and `b` of sphere j, or `None`
/// (spring reset) when it does not touch: (its output, δ / min(d_i, d_j)).
#[inline(always)]
fn eval_pair(
    law: &ContactLaw,
    dt: f64,
    frictional: bool,
    p: &Pair,
    a: &Kin,
    b: &Kin,
    spring: &mut Vec3,
) -> Option<(PairOutput, f64)> {
    if !touches(p, a, b) {
        *spring = [0.0; 3];
        return None;
    }
    let kinm = PairKinematics {
        branch: branch_vector(p, a, b),
        r_i: a.radius,
        r_j: b.radius,
        v_rel: [
            a.vel[0] - b.vel[0],
            a.vel[1] - b.vel[1],
            a.vel[2] - b.vel[2],
        ],
        omega_i: a.omega,
        omega_j: b.omega,
    };
    let pf = pair_force(law, p.k_n, p.eta_n, &kinm, spring, dt, frictional);
    let o = PairOutput {
        force_on_i_n: pf.force_on_i,
        torque_per_radius_n: pf.torque_per_radius,
        touching: 1.0,
    };
    Some((o, overlap_ratio(pf.delta, a, b)))
}

/// Everything the domain jobs of one pass share.
struct Shared<'a> {
    law: PassLaw,
    epoch: u64,
    pairs: &'a [Pair],
    /// The domains, read-only during the pass (their flags are atomic).
    plan: &'a Domains,
    ghost_kin: Disjoint<'a, Kin>,
    ghost_ft: Disjoint<'a, [f64; 6]>,
    kin: Disjoint<'a, Kin>,
    ft: Disjoint<'a, [f64; 6]>,
    xi: Disjoint<'a, Vec3>,
    out: Disjoint<'a, PairOutput>,
    touching: Disjoint<'a, u32>,
    cross_copy: Disjoint<'a, PairOutput>,
    reports: Disjoint<'a, DomainReport>,
    motion: &'a Motion<'a>,
    /// The walls when the jobs step them (see [`Motion::walls`]).
    walls: Option<(WallMotion<'a>, WallState)>,
    /// Set when a domain's job unwinds (a panic, which the pool catches and re-raises once
    /// every job is done): a later domain waiting for its `evaluated` then unwinds too
    /// instead of spinning for ever.
    abandoned: AtomicBool,
}

/// Marks the pass abandoned when the job holding it unwinds.
struct AbandonOnUnwind<'a>(&'a AtomicBool);

impl Drop for AbandonOnUnwind<'_> {
    fn drop(&mut self) {
        if std::thread::panicking() {
            self.0.store(true, Ordering::Release);
        }
    }
}

// SAFETY: the `Disjoint` views are only accessed as the module docs lay out (each element
// written by one domain's job only; a sphere read by an earlier domain only before its own
// domain has seen that domain's `evaluated`; a pre-sum, and a cross pair's copy in
// `cross_copy`, read by the domain of its sphere j only after that); the rest is shared
// read-only or atomic.
unsafe impl Sync for Shared<'_> {}

impl Shared<'_> {
    /// Runs domain m unless some thread has already claimed it in this pass.
    fn try_run(&self, m: usize) {
        // The plain load first: a domain waiting in step 2 calls this in its spin loop, and
        // must not keep writing the claim word.
        let claim = &self.plan.claim[m].0;
        if claim.load(Ordering::Relaxed) != self.epoch
            && claim.swap(self.epoch, Ordering::AcqRel) != self.epoch
        {
            self.run(m);
        }
    }

    fn run(&self, m: usize) {
        let _abandon = AbandonOnUnwind(&self.abandoned);
        #[cfg(test)]
        if self.law.dt == tests::PANIC_IN_FIRST_DOMAIN_DT && m == 0 {
            panic!("test: the first domain's job panics before it publishes");
        }
        let started = Instant::now();
        let mut waited = Duration::ZERO;
        let law = self.law;
        let (s0, s1) = (self.plan.sphere_bounds[m], self.plan.sphere_bounds[m + 1]);
        let (p0, p1) = (self.plan.pair_bounds[m], self.plan.pair_bounds[m + 1]);
        // SAFETY: pairs p0..p1 are this domain's, and only this job writes their entries (no
        // job reads another's pair outputs: those a later domain adds one by one it reads from
        // copies); each borrow ends before the next is made.
        let own_slots = || unsafe {
            OwnSlices {
                xi: if law.frictional {
                    self.xi.range(p0, p1)
                } else {
                    self.xi.range(0, 0)
                },
                out: self.out.range(p0, p1),
                base: p0,
            }
        };
        let mut worst: Option<(f64, usize)> = None;
        // 1. The cross pairs, from copies of the other domains' spheres they read.
        let cross = self.plan.cross_pairs.of(m);
        let cross_index = self.plan.cross_index.of(m);
        if !cross.is_empty() {
            let (g0, g1) = self.plan.ghosts.span(m);
            // SAFETY: each domain's ghosts are its own range of the copies.
            let ghost = unsafe { self.ghost_kin.range(g0, g1) };
            for (g, &x) in ghost.iter_mut().zip(self.plan.ghosts.of(m)) {
                // SAFETY: a later domain's sphere, written only after it has seen
                // `evaluated[m]`.
                *g = unsafe { *self.kin.get_ref(x as usize) };
            }
            let batch = Batch::<true> {
                law: &law,
                pairs: cross,
                // SAFETY: this domain's spheres are written only in its step 4, after this
                // borrow's last use.
                kin: unsafe { self.kin.range_ref(s0, s1) },
                base: s0,
                ghost,
            };
            let mut slots = CrossSlots {
                own: own_slots(),
                index: cross_index,
            };
            // SAFETY: each domain's ghosts are its own range of the pre-sums, read by later
            // domains only after they have seen `evaluated[m]`.
            let sums = unsafe { self.ghost_ft.range(g0, g1) };
            sums.fill([0.0; 6]);
            let presum = &self.plan.presum[g0..g1];
            let mut listed = [0u32; BLOCK];
            let mut cross_worst = None;
            // Block by block, so that the pre-sums read outputs still in the L1 cache.
            for lo in (0..cross.len()).step_by(BLOCK) {
                let block = lo..(lo + BLOCK).min(cross.len());
                let n = batch.evaluate_run(block, &mut listed, &mut slots, &mut cross_worst);
                for &c in &listed[..n] {
                    let c = c as usize;
                    let slot = cross[c].j as usize - s1;
                    if presum[slot] {
                        add_j_side(&mut sums[slot], slots.output(c));
                    }
                }
            }
            for (c, &slot) in self.plan.copy_slot.of(m).iter().enumerate() {
                if slot != u32::MAX {
                    // SAFETY: each copy is written by the domain of its pair's i only, and
                    // read by the domain of its j only after it has seen `evaluated[m]`.
                    *unsafe { self.cross_copy.get(slot as usize) } = *slots.output(c);
                }
            }
            worst = cross_worst.map(|(ratio, c)| (ratio, cross_index[c] as usize));
        }
        self.plan.evaluated[m]
            .0
            .store(self.epoch, Ordering::Release);
        // SAFETY: this domain's forces are touched by this job only.
        let ft = unsafe { self.ft.range(s0, s1) };
        for f in ft.iter_mut() {
            *f = [0.0; 6];
        }
        // 2. Every other pair, in pair order, added block by block once the cross pairs ending
        // here are in; a cross pair, evaluated in step 1, is only added (its i side). These
        // pairs read only this domain's spheres.
        let batch = Batch::<false> {
            law: &law,
            pairs: self.pairs,
            // SAFETY: this domain's spheres are written only in its step 4, after this
            // borrow's last use.
            kin: unsafe { self.kin.range_ref(s0, s1) },
            base: s0,
            ghost: &[],
        };
        // SAFETY: each domain's touching list is its own range of the scratch.
        let list = unsafe { self.touching.range(p0, p1) };
        let mut slots = own_slots();
        let (mut listed, mut added) = (0usize, 0usize);
        let mut cross_added = false;
        for lo in (p0..p1).step_by(BLOCK) {
            let block = lo..(lo + BLOCK).min(p1);
            let rest = &mut list[listed..];
            listed += if cross.is_empty() {
                batch.evaluate_run(block, rest, &mut slots, &mut worst)
            } else {
                batch.evaluate_own(block, s1, rest, &mut slots, &mut worst)
            };
            if !cross_added && self.earlier_published(m) {
                self.add_cross_in(m, ft, s0);
                cross_added = true;
            }
            if cross_added {
                let ready = &list[added..listed];
                add_touching::<OWN_SIDES>(self.pairs, ready, (slots.out, p0), ft, s0);
                added = listed;
            }
        }
        // 3. Every earlier domain is past its step 1: the rest of the additions.
        // (A nested run of an unclaimed domain counts as waiting here, and as its own busy
        // time.)
        if !self.earlier_published(m) {
            let wait_start = Instant::now();
            self.wait_for_earlier(m);
            waited = wait_start.elapsed();
        }
        if !cross_added {
            self.add_cross_in(m, ft, s0);
        }
        add_touching::<OWN_SIDES>(self.pairs, &list[added..listed], (slots.out, p0), ft, s0);
        // 4. Integrate. SAFETY: no other domain reads these spheres any more (step 3).
        let kin = unsafe { self.kin.range(s0, s1) };
        let (first_non_finite, mut max_disp2) = self.motion.second_half(s0, ft, kin);
        let mut walls = None;
        if let Some((w, state)) = self.walls {
            let fuse = self.motion.fuse_next;
            if m == 0 && fuse {
                max_disp2 = max_disp2.max(w.start_bottom(kin, s0));
            }
            if m + 1 == self.plan.sphere_bounds.len() - 1 {
                let mut st = state;
                walls = Some(w.finish_top(&mut st, kin, ft, s0).map(|()| {
                    if fuse {
                        max_disp2 = max_disp2.max(w.start_top(&mut st, kin, s0));
                    }
                    st
                }));
            }
        }
        let busy = started.elapsed().saturating_sub(waited);
        self.plan.busy_ns[m]
            .0
            .fetch_add(busy.as_nanos() as u64, Ordering::Relaxed);
        // SAFETY: domain m's report is written by this job only.
        *unsafe { self.reports.get(m) } = DomainReport {
            worst_overlap: worst,
            first_non_finite,
            max_disp2,
            walls,
        };
    }

    /// Waits until every domain before m has published its step 1, running any that no
    /// thread has claimed.
    fn wait_for_earlier(&self, m: usize) {
        for earlier in 0..m {
            let mut spins = 0u32;
            while self.plan.evaluated[earlier].0.load(Ordering::Acquire) != self.epoch {
                if self.abandoned.load(Ordering::Acquire) {
                    panic!("an earlier domain of the force pass unwound before it published");
                }
                self.try_run(earlier);
                spins = spins.saturating_add(1);
                if spins < SPINS_BEFORE_YIELD {
                    std::hint::spin_loop();
                } else {
                    // The thread that claimed it is not running (more threads than cores).
                    std::thread::yield_now();
                }
            }
        }
    }

    /// Whether every domain before m has published its step 1 in this pass.
    fn earlier_published(&self, m: usize) -> bool {
        self.plan.evaluated[..m]
            .iter()
            .all(|e| e.0.load(Ordering::Acquire) == self.epoch)
    }

    /// Adds the j side of the touching cross pairs ending in domain m (spheres from `s0`),
    /// in pair order: first of all the additions to them. A sphere's sum starts as a copy of
    /// its pre-sum (the same operations from the same zero, made by the first domain whose
    /// pairs end in it); the cross pairs of later domains follow one by one.
    fn add_cross_in(&self, m: usize, ft: &mut [[f64; 6]], s0: usize) {
        for &(x, g) in self.plan.presum_in.of(m) {
            // SAFETY: written in step 1 of an earlier domain, whose `evaluated` this job has
            // seen; only read from then on.
            ft[x as usize - s0] = *unsafe { self.ghost_ft.get_ref(g as usize) };
        }
        for &(x, slot) in self.plan.cross_in.of(m) {
            // SAFETY: written in step 1 of the domain of its pair's i, whose `evaluated` this
            // job has seen; only read from then on.
            let o = unsafe { self.cross_copy.get_ref(slot as usize) };
            if o.is_touching() {
                add_j_side(&mut ft[x as usize - s0], o);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::parallel::tests::with_pool;

    /// A pass with this dt panics in its first domain's job (`Shared::run`).
    pub(super) const PANIC_IN_FIRST_DOMAIN_DT: f64 = 1.2345e-9;

    fn domains_with(share: Vec<f64>, split_cost: Vec<f64>, busy_ns: &[u64]) -> Domains {
        Domains {
            share,
            split_cost,
            busy_ns: busy_ns.iter().map(|&b| Flag(AtomicU64::new(b))).collect(),
            ..Domains::default()
        }
    }

    #[test]
    fn shares_move_halfway_towards_equal_busy_times() {
        // Equal shares and costs, but domain 1 took three times as long: its speed is a third,
        // so the equal-time shares are 0.75 / 0.25, and halfway there is 0.625 / 0.375.
        let mut l = domains_with(vec![0.5, 0.5], vec![100.0, 100.0], &[1_000, 3_000]);
        l.adapt_shares(2);
        assert!((l.share[0] - 0.625).abs() < 1e-12, "{:?}", l.share);
        assert!((l.share[1] - 0.375).abs() < 1e-12, "{:?}", l.share);
        // The busy times are consumed.
        assert!(l.busy_ns.iter().all(|b| b.0.load(Ordering::Relaxed) == 0));
        // Balanced domains keep their shares.
        let mut l = domains_with(vec![0.3, 0.7], vec![30.0, 70.0], &[500, 500]);
        l.adapt_shares(2);
        assert!((l.share[0] - 0.3).abs() < 1e-12 && (l.share[1] - 0.7).abs() < 1e-12);
    }

    #[test]
    fn shares_stay_put_without_measurements_and_start_equal() {
        // No busy time (no pass since the last build) or an empty domain: unchanged.
        let mut l = domains_with(vec![0.4, 0.6], vec![40.0, 60.0], &[0, 700]);
        l.adapt_shares(2);
        assert_eq!(l.share, vec![0.4, 0.6]);
        let mut l = domains_with(vec![0.4, 0.6], vec![0.0, 60.0], &[300, 700]);
        l.adapt_shares(2);
        assert_eq!(l.share, vec![0.4, 0.6]);
        // A first build (or another domain count): equal shares.
        let mut l = Domains::default();
        l.adapt_shares(3);
        assert_eq!(l.share, vec![1.0 / 3.0; 3]);
        assert_eq!(l.busy_ns.len(), 3);
    }

    #[test]
    fn a_far_slower_domain_keeps_a_floor_and_the_shares_sum_to_one() {
        let mut l = domains_with(vec![0.5, 0.5], vec![100.0, 100.0], &[1, 1_000_000_000]);
        for _ in 0..20 {
            l.busy_ns[0].0.store(1, Ordering::Relaxed);
            l.busy_ns[1].0.store(1_000_000_000, Ordering::Relaxed);
            l.adapt_shares(2);
        }
        // The floor 0.1 / d before the normalisation: at least 0.05 / 1.05 after it.
        assert!(l.share[1] >= 0.05 / 1.05 - 1e-12, "{:?}", l.share);
        assert!(l.share[1] < 0.06, "{:?}", l.share);
        assert!((l.share.iter().sum::<f64>() - 1.0).abs() < 1e-12);
    }

    /// `n` spheres in a cluster in which every sphere touches every other, and all their pairs.
    fn cluster(n: usize) -> (Vec<Kin>, Vec<Pair>) {
        use crate::rng::CaseRng;
        let mut rng = CaseRng::new(7);
        let mut u = |lo: f64, hi: f64| rng.uniform_in(lo, hi);
        let kin: Vec<Kin> = (0..n)
            .map(|_| Kin {
                pos: [u(0.0, 4e-4), u(0.0, 4e-4), u(0.0, 4e-4)],
                vel: [u(-0.1, 0.1), u(-0.1, 0.1), u(-0.1, 0.1)],
                omega: [u(-50.0, 50.0), u(-50.0, 50.0), u(-50.0, 50.0)],
                radius: u(0.9e-3, 1.1e-3),
            })
            .collect();
        let pairs: Vec<Pair> = (0..n as u32)
            .flat_map(|i| (i + 1..n as u32).map(move |j| (i, j)))
            .map(|(i, j)| Pair {
                i,
                j,
                shift_x: 0.0,
                shift_y: 0.0,
                k_n: 1.0e6,
                eta_n: 2.0,
            })
            .collect();
        (kin, pairs)
    }

    fn cluster_law(dt: f64) -> PassLaw {
        PassLaw {
            law: ContactLaw {
                e_eff_pa: 3.0e7,
                g_eff_pa: 1.2e7,
                alpha: 0.6,
                mu_p: 0.4,
                clamped: true,
                kt_over_kn: 2.4,
                etat_over_etan: 2.4f64.sqrt(),
            },
            dt,
            frictional: true,
            // Every pair overlaps deeply: no guard here.
            limit: f64::INFINITY,
        }
    }

    /// Runs `passes` force passes over the cluster in `d` domains on `pool` (no sphere moves):
    /// the layout, forces, springs and outputs.
    fn cluster_passes(
        (kin, pairs): &(Vec<Kin>, Vec<Pair>),
        d: usize,
        passes: usize,
        law: PassLaw,
        pool: &Pool,
    ) -> ClusterRun {
        let n = kin.len();
        let (mobile, inv) = (vec![false; n], vec![0.0; n]);
        let pos_at_build: Vec<Vec3> = kin.iter().map(|k| k.pos).collect();
        let motion = Motion {
            mobile: &mobile,
            inv_mass: &inv,
            inv_inertia: &inv,
            pos_at_build: &pos_at_build,
            dt: law.dt,
            fuse_next: false,
            walls: None,
        };
        let mut layout = Layout::default();
        layout.build(pairs, n, d);
        let (mut kin, mut ft) = (kin.clone(), vec![[0.0; 6]; n]);
        let mut xi: Vec<Vec3> = (0..pairs.len())
            .map(|k| [1e-7 * k as f64, -2e-7, 3e-7])
            .collect();
        // Stale outputs, as an earlier step leaves them: a pair that does not touch keeps its
        // force, so adding it by mistake would show.
        let mut out: Vec<PairOutput> = (0..pairs.len())
            .map(|k| PairOutput {
                force_on_i_n: [1.0 + k as f64, -2.0, 3.0],
                torque_per_radius_n: [0.5, 0.25, -1.0],
                touching: 1.0,
            })
            .collect();
        let mut worst = None;
        for _ in 0..passes {
            let state = PassState {
                pairs,
                kin: &mut kin,
                ft: &mut ft,
                xi: &mut xi,
                out: &mut out,
            };
            // The last pass's worst overlap, merged over the domains as the caller merges it.
            worst = worst_overlap(&force_pass(&mut layout, pool, law, state, &motion));
        }
        (layout, ft, xi, out, worst)
    }

    /// What [`cluster_passes`] returns: the layout, forces, springs, outputs and the last
    /// pass's worst overlap.
    type ClusterRun = (
        Layout,
        Vec<[f64; 6]>,
        Vec<Vec3>,
        Vec<PairOutput>,
        Option<(f64, usize)>,
    );

    /// With three domains the last domain's spheres have cross pairs from both earlier ones:
    /// their sums start from the first domain's pre-sums and go on with the second domain's
    /// pairs one by one. The forces, springs and outputs are the one-domain pass's, bit for
    /// bit.
    #[test]
    fn pre_sums_and_later_cross_pairs_give_the_one_domain_bits() {
        let c = cluster(12);
        let law = cluster_law(1e-6);
        let pool = Pool::new(1);
        let (_, ft1, xi1, out1, _) = cluster_passes(&c, 1, 2, law, &pool);
        let (l3, ft3, xi3, out3, _) = cluster_passes(&c, 3, 2, law, &pool);
        // The case this test is for: a sphere of the last domain with cross pairs from both.
        assert_eq!(l3.domains(), 3);
        assert!(!l3.domains.cross_in.of(2).is_empty());
        assert!(!l3.domains.presum_in.of(2).is_empty());
        let bits = |v: &[[f64; 6]]| v.iter().flatten().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&ft1), bits(&ft3));
        assert!(ft1.iter().flatten().all(|&f| f != 0.0));
        let xb = |v: &[Vec3]| v.iter().flatten().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(xb(&xi1), xb(&xi3));
        assert_eq!(out1, out3);
    }

    /// A larger cluster (domains of several blocks), with spheres moved away so that some
    /// cross pairs do not touch, and one pair, a cross pair, overlapping more than any other:
    /// in 2 and 3 domains, on one thread and on two, the forces, springs, outputs and the
    /// reported worst overlap are the one-domain pass's.
    #[test]
    fn non_touching_cross_pairs_and_the_worst_overlap_give_the_one_domain_bits() {
        let (mut kin, pairs) = cluster(48);
        for (s, axis) in [(4, 1), (11, 0), (29, 2), (45, 1)] {
            kin[s].pos[axis] += 1e-2;
        }
        // δ / min(d) ≈ 2.0 / 1.8 for pair (3, 40); no other pair reaches 1.0.
        kin[3].radius = 0.9e-3;
        kin[40].radius = 1.1e-3;
        kin[40].pos = [kin[3].pos[0] + 1e-7, kin[3].pos[1], kin[3].pos[2]];
        let worst_pair = pairs.iter().position(|p| (p.i, p.j) == (3, 40));
        let c = (kin, pairs);
        let law = PassLaw {
            limit: 0.5,
            ..cluster_law(1e-6)
        };
        let (_, ft1, xi1, out1, worst1) = cluster_passes(&c, 1, 3, law, &Pool::new(1));
        assert_eq!(worst1.map(|w| w.1), worst_pair);
        assert!(c.1.len() > 2 * BLOCK);
        let bits = |v: &[[f64; 6]]| v.iter().flatten().map(|x| x.to_bits()).collect::<Vec<_>>();
        let xb = |v: &[Vec3]| v.iter().flatten().map(|x| x.to_bits()).collect::<Vec<_>>();
        for d in [2, 3] {
            for run in [
                cluster_passes(&c, d, 3, law, &Pool::new(1)),
                with_pool(2, |pool| cluster_passes(&c, d, 3, law, pool)),
            ] {
                let (layout, ft, xi, out, worst) = run;
                assert_eq!(layout.domains(), d);
                let cross = &layout.domains.cross_index.items;
                assert!(cross.iter().any(|&k| !out1[k as usize].is_touching()));
                assert!(cross.iter().any(|&k| Some(k as usize) == worst_pair));
                assert_eq!(bits(&ft1), bits(&ft), "{d} domains");
                assert_eq!(xb(&xi1), xb(&xi), "{d} domains");
                assert_eq!(out1, out, "{d} domains");
                assert_eq!(
                    worst1.map(|(r, k)| (r.to_bits(), k)),
                    worst.map(|(r, k)| (r.to_bits(), k))
                );
            }
        }
    }

    /// The one-pair path (what a build without AVX runs) gives the four-lane path's outputs,
    /// springs and worst overlap bit for bit, frictional or not, on a touching list whose
    /// length is not a multiple of four (a short last chunk).
    #[cfg(all(target_arch = "x86_64", target_feature = "avx"))]
    #[test]
    fn the_one_pair_path_gives_the_four_lane_bits() {
        let (kin, pairs) = cluster(23);
        for frictional in [true, false] {
            let law = PassLaw {
                frictional,
                limit: 0.0,
                ..cluster_law(1e-6)
            };
            let batch = Batch::<false> {
                law: &law,
                pairs: &pairs,
                kin: &kin,
                base: 0,
                ghost: &[],
            };
            let fresh = || {
                let xi: Vec<Vec3> = (0..pairs.len())
                    .map(|k| [1e-7 * k as f64, -2e-7, 3e-7 * (k % 5) as f64])
                    .collect();
                (xi, vec![PairOutput::default(); pairs.len()])
            };
            let touching: Vec<u32> = (0..pairs.len() as u32).filter(|k| k % 7 != 3).collect();
            assert_ne!(touching.len() % 4, 0);
            let run = |by_four: bool| {
                let (mut xi, mut out) = fresh();
                let mut slots = Slices {
                    xi: &mut xi,
                    out: &mut out,
                };
                let mut worst = None;
                if by_four {
                    batch.evaluate_by_four(&touching, &mut slots, &mut worst);
                } else {
                    batch.evaluate_one_by_one(&touching, &mut slots, &mut worst);
                }
                (xi, out, worst)
            };
            let (xi1, out1, worst1) = run(false);
            let (xi4, out4, worst4) = run(true);
            let xb = |v: &[Vec3]| v.iter().flatten().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(xb(&xi1), xb(&xi4), "frictional {frictional}");
            let ob = |v: &[PairOutput]| {
                v.iter()
                    .flat_map(|o| {
                        o.force_on_i_n
                            .iter()
                            .chain(&o.torque_per_radius_n)
                            .chain([&o.touching])
                            .map(|x| x.to_bits())
                            .collect::<Vec<_>>()
                    })
                    .collect::<Vec<_>>()
            };
            assert_eq!(ob(&out1), ob(&out4), "frictional {frictional}");
            // Every listed pair was evaluated (the cluster overlaps everywhere) and only those.
            for (k, o) in out1.iter().enumerate() {
                assert_eq!(o.is_touching(), k % 7 != 3, "pair {k}");
                assert_eq!(o.force_on_i_n == [0.0; 3], k % 7 == 3, "pair {k}");
            }
            assert!(worst1.is_some());
            assert_eq!(
                worst1.map(|(r, k)| (r.to_bits(), k)),
                worst4.map(|(r, k)| (r.to_bits(), k))
            );
        }
    }

    /// A domain whose job panics before it publishes must not leave the later domain
    /// spinning: the pass unwinds on both threads, and the pool re-raises the panic.
    #[test]
    fn a_panic_before_publishing_unwinds_the_pass_instead_of_hanging() {
        let (done_tx, done_rx) = std::sync::mpsc::channel();
        std::thread::spawn(move || {
            let c = cluster(12);
            let result = with_pool(2, |pool| {
                std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                    cluster_passes(&c, 2, 1, cluster_law(PANIC_IN_FIRST_DOMAIN_DT), pool);
                }))
            });
            let message = result
                .err()
                .and_then(|e| e.downcast_ref::<&str>().map(|m| m.to_string()));
            done_tx.send(message).unwrap();
        });
        let message = done_rx
            .recv_timeout(std::time::Duration::from_secs(60))
            .expect("the pass hung after a domain panicked");
        assert_eq!(message.as_deref(), Some("a parallel chunk panicked"));
    }
}
