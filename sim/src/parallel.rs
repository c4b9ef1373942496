//! Fixed-chunk data parallelism on `std::thread::scope`. Work is split into contiguous chunks
//! whose results are returned in chunk order; every item is computed independently of the
//! chunking, so results never depend on the thread count.

/// Runs `f(offset, a_chunk, b_chunk)` over `threads` contiguous chunks of `a` (and of `b`
/// when it has the same length; an empty `b` gives empty chunks). Returns the per-chunk
/// results in chunk order. The calling thread does the first chunk.
pub fn par_chunks2<A, B, R, F>(threads: usize, a: &mut [A], b: &mut [B], f: F) -> Vec<R>
where
    A: Send,
    B: Send,
    R: Send,
    F: Fn(usize, &mut [A], &mut [B]) -> R + Sync,
{
    let n = a.len();
    let t = threads.max(1).min(n.max(1));
    let has_b = !b.is_empty();
    debug_assert!(!has_b || b.len() == n);
    if t == 1 {
        return vec![f(0, a, b)];
    }
    std::thread::scope(|s| {
        let mut handles = Vec::with_capacity(t - 1);
        let mut rest_a = a;
        let mut rest_b = b;
        let mut first = None;
        for k in 0..t {
            let lo = k * n / t;
            let hi = (k + 1) * n / t;
            let (ca, ra) = rest_a.split_at_mut(hi - lo);
            rest_a = ra;
            let (cb, rb) = rest_b.split_at_mut(if has_b { hi - lo } else { 0 });
            rest_b = rb;
            if k == 0 {
                first = Some((ca, cb));
            } else {
                let f = &f;
                handles.push(s.spawn(move || f(lo, ca, cb)));
            }
        }
        let (ca, cb) = first.expect("at least one chunk");
        let mut out = Vec::with_capacity(t);
        out.push(f(0, ca, cb));
        for h in handles {
            out.push(h.join().expect("worker thread panicked"));
        }
        out
    })
}
