//! Random streams, made by jumps from a job's seed so that every
//! replication's numbers are fixed by (seed, replication index) whatever
//! the thread count.
//!
//! * [`Stream`]: one xoshiro256++ stream per replication, normals by
//!   `rand_distr`'s ziggurat one at a time (the particle densities).
//! * [`BatchStream`]: four xoshiro256++ streams per replication stepped
//!   together, words and normals made in batches (the Monte Carlo of the
//!   network, where the draws are most of the work).

#[cfg(target_arch = "x86_64")]
mod avx2;
mod lanes;
mod ziggurat;

use lanes::{unit_interval, Lanes, LANES};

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
        unit_interval(rand_core::Rng::next_u64(&mut self.rng))
    }

    /// Standard normal (ziggurat).
    #[inline]
    pub fn normal(&mut self) -> f64 {
        StandardNormal.sample(&mut self.rng)
    }
}

/// Words made per refill of [`BatchStream`]'s word buffer.
const WORDS: usize = 64;
/// Normals made per refill of [`BatchStream`]'s normal buffer.
const NORMALS: usize = 256;

/// A replication's generator for the Monte Carlo: four xoshiro256++
/// streams (lane `l` of replication `r` is the job's seed jumped
/// `4r + l` times, each jump 2^128 steps) stepped together; words for
/// uniforms come from a buffer of 64, normals from a buffer of 256 made by
/// the ziggurat's fast path over the whole batch. The draws are a fixed
/// function of (seed, replication, order of the calls).
#[derive(Debug, Clone)]
pub struct BatchStream {
    lanes: Lanes,
    words: [u64; WORDS],
    word_at: usize,
    normals: [f64; NORMALS],
    normal_at: usize,
    /// Where [`BatchStream::normals`] gathers a run that wraps the buffer.
    staging: Vec<f64>,
}

/// Where a [`BatchStream`] starts: its four lanes' states (128 bytes; the
/// stream's buffers are made when it is).
#[derive(Debug, Clone)]
pub struct BatchSeed {
    lanes: Lanes,
}

impl BatchSeed {
    /// The starts of replications `0..count`.
    pub fn sequence(seed: u64, count: usize) -> Vec<Self> {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
        (0..count)
            .map(|_| {
                let gens: [Xoshiro256PlusPlus; LANES] = std::array::from_fn(|_| {
                    let g = rng.clone();
                    rng.jump();
                    g
                });
                Self { lanes: Lanes::from_generators(&gens) }
            })
            .collect()
    }

    /// The stream that starts here.
    pub fn stream(&self) -> BatchStream {
        BatchStream {
            lanes: self.lanes.clone(),
            words: [0; WORDS],
            word_at: WORDS,
            normals: [0.0; NORMALS],
            normal_at: NORMALS,
            staging: Vec::new(),
        }
    }
}

impl BatchStream {
    /// The streams of replications `0..count` (see [`BatchSeed`] for many).
    pub fn sequence(seed: u64, count: usize) -> Vec<Self> {
        BatchSeed::sequence(seed, count).iter().map(BatchSeed::stream).collect()
    }

    /// A uniformly random 64-bit word.
    #[inline]
    pub fn next_u64(&mut self) -> u64 {
        if self.word_at == WORDS {
            self.refill_words();
        }
        let w = self.words[self.word_at];
        self.word_at += 1;
        w
    }

    /// Uniform on `[0, 1)` with 53 random bits.
    #[inline]
    pub fn uniform(&mut self) -> f64 {
        unit_interval(self.next_u64())
    }

    /// Standard normal.
    #[inline]
    pub fn normal(&mut self) -> f64 {
        if self.normal_at == NORMALS {
            self.refill_normals();
        }
        let z = self.normals[self.normal_at];
        self.normal_at += 1;
        z
    }

