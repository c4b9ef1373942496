//! Fixed-chunk data parallelism. A [`Pool`] lives for one `System::advance` call (spawned in a
//! `std::thread::scope`) so that the per-step parallel regions cost a spin-wait hand-off, not a
//! thread spawn. Work is split into a fixed number of contiguous chunks that the members claim
//! one at a time from a shared counter (the caller too), so a member the OS has descheduled
//! does not hold up the others: whoever is running takes the next chunk. Results come back in
//! chunk order, and every item is computed independently of who computes it and of the
//! chunking, so results never depend on the thread count or on scheduling.

use std::cell::UnsafeCell;
use std::sync::atomic::{AtomicBool, AtomicU32, AtomicU64, AtomicUsize, Ordering};
use std::sync::Mutex;
use std::thread::Thread;
use std::time::{Duration, Instant};

/// Spins before a waiting thread parks (gives its core back); parked threads are unparked by
/// the thread that has work for them, so an oversubscribed machine does not burn cores.
const SPINS_BEFORE_PARK: u32 = 2_000;

/// Chunks per member in one parallel region: enough for a running member to take over the
/// share of a descheduled one, few enough that claiming costs nothing measurable.
const CHUNKS_PER_MEMBER: usize = 8;

/// A region whose caller waits longer than this for chunks claimed by other members (a member
/// descheduled mid-chunk on an oversubscribed machine) makes the caller run the next
/// [`SOLO_REGIONS`] regions alone; the chunks and so the results are the same either way.
const STRAGGLER_WAIT: Duration = Duration::from_micros(200);
/// See [`STRAGGLER_WAIT`].
const SOLO_REGIONS: u32 = 256;

type Job = dyn Fn(usize) + Sync + 'static;

#[derive(Clone, Copy)]
struct JobPtr(*const Job);

/// One cache line per hot atomic, so that claiming chunks does not bounce the line that holds
/// the completion count (and vice versa).
#[repr(align(128))]
struct Padded<T>(T);

/// The claim word: job epoch (bits 32..64), chunk count (16..32), next unclaimed chunk (0..16).
fn pack(epoch: u64, chunks: u64, next: u64) -> u64 {
    (epoch << 32) | (chunks << 16) | next
}
fn claim_epoch(c: u64) -> u64 {
    c >> 32
}
fn claim_chunks(c: u64) -> u64 {
    (c >> 16) & 0xffff
}
fn claim_next(c: u64) -> u64 {
    c & 0xffff
}

/// A team of `threads` (the caller is member 0) executing one job at a time.
pub struct Pool {
    threads: usize,
    claim: Padded<AtomicU64>,
    done: Padded<AtomicUsize>,
    quit: AtomicBool,
    panicked: AtomicBool,
    /// Regions the caller still runs alone (touched by the caller only).
    solo: AtomicU32,
    job: UnsafeCell<Option<JobPtr>>,
    workers: Mutex<Vec<Thread>>,
    caller: Mutex<Option<Thread>>,
}

