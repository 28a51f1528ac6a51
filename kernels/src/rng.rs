//! Random streams: one xoshiro256++ stream per replication, made by jumps
//! from the job's seed, so every replication's numbers are fixed by
//! (seed, replication index) whatever the thread count.

use rand_core::SeedableRng;
use rand_distr::{Distribution, StandardNormal};
use rand_xoshiro::Xoshiro256PlusPlus;

/// A replication's generator.
#[derive(Debug, Clone)]
pub struct Stream {
    rng: Xoshiro256PlusPlus,
}

impl Stream {
    /// The streams of replications `0..count` (one pass of `count − 1` jumps).
    pub fn sequence(seed: u64, count: usize) -> Vec<Self> {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
        let mut out = Vec::with_capacity(count);
        for _ in 0..count {
            out.push(Self { rng: rng.clone() });
            rng.jump();
        }
        out
    }

    /// Uniform on `[0, 1)` with 53 random bits.
    #[inline]
    pub fn uniform(&mut self) -> f64 {
        (rand_core::Rng::next_u64(&mut self.rng) >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// Standard normal (ziggurat).
    #[inline]
    pub fn normal(&mut self) -> f64 {
        StandardNormal.sample(&mut self.rng)
    }
}
