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
//! 1. evaluate the cross pairs ending in m (the spring and output of each such pair are
//!    written only here), then publish them (`ready[m]`);
//! 2. add their j side to its spheres (reading the outputs, now shared with step 5 of the
//!    domain of their i);
//! 3. evaluate and add its own non-cross pairs in pair order;
//! 4. wait until every later domain has published (running any that no thread has claimed
//!    yet, so one thread alone, or a thread whose partner is late, never deadlocks);
//! 5. add the i side of its own cross pairs in pair order;
//! 6. integrate its spheres.
//!
//! Step 1 of domain m reads spheres of earlier domains; those are integrated (step 6) only
//! after their domain has seen `ready[m]`, so no sphere is written while another thread reads
//! it. The cross pairs' springs and outputs live, during the pass, in arrays of their own
//! (gathered before it, scattered back after it), so that each domain's own pairs are a plain
//! slice of the per-pair arrays that no other domain touches.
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

use std::sync::atomic::{AtomicU64, Ordering};

use crate::checkpoint::PairOutput;
use crate::contact::{pair_force, ContactLaw, PairKinematics};
use crate::integrator;
use crate::neighbor::Pair;
use crate::parallel::{Disjoint, Pool};
use crate::vec3::{is_finite, norm2, Vec3};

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

/// Pairs per block of the force pass ([`Batch::add_pairs`]): its touching list (1 KiB) and
/// outputs (≤ 14 KiB) stay in the L1 cache between the law and the additions.
const BLOCK: usize = 256;

/// Spins a domain waits for a later one (which needs only a few µs for its step 1) before it
/// yields its core to the thread it waits for.
const SPINS_BEFORE_YIELD: u32 = 20_000;

/// Estimated cost of integrating a sphere, relative to one pair evaluation (from a profile of
/// `granrheo bench engine`).
const SPHERE_COST: f64 = 0.4;
/// Estimated cost of adding one side of an already evaluated cross pair.
const ADD_COST: f64 = 0.1;

/// The domains of the current Verlet list and their cross pairs (module docs).
#[derive(Debug, Default)]
pub(crate) struct Layout {
    /// Domain m: spheres `sphere_bounds[m]..[m + 1]`, pairs `pair_bounds[m]..[m + 1]`.
    pub sphere_bounds: Vec<usize>,
    pub pair_bounds: Vec<usize>,
    /// Cross pairs (pair indices, increasing); domain m's own are
    /// `cross_bounds[m]..[m + 1]` (their i in m).
    pub cross_rows: Vec<u32>,
    pub cross_bounds: Vec<usize>,
    /// Per domain, the cross pairs ending in it (indices into `cross_rows`, increasing):
    /// domain m's are `cross_in[cross_in_bounds[m]..[m + 1]]`.
    pub cross_in: Vec<u32>,
    pub cross_in_bounds: Vec<usize>,
    /// Scratch of the pass: the touching pairs among each domain's incoming cross pairs,
    /// within its range of `cross_in`.
    incoming_touching: Vec<u32>,
    /// The cross pairs' springs and outputs during a pass, by cross index (position in
    /// `cross_rows`): gathered from the per-pair arrays before it, scattered back after it,
    /// so that each domain's own range of those arrays is a plain slice no other domain
    /// touches.
    cross_xi: Vec<Vec3>,
    cross_out: Vec<PairOutput>,
    /// Cross index of each pair (`u32::MAX` for a non-cross pair).
    cross_index: Vec<u32>,
    /// Per domain, the pass that last claimed it and the pass that last published step 1.
    claim: Vec<AtomicU64>,
    ready: Vec<AtomicU64>,
    /// Number of the current multi-domain pass (never 0).
    epoch: u64,
}

