//! Real FFTs of 2-D and 3-D arrays, with a planner that caches plans.
//!
//! Arrays are row-major with the last axis contiguous. The forward
//! transform is the raw DFT `F(k) = Σ_j f(j) e^{−2πi Σ_a k_a j_a / N_a}`
//! (no scaling), stored for `k_last = 0..=N_last/2` (the rest follows by
//! Hermitian symmetry); the inverse divides by `Π N_a`, so that
//! `inverse(forward(f)) = f`. The last axis goes through `realfft`, the
//! others through `rustfft` on gathered lines (blocks of lines at a time,
//! so the strided copies stay in cache). Both come as `process` (allocates
//! its scratch) and `process_with_scratch` twins.

use crate::error::{check_len, from_realfft};
use crate::fft::{FORWARD, INVERSE};
use crate::{Complex64, KernelError};
use realfft::{ComplexToReal, RealFftPlanner, RealToComplex};
use rustfft::{Fft, FftPlanner};
use std::collections::HashMap;
use std::sync::Arc;

/// Lines of a strided axis gathered per batch.
const BLOCK: usize = 16;

/// Plan cache for n-D real transforms (n = 2, 3).
pub struct FftnPlanner {
    real: RealFftPlanner<f64>,
    complex: FftPlanner<f64>,
    cache: HashMap<Vec<usize>, RealFftN>,
}

impl Default for FftnPlanner {
    fn default() -> Self {
        Self::new()
    }
}

impl std::fmt::Debug for FftnPlanner {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "FftnPlanner({} shapes)", self.cache.len())
    }
}

impl FftnPlanner {
    /// An empty planner.
    pub fn new() -> Self {
        Self { real: RealFftPlanner::new(), complex: FftPlanner::new(), cache: HashMap::new() }
    }

    /// The transform pair for `shape` (2 or 3 axes, each even and ≥ 2),
    /// cached by shape.
    pub fn plan(&mut self, shape: &[usize]) -> Result<RealFftN, KernelError> {
        if !(2..=3).contains(&shape.len()) {
            return Err(KernelError::LengthMismatch {
                what: "fftn axes (2 or 3)",
                expected: 2,
                got: shape.len(),
            });
        }
        if let Some(&bad) = shape.iter().find(|&&n| n < 2 || n % 2 != 0) {
            return Err(KernelError::LengthMismatch {
                what: "fftn axis length (even, ≥ 2)",
                expected: 2,
                got: bad,
            });
        }
        if let Some(p) = self.cache.get(shape) {
            return Ok(p.clone());
        }
        let last = shape[shape.len() - 1];
        let fwd = self.real.plan_fft_forward(last);
        let inv = self.real.plan_fft_inverse(last);
        let mut axes_f = Vec::new();
        let mut axes_i = Vec::new();
        for &n in &shape[..shape.len() - 1] {
            axes_f.push(self.complex.plan_fft_forward(n));
            axes_i.push(self.complex.plan_fft_inverse(n));
        }
        let p = RealFftN { shape: shape.to_vec(), fwd, inv, axes_f, axes_i };
        self.cache.insert(shape.to_vec(), p.clone());
        Ok(p)
    }
}

/// A forward/inverse pair of n-D real transforms of one shape.
#[derive(Clone)]
pub struct RealFftN {
    shape: Vec<usize>,
    fwd: Arc<dyn RealToComplex<f64>>,
    inv: Arc<dyn ComplexToReal<f64>>,
    axes_f: Vec<Arc<dyn Fft<f64>>>,
    axes_i: Vec<Arc<dyn Fft<f64>>>,
}

impl std::fmt::Debug for RealFftN {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "RealFftN({:?})", self.shape)
    }
}

impl RealFftN {
    /// The array shape.
    pub fn shape(&self) -> &[usize] {
        &self.shape
    }

    /// Number of real samples.
    pub fn real_len(&self) -> usize {
        self.shape.iter().product()
    }

    /// Number of complex spectrum samples (`… × (N_last/2 + 1)`).
    pub fn spectrum_len(&self) -> usize {
        let k = self.shape.len();
        self.shape[..k - 1].iter().product::<usize>() * (self.shape[k - 1] / 2 + 1)
    }

