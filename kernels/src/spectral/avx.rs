//! The AVX forms of the two hot kernels: the same operations as the
//! portable code, in the same order for every output (no fused
//! multiply-adds), on four lanes, so the bits are the portable code's.
//!
//! * [`interpolate`]: lanes are nodes; each node's recurrence and sum run
//!   across the modes in registers, four vectors (16 nodes) at a time so
//!   that their latency chains overlap.
//! * [`quadrature_transform`]: lanes are nodes for the recurrence (four
//!   modes per block kept in registers), then a 4 × 4 transpose makes the
//!   lanes modes, and each mode's sum runs over the nodes in order.

use super::{Rotations, RESYNC};
use crate::Complex64;
use std::arch::x86_64::{
    __m256d, _mm256_add_pd, _mm256_loadu_pd, _mm256_mul_pd, _mm256_permute2f128_pd, _mm256_set1_pd,
    _mm256_setzero_pd, _mm256_storeu_pd, _mm256_sub_pd, _mm256_unpackhi_pd, _mm256_unpacklo_pd,
};

/// One rotation step `(a, b) · (c, s)`: `(a c − b s, a s + b c)`, as the
/// portable `rotate` writes it.
#[inline(always)]
fn rot_step(a: __m256d, b: __m256d, c: __m256d, s: __m256d) -> (__m256d, __m256d) {
    // SAFETY: only called from functions compiled with AVX enabled.
    unsafe {
        (
            _mm256_sub_pd(_mm256_mul_pd(a, c), _mm256_mul_pd(b, s)),
            _mm256_add_pd(_mm256_mul_pd(a, s), _mm256_mul_pd(b, c)),
        )
    }
}

/// Nodes per vector.
const L: usize = 4;
/// Vectors of nodes [`interpolate`] runs side by side.
const V: usize = 4;

/// The sum of `super::interpolate_body` for the first `L·V·⌊q/(L·V)⌋` of
/// the `q = out.len()` nodes from node `from` on; returns how many it did
/// (the caller does the rest).
///
/// # Safety
/// The CPU must have AVX.
#[target_feature(enable = "avx")]
pub(super) unsafe fn interpolate(
    spectrum: &[Complex64],
    rot: &Rotations,
    from: usize,
    out: &mut [f64],
) -> usize {
    let w = L * V;
    let done = out.len() / w * w;
    let base = _mm256_set1_pd(0.5 * spectrum[0].re);
    for k0 in (0..done).step_by(w) {
        let (mut zr, mut zi) = ([_mm256_setzero_pd(); V], [_mm256_setzero_pd(); V]);
        let (mut c, mut s) = ([_mm256_setzero_pd(); V], [_mm256_setzero_pd(); V]);
        let mut acc = [base; V];
        for v in 0..V {
            // SAFETY: from + k0 + L·v + L ≤ from + done ≤ the node count.
            unsafe {
                c[v] = _mm256_loadu_pd(rot.cr.as_ptr().add(from + k0 + L * v));
                s[v] = _mm256_loadu_pd(rot.ci.as_ptr().add(from + k0 + L * v));
            }
        }
        for (m, f) in spectrum.iter().enumerate().skip(1) {
            if (m - 1) % RESYNC == 0 {
                let (sr, si) = &rot.seeds[(m - 1) / RESYNC];
                for v in 0..V {
                    // SAFETY: from + k0 + L·v + L ≤ from + done ≤ the node count.
                    unsafe {
                        zr[v] = _mm256_loadu_pd(sr.as_ptr().add(from + k0 + L * v));
                        zi[v] = _mm256_loadu_pd(si.as_ptr().add(from + k0 + L * v));
                    }
                }
            } else {
                for v in 0..V {
                    (zr[v], zi[v]) = rot_step(zr[v], zi[v], c[v], s[v]);
                }
            }
            let (fr, fi) = (_mm256_set1_pd(f.re), _mm256_set1_pd(f.im));
            for v in 0..V {
                acc[v] =
                    _mm256_add_pd(acc[v], _mm256_sub_pd(_mm256_mul_pd(fr, zr[v]), _mm256_mul_pd(fi, zi[v])));
            }
        }
        for (v, a) in acc.iter().enumerate() {
            // SAFETY: k0 + L·v + L ≤ done ≤ out.len().
            unsafe { _mm256_storeu_pd(out.as_mut_ptr().add(k0 + L * v), *a) };
        }
    }
    done
}