impl Layout {
    /// Splits `n` spheres with the sorted pair list `pairs` into `d` domains of equal estimated
    /// cost. Which pairs are cross depends on the split, so it is made twice, the second time
    /// costing the cross pairs of the first.
    pub fn build(&mut self, pairs: &[Pair], n: usize, d: usize) {
        let d = d.clamp(1, n.max(1));
        if d == 1 {
            // One domain: no cross pairs, nothing to allocate.
            self.sphere_bounds.clear();
            self.sphere_bounds.extend([0, n]);
            self.pair_bounds.clear();
            self.pair_bounds.extend([0, pairs.len()]);
            return;
        }
        self.split(pairs, n, d, None);
        if d > 1 {
            let cross = self.cross_flags(pairs);
            self.split(pairs, n, d, Some(&cross));
        }
        let (sb, pb) = (&self.sphere_bounds, &self.pair_bounds);
        self.cross_rows.clear();
        self.cross_bounds.clear();
        self.cross_bounds.push(0);
        let mut incoming: Vec<Vec<u32>> = vec![Vec::new(); d];
        for m in 0..d {
            for (k, p) in pairs.iter().enumerate().take(pb[m + 1]).skip(pb[m]) {
                let j = p.j as usize;
                if j >= sb[m + 1] {
                    // The last domain whose start is ≤ j holds j (empty domains are skipped).
                    let dj = sb.partition_point(|&b| b <= j) - 1;
                    incoming[dj].push(self.cross_rows.len() as u32);
                    self.cross_rows.push(k as u32);
                }
            }
            self.cross_bounds.push(self.cross_rows.len());
        }
        self.cross_in.clear();
        self.cross_in_bounds.clear();
        self.cross_in_bounds.push(0);
        for list in incoming {
            self.cross_in.extend(list);
            self.cross_in_bounds.push(self.cross_in.len());
        }
        self.incoming_touching = vec![0; self.cross_in.len()];
        self.cross_xi = vec![[0.0; 3]; self.cross_rows.len()];
        self.cross_out = vec![PairOutput::default(); self.cross_rows.len()];
        self.cross_index = vec![u32::MAX; pairs.len()];
        for (c, &k) in self.cross_rows.iter().enumerate() {
            self.cross_index[k as usize] = c as u32;
        }
        self.claim = (0..d).map(|_| AtomicU64::new(0)).collect();
        self.ready = (0..d).map(|_| AtomicU64::new(0)).collect();
    }

    /// Number of domains.
    pub fn domains(&self) -> usize {
        self.sphere_bounds.len().saturating_sub(1)
    }