    /// The spectrum's shape.
    pub fn spectrum_shape(&self) -> Vec<usize> {
        let mut s = self.shape.clone();
        let k = s.len();
        s[k - 1] = s[k - 1] / 2 + 1;
        s
    }

    /// Scratch length for the `_with_scratch` twins.
    pub fn scratch_len(&self) -> usize {
        let mut m = self.fwd.get_scratch_len().max(self.inv.get_scratch_len());
        for p in self.axes_f.iter().chain(&self.axes_i) {
            m = m.max(p.get_inplace_scratch_len());
        }
        let lines: usize = self.shape.iter().copied().max().unwrap_or(0) * BLOCK;
        m + lines
    }

    /// Forward transform of `input` (destroyed) into `out`.
    pub fn forward(&self, input: &mut [f64], out: &mut [Complex64]) -> Result<(), KernelError> {
        let mut scratch = vec![Complex64::new(0.0, 0.0); self.scratch_len()];
        self.forward_with_scratch(input, out, &mut scratch)
    }

    /// Inverse transform of `input` (destroyed) into `out`.
    pub fn inverse(&self, input: &mut [Complex64], out: &mut [f64]) -> Result<(), KernelError> {
        let mut scratch = vec![Complex64::new(0.0, 0.0); self.scratch_len()];
        self.inverse_with_scratch(input, out, &mut scratch)
    }

    fn check(&self, real: usize, spec: usize, scratch: usize) -> Result<(), KernelError> {
        check_len("fftn real array", self.real_len(), real)?;
        check_len("fftn spectrum", self.spectrum_len(), spec)?;
        if scratch < self.scratch_len() {
            return Err(KernelError::LengthMismatch {
                what: "fftn scratch",
                expected: self.scratch_len(),
                got: scratch,
            });
        }
        Ok(())
    }

    /// As [`Self::forward`], with caller-provided scratch of at least
    /// [`Self::scratch_len`] elements.
    pub fn forward_with_scratch(
        &self,
        input: &mut [f64],
        out: &mut [Complex64],
        scratch: &mut [Complex64],
    ) -> Result<(), KernelError> {
        self.check(input.len(), out.len(), scratch.len())?;
        let k = self.shape.len();
        let (nl, ml) = (self.shape[k - 1], self.shape[k - 1] / 2 + 1);
        let s1 = self.fwd.get_scratch_len();
        for (row, o) in input.chunks_exact_mut(nl).zip(out.chunks_exact_mut(ml)) {
            self.fwd
                .process_with_scratch(row, o, &mut scratch[..s1])
                .map_err(|e| from_realfft(&FORWARD, e))?;
        }
        for axis in (0..k - 1).rev() {
            self.strided(out, axis, &self.axes_f[axis], scratch);
        }
        Ok(())
    }

    /// As [`Self::inverse`], with caller-provided scratch.
    pub fn inverse_with_scratch(
        &self,
        input: &mut [Complex64],
        out: &mut [f64],
        scratch: &mut [Complex64],
    ) -> Result<(), KernelError> {
        self.check(out.len(), input.len(), scratch.len())?;
        let k = self.shape.len();
        for axis in 0..k - 1 {
            self.strided(input, axis, &self.axes_i[axis], scratch);
        }
        let (nl, ml) = (self.shape[k - 1], self.shape[k - 1] / 2 + 1);
        let scale = 1.0 / self.real_len() as f64;
        let s1 = self.inv.get_scratch_len();
        for (row, o) in input.chunks_exact_mut(ml).zip(out.chunks_exact_mut(nl)) {
            row[0].im = 0.0;
            row[ml - 1].im = 0.0;
            self.inv
                .process_with_scratch(row, o, &mut scratch[..s1])
                .map_err(|e| from_realfft(&INVERSE, e))?;
            o.iter_mut().for_each(|v| *v *= scale);
        }
        Ok(())
    }

