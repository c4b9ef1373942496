//! Fixed-chunk data parallelism. A [`Pool`] lives for one `System::advance` call (spawned in a
//! `std::thread::scope`) so that the per-step parallel regions cost a spin-wait hand-off, not a
//! thread spawn. Work is split into contiguous chunks; member m owns the m-th contiguous run of
//! them and works through it front to back, so from step to step the same core touches the same
//! particles and pairs (their cache lines stay in its private cache). A member that runs out
//! steals from the back of the others' runs, so a member the OS has descheduled does not hold up
//! the rest. Results come back in chunk order, and every item is computed independently of who
//! computes it and of the chunking, so results never depend on the thread count or on
//! scheduling.

use std::cell::UnsafeCell;
use std::sync::atomic::{AtomicBool, AtomicU32, AtomicU64, AtomicUsize, Ordering};
use std::sync::Mutex;
use std::thread::Thread;
use std::time::{Duration, Instant};

/// How long a waiting thread spins before it parks (gives its core back); parked threads are
/// unparked by the thread that has work for them, so an oversubscribed machine does not burn
/// cores. Long enough to span the serial work between two regions of a step (walls, energy
/// checks, a neighbour rebuild): with 2 000 spins (≈ 0.1 ms) the worker parked about once per
/// step of the reference cell and `granrheo bench engine --threads 2` lost a fifth of its speed.
const SPIN_BEFORE_PARK: Duration = Duration::from_millis(2);

/// A region whose caller, after finishing its own chunks, waits for chunks claimed by other
/// members longer than it worked itself plus this margin (a member descheduled mid-chunk on an
/// oversubscribed machine) makes the caller run the next [`SOLO_REGIONS`] regions alone; the
/// chunks and so the results are the same either way. A descheduled member loses a scheduler
/// time slice (milliseconds); at 0.2 ms the rule also fired on an idle machine, whenever a
/// worker unparked late after a solo stretch, which started the next one: the worker sat
/// parked half the time and 2 threads ran 20–40 % slower (docs/measurements.md §23).
const STRAGGLER_MARGIN: Duration = Duration::from_millis(2);
/// See [`STRAGGLER_MARGIN`].
const SOLO_REGIONS: u32 = 256;

/// Fewest spheres per engine thread worth a thread, by default (`granrheo run
/// --spheres-per-thread` sets another). Measured on the 2-core build machine
/// (docs/measurements.md §10): quick's packing (≈ 850 spheres) ran 1.12× faster at 2 threads on
/// an idle machine but 1.75× slower with one core taken by another process; the 2 544-sphere
/// reference cell ran 1.5–1.85× faster idle and 0.8× as fast with that load.
pub const MIN_SPHERES_PER_THREAD: usize = 1000;

/// The engine threads a run of `spheres` spheres gets when `requested` are asked for: no more
/// than one per `spheres_per_thread` (0 counts as 1), at least one. Results never depend on it.
pub fn threads_for(requested: usize, spheres: usize, spheres_per_thread: usize) -> usize {
    requested.min(spheres / spheres_per_thread.max(1)).max(1)
}

type Job = dyn Fn(usize) + Sync + 'static;

#[derive(Clone, Copy)]
struct JobPtr(*const Job);

/// One cache line per hot atomic, so that claiming chunks does not bounce the line that holds
/// the completion count (and vice versa).
#[repr(align(128))]
struct Padded<T>(T);

/// A member's run of chunks: job epoch (bits 32..64), first unclaimed chunk (16..32, taken by
/// the owner), one past the last unclaimed chunk (0..16, taken by thieves).
fn pack(epoch: u64, front: u64, back: u64) -> u64 {
    (epoch << 32) | (front << 16) | back
}
fn run_epoch(c: u64) -> u64 {
    c >> 32
}
fn run_front(c: u64) -> u64 {
    (c >> 16) & 0xffff
}
fn run_back(c: u64) -> u64 {
    c & 0xffff
}