    /// The next [`WORDS`] words.
    #[cold]
    fn refill_words(&mut self) {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU has AVX2 (checked just above).
            unsafe { avx2::fill(self.lanes.state_mut(), &mut self.words) };
            self.word_at = 0;
            return;
        }
        self.lanes.fill(&mut self.words);
        self.word_at = 0;
    }

    /// Fill `out` with standard normals (the same numbers, in the same
    /// order, as as many calls of [`Self::normal`]).
    #[inline]
    pub fn fill_normals(&mut self, out: &mut [f64]) {
        let mut done = 0;
        while done < out.len() {
            if self.normal_at == NORMALS {
                self.refill_normals();
            }
            let take = (NORMALS - self.normal_at).min(out.len() - done);
            out[done..done + take].copy_from_slice(&self.normals[self.normal_at..self.normal_at + take]);
            self.normal_at += take;
            done += take;
        }
    }

    /// The next `n` standard normals (the numbers of [`Self::fill_normals`]
    /// into `n` slots), read in place when the buffer holds them.
    #[inline]
    pub fn normals(&mut self, n: usize) -> &[f64] {
        if n == 0 {
            // As `fill_normals` of nothing: no refill.
            return &[];
        }
        if self.normal_at == NORMALS {
            self.refill_normals();
        }
        if NORMALS - self.normal_at >= n {
            let at = self.normal_at;
            self.normal_at += n;
            return &self.normals[at..at + n];
        }
        self.wrapped_normals(n)
    }

    /// [`Self::normals`] across a refill, through the staging buffer.
    #[cold]
    fn wrapped_normals(&mut self, n: usize) -> &[f64] {
        let mut staging = std::mem::take(&mut self.staging);
        staging.resize(n, 0.0);
        self.fill_normals(&mut staging);
        self.staging = staging;
        &self.staging
    }

    /// Fill `out` with uniforms on `[0, 1)` (as as many calls of
    /// [`Self::uniform`]).
    #[inline]
    pub fn fill_uniforms(&mut self, out: &mut [f64]) {
        out.iter_mut().for_each(|v| *v = self.uniform());
    }

    /// The next [`NORMALS`] normals: the fast path over as many fresh
    /// words, then each rejected slot finished in order with words from
    /// [`Self::next_u64`].
    #[cold]
    fn refill_normals(&mut self) {
        let t = ziggurat::tables();
        let mut words = [0u64; NORMALS];
        let mut rejected = [0u16; NORMALS];
        let count = self.fast_normals(t, &mut words, &mut rejected);
        for &j in &rejected[..count] {
            let z = ziggurat::finish(t, words[usize::from(j)], &mut || self.next_u64());
            self.normals[usize::from(j)] = z;
        }
        self.normal_at = 0;
    }

    /// The lanes' next words into `words` and the ziggurat's fast path over
    /// them into the normal buffer (AVX2 where the CPU has it: the same
    /// bits); returns the count of rejected words, listed in `rejected`.
    #[inline(always)]
    fn fast_normals(
        &mut self,
        t: &ziggurat::Tables,
        words: &mut [u64; NORMALS],
        rejected: &mut [u16; NORMALS],
    ) -> usize {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU has AVX2 (checked just above).
            return unsafe {
                avx2::fill_normals(self.lanes.state_mut(), t, words, &mut self.normals, rejected)
            };
        }
        self.lanes.fill(words);
        ziggurat::fast(t, words, &mut self.normals, rejected)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand_core::Rng;

    #[test]
    fn batch_lanes_are_the_seeds_jumps_in_order() {
        let mut g = Xoshiro256PlusPlus::seed_from_u64(5);
        let mut streams = BatchStream::sequence(5, 3);
        for s in &mut streams {
            let mut gens: Vec<_> = (0..LANES)
                .map(|_| {
                    let out = g.clone();
                    g.jump();
                    out
                })
                .collect();
            for _ in 0..40 {
                for r in gens.iter_mut() {
                    assert_eq!(s.next_u64(), r.next_u64());
                }
            }
        }
    }

    #[cfg(target_arch = "x86_64")]
    #[test]
    fn avx2_forms_give_the_portable_codes_bits() {
        if !std::arch::is_x86_feature_detected!("avx2") {
            eprintln!("skipped: this CPU has no AVX2");
            return;
        }
        let t = ziggurat::tables();
        let seed = BatchSeed::sequence(11, 1).remove(0);
        let (mut a, mut b) = (seed.lanes.clone(), seed.lanes.clone());
        let mut total_rejected = 0;
        for round in 0..4000 {
            // Words alone, at a few lengths (multiples of four).
            let len = 4 * (1 + round % 17);
            let (mut wa, mut wb) = (vec![0u64; len], vec![0u64; len]);
            a.fill(&mut wa);
            // SAFETY: the CPU has AVX2 (checked above).
            unsafe { avx2::fill(b.state_mut(), &mut wb) };
            assert_eq!(wa, wb, "words, round {round}");
            // Words and the fast path, fused.
            let (mut wa, mut wb) = ([0u64; NORMALS], [0u64; NORMALS]);
            let (mut oa, mut ob) = ([0.0f64; NORMALS], [0.0f64; NORMALS]);
            let (mut ra, mut rb) = ([0u16; NORMALS], [0u16; NORMALS]);
            a.fill(&mut wa);
            let ca = ziggurat::fast(t, &wa, &mut oa, &mut ra);
            // SAFETY: the CPU has AVX2 (checked above).
            let cb = unsafe { avx2::fill_normals(b.state_mut(), t, &mut wb, &mut ob, &mut rb) };
            assert_eq!(wa, wb, "fused words, round {round}");
            assert!(oa.iter().zip(&ob).all(|(x, y)| x.to_bits() == y.to_bits()), "candidates, round {round}");
            assert_eq!(ra[..ca], rb[..cb], "rejected, round {round}");
            total_rejected += ca;
        }
        // About 1.5 % of the 1.0e6 words are rejected (15 284 here): the lists were compared.
        assert!(total_rejected > 5000, "{total_rejected} rejected");
    }

    /// `P(Z ≤ x)`.
    fn phi(x: f64) -> f64 {
        0.5 * libm::erfc(-x / std::f64::consts::SQRT_2)
    }

    #[test]
    fn batch_normals_pass_a_chi_square_test_and_match_the_moments() {
        // 4e6 draws in 122 bins of width 0.08 over [-4.88, 4.88] plus the two
        // tails (the ziggurat's tail beyond R = 3.654 included). Under the
        // normal law the statistic has mean 123 and sd 15.7. Gross errors
        // fail it (checked by hand: without the wedge test 639, a tail 2 %
        // too wide 345); a small error in one layer would not.
        let n = 4_000_000usize;
        let mut s = BatchStream::sequence(2026, 1).remove(0);
        let (bins, width) = (122usize, 0.08);
        let lo = -(bins as f64) * width / 2.0;
        let mut count = vec![0u64; bins + 2];
        let (mut m1, mut m2, mut m4) = (0.0, 0.0, 0.0);
        for k in 0..n {
            let z = s.normal();
            // Interleave uniforms as the engine does (the refills share words).
            if k % 3 == 0 {
                let _ = s.uniform();
            }
            m1 += z;
            m2 += z * z;
            m4 += z * z * z * z;
            let b = ((z - lo) / width).floor();
            let idx = if b < 0.0 {
                0
            } else if b >= bins as f64 {
                bins + 1
            } else {
                b as usize + 1
            };
            count[idx] += 1;
        }
        let mut chi2 = 0.0;
        for (idx, &c) in count.iter().enumerate() {
            let p = match idx {
                0 => phi(lo),
                i if i == bins + 1 => 1.0 - phi(-lo),
                i => phi(lo + i as f64 * width) - phi(lo + (i - 1) as f64 * width),
            };
            let e = p * n as f64;
            chi2 += (c as f64 - e).powi(2) / e;
        }
        let df = (bins + 1) as f64;
        assert!(chi2 < df + 6.0 * (2.0 * df).sqrt(), "chi-square {chi2} on {df} degrees of freedom");
        let nf = n as f64;
        // Standard errors: 1/sqrt(n), sqrt(2/n), sqrt(96/n) for E z⁴ = 3.
        assert!((m1 / nf).abs() < 5.0 / nf.sqrt(), "mean {}", m1 / nf);
        assert!((m2 / nf - 1.0).abs() < 5.0 * (2.0 / nf).sqrt(), "variance {}", m2 / nf);
        assert!((m4 / nf - 3.0).abs() < 5.0 * (96.0 / nf).sqrt(), "fourth moment {}", m4 / nf);
        let tail = count[0] + count[bins + 1];
        // The batch calls give the single calls' numbers.
        let (mut a, mut b) = (BatchStream::sequence(3, 1).remove(0), BatchStream::sequence(3, 1).remove(0));
        let mut buf = vec![0.0; 300];
        for len in [1, 7, 300, 256, 0, 5, 250, 9, 600, 3, 0, 256] {
            a.fill_normals(&mut buf[..len.min(300)]);
            assert!(buf[..len.min(300)].iter().all(|&z| z.to_bits() == b.normal().to_bits()));
            let z = a.normals(len);
            assert_eq!(z.len(), len);
            assert!(z.iter().all(|&z| z.to_bits() == b.normal().to_bits()));
            a.fill_uniforms(&mut buf[..len.min(300)]);
            assert!(buf[..len.min(300)].iter().all(|&u| u.to_bits() == b.uniform().to_bits()));
        }
        assert!(tail > 0, "no draw beyond 4.88: the tail branch never ran");
    }
}
