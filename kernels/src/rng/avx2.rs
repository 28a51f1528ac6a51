//! The AVX2 forms of the stream's two batch loops, the same integer and
//! floating-point operations as the portable code lane for lane (one
//! multiply per candidate, no fused multiply-adds), so the bits are the
//! portable code's:
//!
//! * [`fill`]: the four lanes' xoshiro256++ step on one 256-bit vector
//!   per state word (the rotations as two shifts and an or);
//! * [`fill_normals`]: the step and the ziggurat's fast path fused, four
//!   words at a time (the layer edges gathered from the table).

use super::lanes::LANES;
use super::ziggurat::Tables;
use std::arch::x86_64::{
    __m256i, _mm256_add_epi64, _mm256_and_pd, _mm256_and_si256, _mm256_castsi256_pd, _mm256_cmp_pd,
    _mm256_i64gather_pd, _mm256_loadu_si256, _mm256_movemask_pd, _mm256_mul_pd, _mm256_or_si256,
    _mm256_set1_epi64x, _mm256_set1_pd, _mm256_slli_epi64, _mm256_srli_epi64, _mm256_storeu_pd,
    _mm256_storeu_si256, _mm256_sub_pd, _mm256_xor_si256, _CMP_GE_OQ,
};

/// `x.rotate_left(N)` per 64-bit lane (`M = 64 − N`).
#[inline(always)]
fn rotl<const N: i32, const M: i32>(x: __m256i) -> __m256i {
    // SAFETY: only called from functions compiled with AVX2 enabled.
    unsafe { _mm256_or_si256(_mm256_slli_epi64::<N>(x), _mm256_srli_epi64::<M>(x)) }
}

/// One xoshiro256++ step of the four lanes: the outputs, the state moved on.
#[inline(always)]
fn step(s: &mut [__m256i; 4]) -> __m256i {
    // SAFETY: only called from functions compiled with AVX2 enabled.
    unsafe {
        let [mut s0, mut s1, mut s2, mut s3] = *s;
        let out = _mm256_add_epi64(rotl::<23, 41>(_mm256_add_epi64(s0, s3)), s0);
        let t = _mm256_slli_epi64::<17>(s1);
        s2 = _mm256_xor_si256(s2, s0);
        s3 = _mm256_xor_si256(s3, s1);
        s1 = _mm256_xor_si256(s1, s2);
        s0 = _mm256_xor_si256(s0, s3);
        s2 = _mm256_xor_si256(s2, t);
        s3 = rotl::<45, 19>(s3);
        *s = [s0, s1, s2, s3];
        out
    }
}

/// Load the lanes' state `s[word][lane]` into four vectors.
#[inline(always)]
fn load(s: &[[u64; LANES]; 4]) -> [__m256i; 4] {
    // SAFETY: each row is four u64 (32 bytes); unaligned loads.
    std::array::from_fn(|w| unsafe { _mm256_loadu_si256(s[w].as_ptr().cast()) })
}

/// Store four vectors back into the lanes' state.
#[inline(always)]
fn store(v: &[__m256i; 4], s: &mut [[u64; LANES]; 4]) {
    for (row, x) in s.iter_mut().zip(v) {
        // SAFETY: each row is four u64 (32 bytes); unaligned stores.
        unsafe { _mm256_storeu_si256(row.as_mut_ptr().cast(), *x) }
    }
}

/// [`super::lanes::Lanes::fill`] on AVX2: `out` (a multiple of four long)
/// lane-interleaved.
///
/// # Safety
/// The CPU must have AVX2.
#[target_feature(enable = "avx2")]
pub(super) unsafe fn fill(s: &mut [[u64; LANES]; 4], out: &mut [u64]) {
    let mut v = load(s);
    for chunk in out.chunks_exact_mut(LANES) {
        let w = step(&mut v);
        // SAFETY: the chunk is four u64.
        unsafe { _mm256_storeu_si256(chunk.as_mut_ptr().cast(), w) }
    }
    store(&v, s);
}

/// The lanes' next `words.len()` words (a multiple of four, at most 2^16)
/// into `words`, and the ziggurat's fast path over them into `out`, as
/// [`fill`] followed by `super::ziggurat::fast`: the rejected words'
/// indices fill `rejected` from the front and their count is returned.
///
/// # Safety
/// The CPU must have AVX2.
#[target_feature(enable = "avx2")]
pub(super) unsafe fn fill_normals(
    s: &mut [[u64; LANES]; 4],
    t: &Tables,
    words: &mut [u64],
    out: &mut [f64],
    rejected: &mut [u16],
) -> usize {
    debug_assert!(words.len() == out.len() && words.len() <= rejected.len());
    let mut v = load(s);
    let layer = _mm256_set1_epi64x(0xff);
    let exponent = _mm256_set1_epi64x(0x4000_0000_0000_0000);
    let three = _mm256_set1_pd(3.0);
    let magnitude = _mm256_castsi256_pd(_mm256_set1_epi64x(i64::MAX));
    let mut count = 0;
    for (j, (wc, oc)) in words.chunks_exact_mut(LANES).zip(out.chunks_exact_mut(LANES)).enumerate() {
        let w = step(&mut v);
        let i = _mm256_and_si256(w, layer);
        // u = (w >> 12 with exponent 2^1) − 3, uniform on [−1, 1).
        let u =
            _mm256_sub_pd(_mm256_castsi256_pd(_mm256_or_si256(_mm256_srli_epi64::<12>(w), exponent)), three);
        // SAFETY: i ≤ 255, so x[i] and x[i + 1] lie in the table of 257.
        let (edge, next) = unsafe {
            (_mm256_i64gather_pd::<8>(t.x.as_ptr(), i), _mm256_i64gather_pd::<8>(t.x.as_ptr().add(1), i))
        };
        let x = _mm256_mul_pd(u, edge);
        let reject = _mm256_movemask_pd(_mm256_cmp_pd::<_CMP_GE_OQ>(_mm256_and_pd(x, magnitude), next));
        // SAFETY: the chunks are four u64 / four f64.
        unsafe {
            _mm256_storeu_si256(wc.as_mut_ptr().cast(), w);
            _mm256_storeu_pd(oc.as_mut_ptr(), x);
        }
        if reject != 0 {
            for l in 0..LANES {
                rejected[count] = (LANES * j + l) as u16;
                count += ((reject >> l) & 1) as usize;
            }
        }
    }
    store(&v, s);
    count
}