    /// Heap bytes held.
    pub fn heap_bytes(&self) -> usize {
        use crate::capacity_bytes as cap;
        cap(&self.sphere_bounds)
            + cap(&self.pair_bounds)
            + cap(&self.cross_rows)
            + cap(&self.cross_bounds)
            + cap(&self.cross_in)
            + cap(&self.cross_in_bounds)
            + cap(&self.incoming_touching)
            + cap(&self.cross_xi)
            + cap(&self.cross_out)
            + cap(&self.cross_index)
            + cap(&self.claim)
            + cap(&self.ready)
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

    /// Splits into `d` runs of equal estimated cost: [`SPHERE_COST`] per sphere, 1 per
    /// non-cross pair (to its i), and for a pair flagged in `cross` 1 + [`ADD_COST`] to its j
    /// (evaluated and added there) and [`ADD_COST`] to its i.
    fn split(&mut self, pairs: &[Pair], n: usize, d: usize, cross: Option<&[bool]>) {
        let mut cost = vec![SPHERE_COST; n];
        for (k, p) in pairs.iter().enumerate() {
            if cross.is_some_and(|f| f[k]) {
                cost[p.j as usize] += 1.0 + ADD_COST;
                cost[p.i as usize] += ADD_COST;
            } else {
                cost[p.i as usize] += 1.0;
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
        for m in 1..d {
            let target = total * m as f64 / d as f64;
            let sphere = cost_before.partition_point(|&c| c < target).min(n);
            let sphere = sphere.max(sb[m - 1]);
            sb.push(sphere);
            pb.push(pairs.partition_point(|p| (p.i as usize) < sphere));
        }
        sb.push(n);
        pb.push(pairs.len());
    }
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
        let batch = Batch {
            law: &law,
            pairs: state.pairs,
            kin: state.kin,
            base: 0,
        };
        let mut worst = None;
        batch.add_pairs(0..state.pairs.len(), &[], &mut slots, state.ft, &mut worst);
        let (first_non_finite, max_disp2) = motion.second_half(0, state.ft, state.kin);
        return vec![DomainReport {
            worst_overlap: worst,
            first_non_finite,
            max_disp2,
        }];
    }
    layout.epoch += 1;
    let frictional = law.frictional;
    // Gathered as they are, outputs included: a pair that does not touch keeps its last force
    // fields (only its flag is cleared), in the per-pair array as before, so checkpoints hold
    // the same bytes at any thread count, after a restore too.
    for (c, &k) in layout.cross_rows.iter().enumerate() {
        if frictional {
            layout.cross_xi[c] = state.xi[k as usize];
        }
        layout.cross_out[c] = state.out[k as usize];
    }
    let mut reports = vec![DomainReport::default(); domains];
    let shared = Shared {
        law,
        epoch: layout.epoch,
        pairs: state.pairs,
        sphere_bounds: &layout.sphere_bounds,
        pair_bounds: &layout.pair_bounds,
        cross_rows: &layout.cross_rows,
        cross_bounds: &layout.cross_bounds,
        cross_in: &layout.cross_in,
        cross_in_bounds: &layout.cross_in_bounds,
        claim: &layout.claim,
        ready: &layout.ready,
        kin: Disjoint::new(state.kin),
        ft: Disjoint::new(state.ft),
        xi: Disjoint::new(&mut *state.xi),
        out: Disjoint::new(&mut *state.out),
        cross_xi: Disjoint::new(&mut layout.cross_xi),
        cross_out: Disjoint::new(&mut layout.cross_out),
        cross_index: &layout.cross_index,
        incoming_touching: Disjoint::new(&mut layout.incoming_touching),
        reports: Disjoint::new(&mut reports),
        motion,
    };
    pool.for_each(domains, |m| shared.try_run(m));
    // `shared`'s borrows of `state` end here (its last use).
    for (c, &k) in layout.cross_rows.iter().enumerate() {
        if frictional {
            state.xi[k as usize] = layout.cross_xi[c];
        }
        state.out[k as usize] = layout.cross_out[c];
    }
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

/// A run of pairs and the kinematics of the spheres they touch (`kin[s - base]` for sphere s:
/// a domain's own spheres, or in step 1 every sphere up to the end of the domain).
struct Batch<'a> {
    law: &'a PassLaw,
    pairs: &'a [Pair],
    kin: &'a [Kin],
    base: usize,
}

impl Batch<'_> {
    /// Evaluates the pairs `ks` (pair indices, increasing) in three sweeps: the distance test
    /// (a pair that does not touch has its spring reset and its output marked), then the law
    /// for the touching ones, four at a time where the CPU can (the same bits as one at a
    /// time: `lanes`). Writes the touching pairs into `touching` (at least as long as `ks`)
    /// and returns their number; `worst` goes on from the pairs evaluated before (the worst
    /// overlap above the limit, as `note_overlap` keeps it).
    fn evaluate_pairs(
        &self,
        ks: impl Iterator<Item = usize>,
        touching: &mut [u32],
        slots: &mut impl PairSlots,
        worst: &mut Option<(f64, usize)>,
    ) -> usize {
        let count = self.sift(ks, touching, slots);
        evaluate(self, &touching[..count], slots, worst);
        count
    }

    /// Evaluates the pairs `range` except those listed in `skip` (increasing) and adds each
    /// touching one onto both its spheres (`ft[s - base]`), [`BLOCK`] pairs at a time, so
    /// that the touching list and the outputs just written are still in the L1 cache when
    /// they are added. Each sphere's sum keeps the order of one sweep in pair order.
    /// Inlined into each caller: compiled on its own it ran 1.2–1.36× slower
    /// (docs/measurements.md §23).
    #[inline(always)]
    fn add_pairs(
        &self,
        range: std::ops::Range<usize>,
        skip: &[u32],
        slots: &mut impl PairSlots,
        ft: &mut [[f64; 6]],
        worst: &mut Option<(f64, usize)>,
    ) {
        let mut touching = [0u32; BLOCK];
        let mut next_skip = 0usize;
        for lo in range.clone().step_by(BLOCK) {
            let block = lo..(lo + BLOCK).min(range.end);
            let ks = block.filter(|&k| {
                let skipped = next_skip < skip.len() && skip[next_skip] as usize == k;
                next_skip += usize::from(skipped);
                !skipped
            });
            let count = self.sift(ks, &mut touching, slots);
            evaluate(self, &touching[..count], slots, worst);
            self.add_both_sides(&touching[..count], slots, ft);
        }
    }

    /// Adds the evaluated pairs `touching` onto both their spheres (`ft[s - base]`), in the
    /// order given: pair order gives each sphere's sum the order one sweep in pair order
    /// would.
    fn add_both_sides(&self, touching: &[u32], slots: &mut impl PairSlots, ft: &mut [[f64; 6]]) {
        for &k in touching {
            let k = k as usize;
            let p = &self.pairs[k];
            let o = *slots.output(k);
            add_i_side(&mut ft[p.i as usize - self.base], &o);
            add_j_side(&mut ft[p.j as usize - self.base], &o);
        }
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
            let p = &self.pairs[k];
            let (a, b) = (
                &self.kin[p.i as usize - self.base],
                &self.kin[p.j as usize - self.base],
            );
            if touches(p, a, b) {
                touching[count] = k as u32;
                count += 1;
            } else {
                if self.law.frictional {
                    *slots.spring(k) = [0.0; 3];
                }
                slots.output(k).touching = 0.0;
            }
        }
        count
    }