/// `super::quadrature_transform_body`, bit for bit (the modes from the
/// re-seed `seed0` on).
///
/// # Safety
/// The CPU must have AVX.
#[target_feature(enable = "avx")]
pub(super) unsafe fn quadrature_transform(rot: &Rotations, seed0: usize, cs: &[f64], out: &mut [Complex64]) {
    let q = cs.len();
    let q4 = q / L * L;
    let (cr, ci) = (&rot.cr, &rot.ci);
    // e^{−i m x_k} of the block's last mode (carries the recurrence).
    let (mut lr, mut li) = (vec![0.0; q], vec![0.0; q]);
    let full = out.len() / L * L;
    for m0 in (0..full).step_by(L) {
        let seeded = m0 % RESYNC == 0;
        if seeded {
            let (sr, si) = &rot.seeds[seed0 + m0 / RESYNC];
            lr.copy_from_slice(sr);
            li.copy_from_slice(si);
        }
        let (mut acc_r, mut acc_i) = (_mm256_setzero_pd(), _mm256_setzero_pd());
        for k in (0..q4).step_by(L) {
            // SAFETY: k + L ≤ q4 ≤ every slice's length.
            unsafe {
                let (c, s) = (_mm256_loadu_pd(cr.as_ptr().add(k)), _mm256_loadu_pd(ci.as_ptr().add(k)));
                let (mut a, mut b) =
                    (_mm256_loadu_pd(lr.as_ptr().add(k)), _mm256_loadu_pd(li.as_ptr().add(k)));
                if !seeded {
                    (a, b) = rot_step(a, b, c, s);
                }
                let (r0, i0) = (a, b);
                let (r1, i1) = rot_step(r0, i0, c, s);
                let (r2, i2) = rot_step(r1, i1, c, s);
                let (r3, i3) = rot_step(r2, i2, c, s);
                _mm256_storeu_pd(lr.as_mut_ptr().add(k), r3);
                _mm256_storeu_pd(li.as_mut_ptr().add(k), i3);
                let nr = transpose(r0, r1, r2, r3);
                let ni = transpose(i0, i1, i2, i3);
                for n in 0..L {
                    let w = _mm256_set1_pd(cs[k + n]);
                    acc_r = _mm256_add_pd(acc_r, _mm256_mul_pd(w, nr[n]));
                    acc_i = _mm256_add_pd(acc_i, _mm256_mul_pd(w, ni[n]));
                }
            }
        }
        let (mut re, mut im) = ([0.0; L], [0.0; L]);
        // SAFETY: re and im hold L = 4 values.
        unsafe {
            _mm256_storeu_pd(re.as_mut_ptr(), acc_r);
            _mm256_storeu_pd(im.as_mut_ptr(), acc_i);
        }
        for k in q4..q {
            let (mut a, mut b) = (lr[k], li[k]);
            for j in 0..L {
                if j > 0 || !seeded {
                    (a, b) = (a * cr[k] - b * ci[k], a * ci[k] + b * cr[k]);
                }
                re[j] += cs[k] * a;
                im[j] += cs[k] * b;
            }
            (lr[k], li[k]) = (a, b);
        }
        for j in 0..L {
            out[m0 + j] = Complex64::new(re[j], im[j]);
        }
    }
    for (m, o) in out.iter_mut().enumerate().skip(full) {
        if m % RESYNC == 0 {
            let (sr, si) = &rot.seeds[seed0 + m / RESYNC];
            lr.copy_from_slice(sr);
            li.copy_from_slice(si);
        } else {
            super::rotate(&mut lr, &mut li, cr, ci);
        }
        let (mut re, mut im) = (0.0, 0.0);
        for k in 0..q {
            re += cs[k] * lr[k];
            im += cs[k] * li[k];
        }
        *o = Complex64::new(re, im);
    }
}

/// `super::interpolate_even_body` compiled for AVX (lane-wise operations:
/// the same bits).
///
/// # Safety
/// The CPU must have AVX.
#[target_feature(enable = "avx")]
pub(super) unsafe fn interpolate_even(
    rot: &Rotations,
    spectra: &[&[Complex64]],
    modes: usize,
    outs: &mut [Vec<f64>],
) {
    super::interpolate_even_body(rot, spectra, modes, outs);
}

/// `super::cosine_transform_body` compiled for AVX (lane-wise operations:
/// the same bits).
///
/// # Safety
/// The CPU must have AVX.
#[target_feature(enable = "avx")]
pub(super) unsafe fn cosine_transform(rot: &Rotations, cs: &[Vec<f64>], len: usize, outs: &mut [Vec<f64>]) {
    super::cosine_transform_body(rot, cs, len, outs);
}

/// Rows `r_j` (mode `j`, lanes nodes) to columns (node `n`, lanes modes).
#[inline(always)]
fn transpose(r0: __m256d, r1: __m256d, r2: __m256d, r3: __m256d) -> [__m256d; 4] {
    // SAFETY: only called from functions compiled with AVX enabled.
    unsafe {
        let t0 = _mm256_unpacklo_pd(r0, r1);
        let t1 = _mm256_unpackhi_pd(r0, r1);
        let t2 = _mm256_unpacklo_pd(r2, r3);
        let t3 = _mm256_unpackhi_pd(r2, r3);
        [
            _mm256_permute2f128_pd(t0, t2, 0x20),
            _mm256_permute2f128_pd(t1, t3, 0x20),
            _mm256_permute2f128_pd(t0, t2, 0x31),
            _mm256_permute2f128_pd(t1, t3, 0x31),
        ]
    }
}