/// A team of `threads` (the caller is member 0) executing one job at a time. Crate-private:
/// the engine is its only user.
pub(crate) struct Pool {
    threads: usize,
    /// Epoch of the current job; workers wait for it to change.
    announce: Padded<AtomicU64>,
    /// Per member, its run of chunks of the current job (see [`pack`]).
    runs: Vec<Padded<AtomicU64>>,
    /// Chunks of the current job.
    chunks: AtomicUsize,
    done: Padded<AtomicUsize>,
    quit: AtomicBool,
    panicked: AtomicBool,
    /// Regions the caller still runs alone (touched by the caller only).
    solo: AtomicU32,
    job: UnsafeCell<Option<JobPtr>>,
    workers: Mutex<Vec<Thread>>,
    caller: Mutex<Option<Thread>>,
}

// SAFETY: `job` is written only by the caller of `run` before the Release stores of the run
// words that open the job's epoch, and dereferenced by a worker only after it has claimed a
// chunk of that epoch (Acquire CAS). `run` returns only after every claimed chunk has reported
// done, and once all chunks are claimed no claim of that epoch can succeed, so no worker
// touches the job after `run` returns.
unsafe impl Sync for Pool {}
// SAFETY: the job pointer is only dereferenced under the protocol above; the rest is atomics
// and mutexes.
unsafe impl Send for Pool {}

impl std::fmt::Debug for Pool {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Pool")
            .field("threads", &self.threads)
            .finish()
    }
}

fn wait_until(mut ready: impl FnMut() -> bool) {
    let mut spins = 0u32;
    let mut since: Option<Instant> = None;
    while !ready() {
        spins = spins.wrapping_add(1);
        // The clock is read only every 64 spins (≈ 3 µs), and not at all for short waits.
        let spinning = !spins.is_multiple_of(64)
            || since.get_or_insert_with(Instant::now).elapsed() < SPIN_BEFORE_PARK;
        if spinning {
            std::hint::spin_loop();
        } else {
            // Woken by unpark; the timeout only bounds a missed wake-up.
            std::thread::park_timeout(Duration::from_millis(1));
        }
    }
}

impl Pool {
    /// A pool description for `threads` members; spawn members 1.. with [`Pool::worker`].
    pub fn new(threads: usize) -> Self {
        Pool {
            threads: threads.max(1),
            announce: Padded(AtomicU64::new(0)),
            runs: (0..threads.max(1))
                .map(|_| Padded(AtomicU64::new(0)))
                .collect(),
            chunks: AtomicUsize::new(0),
            done: Padded(AtomicUsize::new(0)),
            quit: AtomicBool::new(false),
            panicked: AtomicBool::new(false),
            solo: AtomicU32::new(0),
            job: UnsafeCell::new(None),
            workers: Mutex::new(Vec::new()),
            caller: Mutex::new(None),
        }
    }

    /// Claims one chunk of the job of `epoch` from member `owner`'s run: its front when
    /// `front` (the owner working through its own run), else its back (a thief).
    fn claim(&self, owner: usize, epoch: u64, front: bool) -> Option<usize> {
        let word = &self.runs[owner].0;
        let mut c = word.load(Ordering::Acquire);
        loop {
            if run_epoch(c) != epoch || run_front(c) >= run_back(c) {
                return None;
            }
            let (next, chunk) = if front {
                (c + (1 << 16), run_front(c))
            } else {
                (c - 1, run_back(c) - 1)
            };
            match word.compare_exchange_weak(c, next, Ordering::AcqRel, Ordering::Acquire) {
                Ok(_) => return Some(chunk as usize),
                Err(now) => c = now,
            }
        }
    }