    /// Complex FFTs along `axis` of the spectrum array (in place).
    fn strided(
        &self,
        data: &mut [Complex64],
        axis: usize,
        plan: &Arc<dyn Fft<f64>>,
        scratch: &mut [Complex64],
    ) {
        let sshape = self.spectrum_shape();
        let n = sshape[axis];
        let inner: usize = sshape[axis + 1..].iter().product();
        let outer: usize = sshape[..axis].iter().product();
        let (lines, rest) = scratch.split_at_mut(n * BLOCK);
        let fft_scratch = &mut rest[..plan.get_inplace_scratch_len()];
        for o in 0..outer {
            let base = o * n * inner;
            let mut c0 = 0;
            while c0 < inner {
                let b = BLOCK.min(inner - c0);
                for i in 0..n {
                    let src = &data[base + i * inner + c0..base + i * inner + c0 + b];
                    for (c, v) in src.iter().enumerate() {
                        lines[c * n + i] = *v;
                    }
                }
                plan.process_with_scratch(&mut lines[..b * n], fft_scratch);
                for i in 0..n {
                    let dst = &mut data[base + i * inner + c0..base + i * inner + c0 + b];
                    for (c, v) in dst.iter_mut().enumerate() {
                        *v = lines[c * n + i];
                    }
                }
                c0 += b;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Direct O(N²) DFT of a real array, the slow obvious oracle.
    fn dft(shape: &[usize], f: &[f64]) -> Vec<Complex64> {
        let k = shape.len();
        let ml = shape[k - 1] / 2 + 1;
        let mut sshape = shape.to_vec();
        sshape[k - 1] = ml;
        let total: usize = sshape.iter().product();
        let idx = |mut i: usize, s: &[usize]| -> Vec<usize> {
            let mut v = vec![0; s.len()];
            for a in (0..s.len()).rev() {
                v[a] = i % s[a];
                i /= s[a];
            }
            v
        };
        (0..total)
            .map(|q| {
                let kk = idx(q, &sshape);
                let mut acc = Complex64::new(0.0, 0.0);
                for (p, &v) in f.iter().enumerate() {
                    let j = idx(p, shape);
                    let ph: f64 = (0..k).map(|a| (kk[a] * j[a]) as f64 / shape[a] as f64).sum::<f64>()
                        * -std::f64::consts::TAU;
                    acc += Complex64::new(ph.cos(), ph.sin()) * v;
                }
                acc
            })
            .collect()
    }

    #[test]
    fn matches_direct_dft_and_inverts() {
        let mut planner = FftnPlanner::new();
        for shape in [vec![6usize, 8], vec![4, 6, 10], vec![18, 4]] {
            let plan = planner.plan(&shape).unwrap();
            let n = plan.real_len();
            let f: Vec<f64> = (0..n).map(|i| ((i * 7919) % 97) as f64 / 97.0 - 0.3).collect();
            let want = dft(&shape, &f);
            let mut a = f.clone();
            let mut spec = vec![Complex64::new(0.0, 0.0); plan.spectrum_len()];
            plan.forward(&mut a, &mut spec).unwrap();
            let err = spec.iter().zip(&want).map(|(x, y)| (x - y).norm()).fold(0.0, f64::max);
            assert!(err < 1e-12 * n as f64, "{shape:?}: {err}");
            let mut back = vec![0.0; n];
            plan.inverse(&mut spec, &mut back).unwrap();
            let err = back.iter().zip(&f).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max);
            assert!(err < 1e-14, "{shape:?}: {err}");
        }
    }

    #[test]
    fn errors_carry_sizes() {
        let mut planner = FftnPlanner::new();
        assert!(planner.plan(&[5, 4]).is_err());
        assert!(planner.plan(&[4]).is_err());
        let plan = planner.plan(&[4, 4]).unwrap();
        let mut a = vec![0.0; 15];
        let mut s = vec![Complex64::new(0.0, 0.0); plan.spectrum_len()];
        match plan.forward(&mut a, &mut s) {
            Err(KernelError::LengthMismatch { expected, got, .. }) => assert_eq!((expected, got), (16, 15)),
            other => panic!("{other:?}"),
        }
    }
}
