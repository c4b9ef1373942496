//! The case's random stream: ChaCha12 seeded from the case seed, with uniforms taken directly
//! from the raw 64-bit output (53 high bits), so the sequence never depends on a distribution
//! implementation in another crate.

use rand_chacha::rand_core::{RngCore, SeedableRng};
use rand_chacha::ChaCha12Rng;

/// ChaCha12 stream with hand-written uniform sampling.
#[derive(Clone, Debug)]
pub struct CaseRng(ChaCha12Rng);

impl CaseRng {
    /// Seeds the stream from the case seed.
    pub fn new(seed: u64) -> Self {
        CaseRng(ChaCha12Rng::seed_from_u64(seed))
    }

    /// Uniform in [0, 1): the top 53 bits of the next u64 times 2⁻⁵³.
    pub fn uniform(&mut self) -> f64 {
        (self.0.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// Uniform in [lo, hi).
    pub fn uniform_in(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.uniform()
    }
}