    /// Member `me` runs its own chunks of the job of `epoch`, then steals from the others until
    /// none is left; returns whether it finished the job's last chunk.
    fn work_on(&self, me: usize, epoch: u64) -> bool {
        let mut finished_last = false;
        let chunks = self.chunks.load(Ordering::Acquire);
        let mut run_chunk = |chunk: usize| {
            // SAFETY: this member has claimed a chunk of the current epoch (Acquire CAS in
            // `claim`), which happens after the caller wrote `job` and before `run` returns, so
            // the read sees the caller's write and races with no other write (see the `Sync`
            // impl).
            let job = unsafe { (*self.job.get()).expect("job set before epoch") };
            // SAFETY: `run` keeps the closure behind the pointer alive until every claimed
            // chunk has reported done, and this chunk has not reported yet.
            let f = unsafe { &*job.0 };
            // A panic is caught so that no member leaves while others still use the job; the
            // caller re-raises it once every chunk is done.
            if std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| f(chunk))).is_err() {
                self.panicked.store(true, Ordering::Release);
            }
            if self.done.0.fetch_add(1, Ordering::AcqRel) + 1 == chunks {
                finished_last = true;
            }
        };
        while let Some(chunk) = self.claim(me, epoch, true) {
            run_chunk(chunk);
        }
        for k in 1..self.threads {
            let victim = (me + k) % self.threads;
            while let Some(chunk) = self.claim(victim, epoch, false) {
                run_chunk(chunk);
            }
        }
        finished_last
    }

    /// The loop of member `k` (≥ 1): help with each job, until [`Pool::shutdown`].
    pub fn worker(&self, k: usize) {
        self.workers
            .lock()
            .expect("pool lock")
            .push(std::thread::current());
        let mut seen = 0u64;
        loop {
            wait_until(|| {
                self.announce.0.load(Ordering::Acquire) != seen || self.quit.load(Ordering::Acquire)
            });
            if self.quit.load(Ordering::Acquire) {
                return;
            }
            seen = self.announce.0.load(Ordering::Acquire);
            if self.work_on(k, seen) {
                if let Some(t) = self.caller.lock().expect("pool lock").as_ref() {
                    t.unpark();
                }
            }
        }
    }

    fn wake_workers(&self) {
        for t in self.workers.lock().expect("pool lock").iter() {
            t.unpark();
        }
    }

    /// Runs `job(c)` for every chunk c in 0..chunks, spread over the members (the caller takes
    /// part), and waits for all.
    fn run<'a>(&self, chunks: usize, job: &'a (dyn Fn(usize) + Sync + 'a)) {
        assert!(chunks < 0xffff, "too many chunks");
        let solo = self.solo.load(Ordering::Relaxed);
        if solo > 0 {
            self.solo.store(solo - 1, Ordering::Relaxed);
        }
        if self.threads == 1 || solo > 0 {
            for c in 0..chunks {
                job(c);
            }
            return;
        }
        if chunks == 0 {
            return;
        }
        self.done.0.store(0, Ordering::Relaxed);
        self.panicked.store(false, Ordering::Relaxed);
        // SAFETY: the lifetime is erased only for the duration of this call, which waits for
        // every claimed chunk to finish before returning (see the `Sync` impl); no member
        // dereferences the pointer after that.
        let ptr: *const Job =
            unsafe { std::mem::transmute::<&'a (dyn Fn(usize) + Sync + 'a), &'static Job>(job) };
        // SAFETY: no member reads `job` now: the previous job's chunks have all reported done
        // and the new epoch is not yet announced (the Release stores below publish this write).
        unsafe { *self.job.get() = Some(JobPtr(ptr)) };
        {
            let mut c = self.caller.lock().expect("pool lock");
            if c.is_none() {
                *c = Some(std::thread::current());
            }
        }
        let epoch = (self.announce.0.load(Ordering::Relaxed) + 1) & 0xffff_ffff;
        let epoch = epoch.max(1);
        self.chunks.store(chunks, Ordering::Release);
        let t = self.threads;
        for (m, run) in self.runs.iter().enumerate() {
            let (lo, hi) = ((m * chunks / t) as u64, ((m + 1) * chunks / t) as u64);
            run.0.store(pack(epoch, lo, hi), Ordering::Release);
        }
        self.announce.0.store(epoch, Ordering::Release);
        self.wake_workers();
        let t0 = Instant::now();
        self.work_on(0, epoch);
        if self.done.0.load(Ordering::Acquire) != chunks {
            let worked = t0.elapsed();
            let t1 = Instant::now();
            wait_until(|| self.done.0.load(Ordering::Acquire) == chunks);
            if t1.elapsed() > worked + STRAGGLER_MARGIN {
                self.solo.store(SOLO_REGIONS, Ordering::Relaxed);
            }
        }
        if self.panicked.load(Ordering::Acquire) {
            panic!("a parallel chunk panicked");
        }
    }

    /// Members, the caller included.
    pub fn threads(&self) -> usize {
        self.threads
    }

    /// Ends the worker loops.
    pub fn shutdown(&self) {
        self.quit.store(true, Ordering::Release);
        self.wake_workers();
    }

    /// Runs `f(k)` for every k in 0..chunks, spread over the members (member m owns the m-th
    /// contiguous run of chunks), and returns the results in chunk order. With as many chunks
    /// as members, chunk m is member m's unless another member has to take it over.
    pub fn for_each<R, F>(&self, chunks: usize, f: F) -> Vec<R>
    where
        R: Send,
        F: Fn(usize) -> R + Sync,
    {
        if self.threads == 1 || chunks <= 1 {
            return (0..chunks).map(f).collect();
        }
        let mut results: Vec<Option<R>> = (0..chunks).map(|_| None).collect();
        let pr = SyncPtr(results.as_mut_ptr());
        let job = |k: usize| {
            let r = f(k);
            // SAFETY: each k < chunks is claimed exactly once and `results` is exclusively
            // borrowed for the whole call.
            unsafe { *pr.get().add(k) = Some(r) };
        };
        self.run(chunks, &job);
        results
            .into_iter()
            .map(|r| r.expect("every chunk ran"))
            .collect()
    }
}

