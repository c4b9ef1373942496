//! Fixed-chunk data parallelism. A [`Pool`] lives for one `System::advance` call (spawned in a
//! `std::thread::scope`) so that the per-step parallel regions cost a spin-wait hand-off, not a
//! thread spawn. Work is split into contiguous chunks whose results come back in chunk order;
//! every item is computed independently of the chunking, so results never depend on the
//! thread count.

use std::cell::UnsafeCell;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Mutex;
use std::thread::Thread;
use std::time::Duration;

/// Spins before a waiting thread parks (gives its core back); parked threads are unparked by
/// the thread that has work for them, so an oversubscribed machine does not burn cores.
const SPINS_BEFORE_PARK: u32 = 20_000;

type Job = dyn Fn(usize) + Sync + 'static;

#[derive(Clone, Copy)]
struct JobPtr(*const Job);

/// A team of `threads` (the caller is member 0) executing one job at a time.
pub struct Pool {
    threads: usize,
    epoch: AtomicUsize,
    done: AtomicUsize,
    quit: AtomicBool,
    panicked: AtomicBool,
    job: UnsafeCell<Option<JobPtr>>,
    workers: Mutex<Vec<Thread>>,
    caller: Mutex<Option<Thread>>,
}

// SAFETY: `job` is written only by the caller of `run` before the Release increment of `epoch`
// and read by workers only after they observe that increment (Acquire); the pointee outlives
// the job because `run` waits for every worker to report done before returning.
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
            epoch: AtomicUsize::new(0),
            done: AtomicUsize::new(0),
            quit: AtomicBool::new(false),
            panicked: AtomicBool::new(false),
            job: UnsafeCell::new(None),
            workers: Mutex::new(Vec::new()),
            caller: Mutex::new(None),
        }
    }

    /// Members, the caller included.
    pub fn threads(&self) -> usize {
        self.threads
    }

    /// The loop of member `k` (≥ 1): run each job, until [`Pool::shutdown`].
    pub fn worker(&self, k: usize) {
        self.workers
            .lock()
            .expect("pool lock")
            .push(std::thread::current());
        let mut seen = 0usize;
        loop {
            wait_until(|| self.epoch.load(Ordering::Acquire) != seen);
            seen = self.epoch.load(Ordering::Acquire);
            if self.quit.load(Ordering::Acquire) {
                return;
            }
            // SAFETY: see the `Sync` impl.
            let job = unsafe { (*self.job.get()).expect("job set before epoch") };
            let f = unsafe { &*job.0 };
            if std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| f(k))).is_err() {
                self.panicked.store(true, Ordering::Release);
            }
            if self.done.fetch_add(1, Ordering::AcqRel) + 2 == self.threads {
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

    /// Runs `job(k)` for every member k (the caller does k = 0) and waits for all.
    pub fn run<'a>(&self, job: &'a (dyn Fn(usize) + Sync + 'a)) {
        if self.threads == 1 {
            job(0);
            return;
        }
        self.done.store(0, Ordering::Relaxed);
        // SAFETY: the lifetime is erased only for the duration of this call, which waits for
        // every worker to finish with the pointer before returning.
        let ptr: *const Job =
            unsafe { std::mem::transmute::<&'a (dyn Fn(usize) + Sync + 'a), &'static Job>(job) };
        unsafe { *self.job.get() = Some(JobPtr(ptr)) };
        {
            let mut c = self.caller.lock().expect("pool lock");
            if c.is_none() {
                *c = Some(std::thread::current());
            }
        }
        self.epoch.fetch_add(1, Ordering::Release);
        self.wake_workers();
        job(0);
        let others = self.threads - 1;
        wait_until(|| self.done.load(Ordering::Acquire) == others);
        if self.panicked.load(Ordering::Acquire) {
            panic!("a worker thread panicked");
        }
    }

    /// Ends the worker loops.
    pub fn shutdown(&self) {
        self.quit.store(true, Ordering::Release);
        self.epoch.fetch_add(1, Ordering::Release);
        self.wake_workers();
    }

    /// Runs `f(offset, a_chunk, b_chunk)` over one contiguous chunk of `a` per member (and of
    /// `b` when it has the same length; an empty `b` gives empty chunks). Returns the results
    /// in chunk order.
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
        let pa = SyncPtr(a.as_mut_ptr());
        let pb = SyncPtr(b.as_mut_ptr());
        let mut results: Vec<Option<R>> = (0..t).map(|_| None).collect();
        let pr = SyncPtr(results.as_mut_ptr());
        let job = |k: usize| {
            let lo = k * n / t;
            let hi = (k + 1) * n / t;
            // SAFETY: chunks [lo, hi) are disjoint across k, lie inside `a` (and `b`), and `a`,
            // `b`, `results` are exclusively borrowed for the whole call.
            let ca = unsafe { std::slice::from_raw_parts_mut(pa.get().add(lo), hi - lo) };
            let cb = if has_b {
                unsafe { std::slice::from_raw_parts_mut(pb.get().add(lo), hi - lo) }
            } else {
                &mut []
            };
            let r = f(lo, ca, cb);
            unsafe { *pr.get().add(k) = Some(r) };
        };
        self.run(&job);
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