    /// The law for the touching pairs `touching`, one at a time: writes each one's output
    /// (and spring) and notes its overlap in `worst`, in pair order. What a build without
    /// AVX runs. Its law is bitwise the four-lane one (`contact::four_lanes`), and smoke gives
    /// the same bytes with either build (docs/measurements.md §21).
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
            let p = &self.pairs[k];
            let (a, b) = (
                &self.kin[p.i as usize - self.base],
                &self.kin[p.j as usize - self.base],
            );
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
            let p = idx.map(|k| &self.pairs[k]);
            let a = p.map(|p| &self.kin[p.i as usize - self.base]);
            let b = p.map(|p| &self.kin[p.j as usize - self.base]);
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

/// [`Batch::evaluate_by_four`] in a build for CPUs with AVX (the default: `.cargo/config.toml`),
/// else [`Batch::evaluate_one_by_one`]; the same bits either way. Kept out of line so that
/// its loop is compiled on its own (inlined into the pass, the one-pair loop ran 8–25 %
/// slower, `granrheo bench engine --threads 1`).
#[inline(never)]
fn evaluate(
    batch: &Batch<'_>,
    touching: &[u32],
    slots: &mut impl PairSlots,
    worst: &mut Option<(f64, usize)>,
) {
    #[cfg(all(target_arch = "x86_64", target_feature = "avx"))]
    batch.evaluate_by_four(touching, slots, worst);
    #[cfg(not(all(target_arch = "x86_64", target_feature = "avx")))]
    batch.evaluate_one_by_one(touching, slots, worst);
}

/// The cross pairs' springs and outputs (by cross index), for writing by the job of the
/// domain of their j in step 1 only. Reads of a cross pair's output after step 1 (steps 2
/// and 5, two domains at once) go through `Disjoint::get_ref`, never through these.
struct CrossSlots<'s, 'a> {
    xi: &'s Disjoint<'a, Vec3>,
    out: &'s Disjoint<'a, PairOutput>,
    index: &'a [u32],
}

impl PairSlots for CrossSlots<'_, '_> {
    #[inline(always)]
    fn spring(&mut self, k: usize) -> &mut Vec3 {
        // SAFETY: only for the cross pairs ending in this job's domain (type docs).
        unsafe { self.xi.get(self.index[k] as usize) }
    }
    #[inline(always)]
    fn output(&mut self, k: usize) -> &mut PairOutput {
        // SAFETY: as for `spring`.
        unsafe { self.out.get(self.index[k] as usize) }
    }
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
    sphere_bounds: &'a [usize],
    pair_bounds: &'a [usize],
    cross_rows: &'a [u32],
    cross_bounds: &'a [usize],
    cross_in: &'a [u32],
    cross_in_bounds: &'a [usize],
    claim: &'a [AtomicU64],
    ready: &'a [AtomicU64],
    kin: Disjoint<'a, Kin>,
    ft: Disjoint<'a, [f64; 6]>,
    xi: Disjoint<'a, Vec3>,
    out: Disjoint<'a, PairOutput>,
    cross_xi: Disjoint<'a, Vec3>,
    cross_out: Disjoint<'a, PairOutput>,
    cross_index: &'a [u32],
    incoming_touching: Disjoint<'a, u32>,
    reports: Disjoint<'a, DomainReport>,
    motion: &'a Motion<'a>,
}

// SAFETY: the `Disjoint` views are only accessed as the module docs lay out (each element by
// one thread at a time, ordered by `ready`); the rest is shared read-only or atomic.
unsafe impl Sync for Shared<'_> {}

impl Shared<'_> {
    /// Runs domain m unless some thread has already claimed it in this pass.
    fn try_run(&self, m: usize) {
        // The plain load first: a domain waiting in step 4 calls this in its spin loop, and
        // must not keep writing the claim word.
        let claim = &self.claim[m];
        if claim.load(Ordering::Relaxed) != self.epoch
            && claim.swap(self.epoch, Ordering::AcqRel) != self.epoch
        {
            self.run(m);
        }
    }