/// A slice that members borrow from in disjoint pieces at the same time: the caller of
/// [`Disjoint::range`] / [`Disjoint::get`] promises that no live mutable borrow overlaps any
/// other live borrow. Crate-private, like [`Pool`].
pub(crate) struct Disjoint<'a, T> {
    ptr: *mut T,
    len: usize,
    _borrow: std::marker::PhantomData<&'a mut [T]>,
}

// SAFETY: access goes through the `unsafe` methods, whose callers guarantee disjointness;
// handing `&mut T` to other threads needs `T: Send`.
unsafe impl<T: Send> Sync for Disjoint<'_, T> {}

impl<'a, T> Disjoint<'a, T> {
    /// Takes the exclusive borrow of `v` for as long as the pieces live.
    pub fn new(v: &'a mut [T]) -> Self {
        Disjoint {
            ptr: v.as_mut_ptr(),
            len: v.len(),
            _borrow: std::marker::PhantomData,
        }
    }

    /// Elements `lo..hi` (panics when out of bounds).
    ///
    /// # Safety
    /// No other live borrow from this `Disjoint` may overlap `lo..hi`.
    #[allow(clippy::mut_from_ref)]
    pub unsafe fn range(&self, lo: usize, hi: usize) -> &'a mut [T] {
        assert!(lo <= hi && hi <= self.len, "Disjoint::range out of bounds");
        // SAFETY: in bounds (asserted) of the exclusively borrowed slice; the caller
        // guarantees no overlapping live borrow.
        unsafe { std::slice::from_raw_parts_mut(self.ptr.add(lo), hi - lo) }
    }

    /// Elements `lo..hi`, shared (panics when out of bounds).
    ///
    /// # Safety
    /// No live mutable borrow from this `Disjoint` may overlap `lo..hi`.
    pub unsafe fn range_ref(&self, lo: usize, hi: usize) -> &'a [T] {
        assert!(
            lo <= hi && hi <= self.len,
            "Disjoint::range_ref out of bounds"
        );
        // SAFETY: in bounds (asserted); the caller guarantees no overlapping mutable borrow.
        unsafe { std::slice::from_raw_parts(self.ptr.add(lo), hi - lo) }
    }

    /// Element `k`, shared (panics when out of bounds).
    ///
    /// # Safety
    /// No live mutable borrow from this `Disjoint` may include `k`.
    pub unsafe fn get_ref(&self, k: usize) -> &'a T {
        assert!(k < self.len, "Disjoint::get_ref out of bounds");
        // SAFETY: in bounds (asserted); the caller guarantees no mutable borrow of `k`.
        unsafe { &*self.ptr.add(k) }
    }

    /// Element `k` (panics when out of bounds).
    ///
    /// # Safety
    /// No other live borrow from this `Disjoint` may include `k`.
    #[allow(clippy::mut_from_ref)]
    pub unsafe fn get(&self, k: usize) -> &'a mut T {
        assert!(k < self.len, "Disjoint::get out of bounds");
        // SAFETY: in bounds (asserted); the caller guarantees no other live borrow of `k`.
        unsafe { &mut *self.ptr.add(k) }
    }
}