// SAFETY: `job` is written only by the caller of `run` before the Release store of the claim
// word that opens the job's epoch, and dereferenced by a worker only after it has claimed a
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
    while !ready() {
        if spins < SPINS_BEFORE_PARK {
            spins += 1;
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
            claim: Padded(AtomicU64::new(0)),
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

    /// Claims and runs chunks of the job of `epoch` until none is left; returns whether this
    /// member finished the job's last chunk.
    fn work_on(&self, epoch: u64) -> bool {
        let mut finished_last = false;
        let mut c = self.claim.0.load(Ordering::Acquire);
        loop {
            if claim_epoch(c) != epoch || claim_next(c) >= claim_chunks(c) {
                return finished_last;
            }
            match self
                .claim
                .0
                .compare_exchange_weak(c, c + 1, Ordering::AcqRel, Ordering::Acquire)
            {
                Err(now) => c = now,
                Ok(_) => {
                    let chunk = claim_next(c) as usize;
                    let chunks = claim_chunks(c) as usize;
                    // SAFETY: see the `Sync` impl.
                    let job = unsafe { (*self.job.get()).expect("job set before epoch") };
                    let f = unsafe { &*job.0 };
                    // A panic is caught so that no member leaves while others still use the
                    // job; the caller re-raises it once every chunk is done.
                    if std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| f(chunk))).is_err()
                    {
                        self.panicked.store(true, Ordering::Release);
                    }
                    if self.done.0.fetch_add(1, Ordering::AcqRel) + 1 == chunks {
                        finished_last = true;
                    }
                    c = self.claim.0.load(Ordering::Acquire);
                }
            }
        }
    }

    /// The loop of member `k` (≥ 1): help with each job, until [`Pool::shutdown`].
    pub fn worker(&self, _k: usize) {
        self.workers
            .lock()
            .expect("pool lock")
            .push(std::thread::current());
        let mut seen = 0u64;
        loop {
            wait_until(|| {
                claim_epoch(self.claim.0.load(Ordering::Acquire)) != seen
                    || self.quit.load(Ordering::Acquire)
            });
            if self.quit.load(Ordering::Acquire) {
                return;
            }
            seen = claim_epoch(self.claim.0.load(Ordering::Acquire));
            if self.work_on(seen) {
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
        let epoch = (claim_epoch(self.claim.0.load(Ordering::Relaxed)) + 1) & 0xffff_ffff;
        let epoch = epoch.max(1);
        self.claim
            .0
            .store(pack(epoch, chunks as u64, 0), Ordering::Release);
        self.wake_workers();
        self.work_on(epoch);
        if self.done.0.load(Ordering::Acquire) != chunks {
            let t0 = Instant::now();
            wait_until(|| self.done.0.load(Ordering::Acquire) == chunks);
            if t0.elapsed() > STRAGGLER_WAIT {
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

    /// Runs `f(offset, a_chunk, b_chunk)` over contiguous chunks of `a` (and of `b` when it has
    /// the same length; an empty `b` gives empty chunks), spread over the members. Returns the
    /// results in chunk order; how many chunks there are depends on the thread count, so `f`
    /// must compute every item independently of the chunk it lies in.
    pub fn chunks2<A, B, R, F>(&self, a: &mut [A], b: &mut [B], f: F) -> Vec<R>
    where
        A: Send,
        B: Send,
        R: Send,
        F: Fn(usize, &mut [A], &mut [B]) -> R + Sync,
    {
        let n = a.len();
        let t = self.threads;
        let has_b = !b.is_empty();
        assert!(!has_b || b.len() == n, "chunks2: lengths differ");
        if t == 1 {
            return vec![f(0, a, b)];
        }
        let chunks = (t * CHUNKS_PER_MEMBER).min(n.max(1));
        let pa = SyncPtr(a.as_mut_ptr());
        let pb = SyncPtr(b.as_mut_ptr());
        let mut results: Vec<Option<R>> = (0..chunks).map(|_| None).collect();
        let pr = SyncPtr(results.as_mut_ptr());
        let job = |k: usize| {
            let lo = k * n / chunks;
            let hi = (k + 1) * n / chunks;
            // SAFETY: chunks [lo, hi) are disjoint across k, each k is claimed exactly once,
            // they lie inside `a` (and `b`), and `a`, `b`, `results` are exclusively borrowed
            // for the whole call.
            let ca = unsafe { std::slice::from_raw_parts_mut(pa.get().add(lo), hi - lo) };
            let cb = if has_b {
                unsafe { std::slice::from_raw_parts_mut(pb.get().add(lo), hi - lo) }
            } else {
                &mut []
            };
            let r = f(lo, ca, cb);
            unsafe { *pr.get().add(k) = Some(r) };
        };
        self.run(chunks, &job);
        results
            .into_iter()
            .map(|r| r.expect("every chunk ran"))
            .collect()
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