    fn run(&self, m: usize) {
        let law = self.law;
        let (s0, s1) = (self.sphere_bounds[m], self.sphere_bounds[m + 1]);
        let (in0, in1) = (self.cross_in_bounds[m], self.cross_in_bounds[m + 1]);
        let incoming = &self.cross_in[in0..in1];
        let mut cross_slots = CrossSlots {
            xi: &self.cross_xi,
            out: &self.cross_out,
            index: self.cross_index,
        };
        // 1. The cross pairs ending in this domain (their i spheres were last written by
        // another core).
        let mut worst: Option<(f64, usize)> = None;
        let incoming_touching = {
            let batch = Batch {
                law: &law,
                pairs: self.pairs,
                // SAFETY: the spheres of earlier domains are not written before they have seen
                // `ready[m]`, and this domain's only in its step 6; this borrow ends before
                // `ready[m]` is published.
                kin: unsafe { self.kin.range_ref(0, s1) },
                base: 0,
            };
            // SAFETY: each domain's scratch is its own range of `cross_in`.
            let touching = unsafe { self.incoming_touching.range(in0, in1) };
            let ks = incoming
                .iter()
                .map(|&c| self.cross_rows[c as usize] as usize);
            let count = batch.evaluate_pairs(ks, touching, &mut cross_slots, &mut worst);
            &touching[..count]
        };
        self.ready[m].store(self.epoch, Ordering::Release);
        // 2. Their j side, first of all the additions to this domain's spheres.
        // SAFETY: this domain's forces are touched by this job only.
        let ft = unsafe { self.ft.range(s0, s1) };
        for f in ft.iter_mut() {
            *f = [0.0; 6];
        }
        for &k in incoming_touching {
            let k = k as usize;
            // SAFETY: written in step 1 of this job; from now on only read (here and by step 5
            // of the domain of its i).
            let o = unsafe { *self.cross_out.get_ref(self.cross_index[k] as usize) };
            add_j_side(&mut ft[self.pairs[k].j as usize - s0], &o);
        }
        // 3. Own pairs, in order, skipping the cross ones.
        let (p0, p1) = (self.pair_bounds[m], self.pair_bounds[m + 1]);
        let (c0, c1) = (self.cross_bounds[m], self.cross_bounds[m + 1]);
        let batch = Batch {
            law: &law,
            pairs: self.pairs,
            // SAFETY: this domain's spheres are only read during this pass until step 6.
            kin: unsafe { self.kin.range_ref(s0, s1) },
            base: s0,
        };
        let own_cross = &self.cross_rows[c0..c1];
        // SAFETY: pairs p0..p1 are this domain's; the other domains write only the cross
        // arrays, never these entries.
        let mut slots = unsafe {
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
        batch.add_pairs(p0..p1, own_cross, &mut slots, ft, &mut worst);
        // 4. Every later domain has evaluated its incoming cross pairs.
        for later in m + 1..self.ready.len() {
            let mut spins = 0u32;
            while self.ready[later].load(Ordering::Acquire) != self.epoch {
                self.try_run(later);
                spins += 1;
                if spins < SPINS_BEFORE_YIELD {
                    std::hint::spin_loop();
                } else {
                    // The thread that claimed it is not running (more threads than cores).
                    std::thread::yield_now();
                }
            }
        }
        // 5. The i side of this domain's cross pairs, last of the additions to their i (their
        // outputs were written by another core).
        for (c, &k) in (c0..c1).zip(own_cross) {
            // SAFETY: published by the domain of its j (step 4) and only read from then on.
            let o = unsafe { *self.cross_out.get_ref(c) };
            if o.is_touching() {
                add_i_side(&mut ft[self.pairs[k as usize].i as usize - s0], &o);
            }
        }
        // 6. Integrate. SAFETY: every later domain is past step 1, so nobody else reads these
        // spheres any more in this pass.
        let kin = unsafe { self.kin.range(s0, s1) };
        let (first_non_finite, max_disp2) = self.motion.second_half(s0, ft, kin);
        // SAFETY: domain m's report is written by this job only.
        *unsafe { self.reports.get(m) } = DomainReport {
            worst_overlap: worst,
            first_non_finite,
            max_disp2,
        };
    }
}
