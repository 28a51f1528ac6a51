//! Four xoshiro256++ generators stepped together, state held word by word
//! across the lanes (structure of arrays), so one step is four
//! independent streams' worth of vector instructions.
//!
//! The step is the reference algorithm of Blackman and Vigna
//! (`xoshiro256plusplus.c`); the tests check it against `rand_xoshiro`
//! lane by lane. Seeding and jumps are `rand_xoshiro`'s own.

use rand_xoshiro::Xoshiro256PlusPlus;

/// Uniform on `[0, 1)` from a word's 53 high bits.
#[inline(always)]
pub(crate) fn unit_interval(w: u64) -> f64 {
    (w >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

/// Lanes stepped together.
pub(crate) const LANES: usize = 4;

/// Four xoshiro256++ states, `s[word][lane]`.
#[derive(Debug, Clone)]
pub(crate) struct Lanes {
    s: [[u64; LANES]; 4],
}

impl Lanes {
    /// Lanes from four generators (their states copied, lane `l` from
    /// `gens[l]`).
    pub(crate) fn from_generators(gens: &[Xoshiro256PlusPlus; LANES]) -> Self {
        let mut s = [[0u64; LANES]; 4];
        for (l, g) in gens.iter().enumerate() {
            let bytes = g.state();
            for (w, word) in s.iter_mut().enumerate() {
                let mut b = [0u8; 8];
                b.copy_from_slice(&bytes[8 * w..8 * w + 8]);
                word[l] = u64::from_le_bytes(b);
            }
        }
        Self { s }
    }

    /// The state, `s[word][lane]` (for the AVX2 forms).
    #[cfg(target_arch = "x86_64")]
    pub(super) fn state_mut(&mut self) -> &mut [[u64; LANES]; 4] {
        &mut self.s
    }

    /// Fill `out` (a multiple of [`LANES`] long) lane-interleaved:
    /// `out[LANES·j + l]` is lane `l`'s `j`-th output. The state stays in
    /// locals (vector registers) for the whole fill.
    #[inline(always)]
    pub(crate) fn fill(&mut self, out: &mut [u64]) {
        debug_assert!(out.len().is_multiple_of(LANES));
        let [mut s0, mut s1, mut s2, mut s3] = self.s;
        for chunk in out.chunks_exact_mut(LANES) {
            for l in 0..LANES {
                chunk[l] = s0[l].wrapping_add(s3[l]).rotate_left(23).wrapping_add(s0[l]);
                let t = s1[l] << 17;
                s2[l] ^= s0[l];
                s3[l] ^= s1[l];
                s1[l] ^= s2[l];
                s0[l] ^= s3[l];
                s2[l] ^= t;
                s3[l] = s3[l].rotate_left(45);
            }
        }
        self.s = [s0, s1, s2, s3];
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand_core::{Rng, SeedableRng};

    #[test]
    fn every_lane_is_rand_xoshiros_stream() {
        let mut g = Xoshiro256PlusPlus::seed_from_u64(42);
        let gens: [Xoshiro256PlusPlus; LANES] = std::array::from_fn(|_| {
            let out = g.clone();
            g.jump();
            out
        });
        let mut lanes = Lanes::from_generators(&gens);
        let mut refs = gens.clone();
        let mut buf = [0u64; 4 * LANES];
        for _ in 0..1000 {
            lanes.fill(&mut buf);
            for j in 0..4 {
                for (l, r) in refs.iter_mut().enumerate() {
                    assert_eq!(buf[LANES * j + l], r.next_u64(), "lane {l}");
                }
            }
        }
    }
}