struct SyncPtr<T>(*mut T);
// SAFETY: used only by `Pool::for_each`, which writes each result slot from the one member
// that claimed its chunk (each chunk is claimed exactly once), so no two threads touch a slot.
unsafe impl<T> Sync for SyncPtr<T> {}
// SAFETY: as for `Sync`: the pointer is only used for those disjoint slot writes.
unsafe impl<T> Send for SyncPtr<T> {}
impl<T> SyncPtr<T> {
    fn get(&self) -> *mut T {
        self.0
    }
}

#[cfg(test)]
pub(crate) mod tests {
    //! Direct tests of the pool (also run under Miri: `cargo +nightly miri test -p
    //! granrheo-sim --lib parallel`, see .ci/run).

    use super::*;
    use std::sync::atomic::AtomicUsize;
    use std::thread::ThreadId;

    /// Shuts the pool down when dropped, so that a panicking test body does not leave the
    /// scoped workers waiting forever.
    struct Shutdown<'a>(&'a Pool);
    impl Drop for Shutdown<'_> {
        fn drop(&mut self) {
            self.0.shutdown();
        }
    }

    /// Runs `body` on a pool of `threads` members (workers spawned in a scope, as the engine
    /// does); also the force pass's tests' pool.
    pub(crate) fn with_pool<R>(threads: usize, body: impl FnOnce(&Pool) -> R) -> R {
        let pool = Pool::new(threads);
        std::thread::scope(|s| {
            for k in 1..threads {
                let p = &pool;
                s.spawn(move || p.worker(k));
            }
            let _guard = Shutdown(&pool);
            body(&pool)
        })
    }

    fn wait_for(flag: &AtomicBool) {
        let t0 = Instant::now();
        while !flag.load(Ordering::Acquire) && t0.elapsed() < Duration::from_secs(10) {
            std::thread::yield_now();
        }
    }

    #[test]
    fn every_chunk_runs_once_and_results_come_in_chunk_order() {
        for threads in [1, 2, 3] {
            with_pool(threads, |pool| {
                for chunks in [0usize, 1, 2, 7, 40] {
                    let runs: Vec<AtomicUsize> = (0..chunks).map(|_| AtomicUsize::new(0)).collect();
                    let out = pool.for_each(chunks, |k| {
                        runs[k].fetch_add(1, Ordering::Relaxed);
                        k * k
                    });
                    assert_eq!(out, (0..chunks).map(|k| k * k).collect::<Vec<_>>());
                    assert!(runs.iter().all(|r| r.load(Ordering::Relaxed) == 1));
                }
            });
        }
    }

    #[test]
    fn members_steal_from_a_member_held_up_in_its_own_run() {
        with_pool(2, |pool| {
            let caller = std::thread::current().id();
            let worker_done = AtomicBool::new(false);
            let ran_by: Vec<Mutex<Option<ThreadId>>> = (0..8).map(|_| Mutex::new(None)).collect();
            // The caller owns chunks 0..4 and is held in chunk 0 until the worker has finished
            // its own run 4..8 and taken the rest of the caller's run from the back.
            pool.for_each(8, |k| {
                *ran_by[k].lock().unwrap() = Some(std::thread::current().id());
                if k == 0 {
                    wait_for(&worker_done);
                }
                if k == 1 {
                    worker_done.store(true, Ordering::Release);
                }
            });
            let by = |k: usize| ran_by[k].lock().unwrap().unwrap();
            assert_eq!(by(0), caller);
            assert!((4..8).all(|k| by(k) != caller), "the worker's own run");
            assert!(
                (1..4).all(|k| by(k) != caller),
                "stolen from the caller's run"
            );
        });
    }

    #[test]
    fn a_straggling_member_makes_the_caller_run_the_next_regions_alone() {
        with_pool(2, |pool| {
            let caller = std::thread::current().id();
            let started = AtomicBool::new(false);
            // Chunk 1 is the worker's: the caller waits in chunk 0 until the worker holds it, so
            // the caller cannot take it over, then waits far longer than it worked (however late
            // the worker woke on a loaded machine: the sleep grows with that delay).
            let begun = Instant::now();
            pool.for_each(2, |k| {
                if k == 0 {
                    wait_for(&started);
                } else {
                    let late = begun.elapsed();
                    started.store(true, Ordering::Release);
                    std::thread::sleep(Duration::from_millis(30) + 2 * late);
                }
            });
            assert_eq!(pool.solo.load(Ordering::Relaxed), SOLO_REGIONS);
            let ids = pool.for_each(6, |_| std::thread::current().id());
            assert!(ids.iter().all(|&id| id == caller), "{ids:?}");
            assert_eq!(pool.solo.load(Ordering::Relaxed), SOLO_REGIONS - 1);
        });
    }

    #[test]
    fn a_panic_in_a_worker_reaches_the_caller_and_the_pool_still_works() {
        with_pool(2, |pool| {
            let caller = std::thread::current().id();
            let started = AtomicBool::new(false);
            let panicked_on = Mutex::new(None);
            let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                pool.for_each(2, |k| {
                    if k == 0 {
                        wait_for(&started);
                    } else {
                        started.store(true, Ordering::Release);
                        *panicked_on.lock().unwrap() = Some(std::thread::current().id());
                        panic!("chunk 1 fails");
                    }
                })
            }));
            assert_ne!(
                panicked_on.lock().unwrap().unwrap(),
                caller,
                "a worker's chunk"
            );
            let message = result.expect_err("the panic reaches the caller");
            assert_eq!(
                message.downcast_ref::<&str>().copied(),
                Some("a parallel chunk panicked")
            );
            assert_eq!(pool.for_each(5, |k| k + 1), vec![1, 2, 3, 4, 5]);
        });
    }

    #[test]
    fn disjoint_pieces_write_through_to_the_slice() {
        let mut v = vec![0u32; 10];
        {
            let d = Disjoint::new(&mut v);
            with_pool(2, |pool| {
                pool.for_each(2, |k| {
                    // SAFETY: chunk k takes elements 5k..5k+5 only; the chunks are disjoint.
                    let piece = unsafe { d.range(5 * k, 5 * k + 5) };
                    for (i, x) in piece.iter_mut().enumerate() {
                        *x = (5 * k + i) as u32;
                    }
                });
            });
            // SAFETY: no mutable borrow is live any more.
            assert_eq!(unsafe { d.range_ref(7, 8) }, [7]);
            // SAFETY: the only live borrow.
            unsafe { *d.get(9) = 90 };
        }
        assert_eq!(v, vec![0, 1, 2, 3, 4, 5, 6, 7, 8, 90]);
    }

    #[test]
    fn threads_for_gives_one_thread_per_thousand_spheres() {
        let per = MIN_SPHERES_PER_THREAD;
        assert_eq!(threads_for(4, 999, per), 1);
        assert_eq!(threads_for(4, 2544, per), 2);
        assert_eq!(threads_for(2, 12_000, per), 2);
        assert_eq!(threads_for(0, 5000, per), 1);
        assert_eq!(threads_for(2, 278, 100), 2);
        assert_eq!(threads_for(3, 278, 0), 3);
    }
}
