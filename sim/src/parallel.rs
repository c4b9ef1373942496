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
/// chunks and so the results are the same either way.
const STRAGGLER_MARGIN: Duration = Duration::from_micros(200);
/// See [`STRAGGLER_MARGIN`].
const SOLO_REGIONS: u32 = 256;

/// Fewest spheres per engine thread worth a thread. Measured on the 2-core build machine
/// (docs/measurements.md §10): quick's packing (≈ 850 spheres) ran 1.12× faster at 2 threads on
/// an idle machine but 1.75× slower with one core taken by another process; the 2 544-sphere
/// reference cell ran 1.5–1.85× faster idle and 0.8× as fast with that load.
pub const MIN_SPHERES_PER_THREAD: usize = 1000;

/// The engine threads a run of `spheres` spheres gets when `requested` are asked for: no more
/// than one per [`MIN_SPHERES_PER_THREAD`], at least one. Results never depend on it.
pub fn threads_for(requested: usize, spheres: usize) -> usize {
    requested.min(spheres / MIN_SPHERES_PER_THREAD).max(1)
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

/// A team of `threads` (the caller is member 0) executing one job at a time.
pub struct Pool {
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
        let spinning =
            spins % 64 != 0 || since.get_or_insert_with(Instant::now).elapsed() < SPIN_BEFORE_PARK;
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

    /// Members, the caller included.
    pub fn threads(&self) -> usize {
        self.threads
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
            // SAFETY: see the `Sync` impl.
            let job = unsafe { (*self.job.get()).expect("job set before epoch") };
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
        // SAFETY: the lifetime is erased only for the duration of this call, which waits for
        // every claimed chunk to finish before returning (see the `Sync` impl).
        let ptr: *const Job =
            unsafe { std::mem::transmute::<&'a (dyn Fn(usize) + Sync + 'a), &'static Job>(job) };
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
/// other live borrow.
pub struct Disjoint<'a, T> {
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
        unsafe { std::slice::from_raw_parts(self.ptr.add(lo), hi - lo) }
    }

    /// Element `k`, shared (panics when out of bounds).
    ///
    /// # Safety
    /// No live mutable borrow from this `Disjoint` may include `k`.
    pub unsafe fn get_ref(&self, k: usize) -> &'a T {
        assert!(k < self.len, "Disjoint::get_ref out of bounds");
        unsafe { &*self.ptr.add(k) }
    }

    /// Element `k` (panics when out of bounds).
    ///
    /// # Safety
    /// No other live borrow from this `Disjoint` may include `k`.
    #[allow(clippy::mut_from_ref)]
    pub unsafe fn get(&self, k: usize) -> &'a mut T {
        assert!(k < self.len, "Disjoint::get out of bounds");
        unsafe { &mut *self.ptr.add(k) }
    }
}

struct SyncPtr<T>(*mut T);
// SAFETY: used only for disjoint chunks handed to distinct members (see `chunks2`).
unsafe impl<T> Sync for SyncPtr<T> {}
unsafe impl<T> Send for SyncPtr<T> {}
impl<T> SyncPtr<T> {
    fn get(&self) -> *mut T {
        self.0
    }
}
