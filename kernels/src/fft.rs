//! Cached real-FFT plans that map grid samples to transform samples and back.
//!
//! [`SpectralPlanner`] caches plans by length (like `realfft::RealFftPlanner`,
//! which it wraps). A [`ForwardTransform`] turns samples `f_k` on a
//! [`Grid1`] into `F(ν_m) ≈ h Σ_k f_k e^{−iν_m x_k}`, `ν_m = π m / L`,
//! `m = 0..=n/2`; an [`InverseTransform`] is the exact inverse
//! `f(x_k) = (1/2L) Σ_m F(ν_m) e^{iν_m x_k}` (Hermitian extension).
//! Both come as `process` (allocates its scratch) and
//! `process_with_scratch` twins; the input buffer is used as work space.

use crate::error::{check_len, from_realfft, Buffers};
use crate::{Complex64, Grid1, KernelError};
use realfft::{ComplexToReal, RealFftPlanner, RealToComplex};
use std::sync::Arc;

/// The forward transform's buffers, as errors name them.
pub(crate) const FORWARD: Buffers = Buffers {
    input: "realfft forward input",
    output: "realfft forward output",
    scratch: "realfft forward scratch",
};
/// The inverse transform's buffers, as errors name them.
pub(crate) const INVERSE: Buffers = Buffers {
    input: "realfft inverse input",
    output: "realfft inverse output",
    scratch: "realfft inverse scratch",
};

/// Plan cache for forward and inverse grid transforms.
pub struct SpectralPlanner {
    planner: RealFftPlanner<f64>,
}

impl Default for SpectralPlanner {
    fn default() -> Self {
        Self::new()
    }
}

impl std::fmt::Debug for SpectralPlanner {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("SpectralPlanner")
    }
}

impl SpectralPlanner {
    /// An empty planner.
    pub fn new() -> Self {
        Self { planner: RealFftPlanner::new() }
    }

    /// The forward transform for `grid` (cached by length).
    pub fn forward(&mut self, grid: Grid1) -> ForwardTransform {
        ForwardTransform { grid, plan: self.planner.plan_fft_forward(grid.n()) }
    }

    /// The inverse transform for `grid` (cached by length).
    pub fn inverse(&mut self, grid: Grid1) -> InverseTransform {
        InverseTransform { grid, plan: self.planner.plan_fft_inverse(grid.n()) }
    }
}

/// Grid samples → transform samples.
#[derive(Clone)]
pub struct ForwardTransform {
    grid: Grid1,
    plan: Arc<dyn RealToComplex<f64>>,
}

impl std::fmt::Debug for ForwardTransform {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "ForwardTransform(n = {})", self.grid.n())
    }
}

impl ForwardTransform {
    /// The grid this transform is for.
    pub fn grid(&self) -> Grid1 {
        self.grid
    }

    /// Length of the scratch buffer for [`Self::process_with_scratch`].
    pub fn scratch_len(&self) -> usize {
        self.plan.get_scratch_len()
    }

    /// Transform `input` (length `n`, destroyed) into `out` (length `n/2 + 1`).
    pub fn process(&self, input: &mut [f64], out: &mut [Complex64]) -> Result<(), KernelError> {
        let mut scratch = vec![Complex64::new(0.0, 0.0); self.scratch_len()];
        self.process_with_scratch(input, out, &mut scratch)
    }

    /// As [`Self::process`], with caller-provided scratch of
    /// [`Self::scratch_len`] elements.
    pub fn process_with_scratch(
        &self,
        input: &mut [f64],
        out: &mut [Complex64],
        scratch: &mut [Complex64],
    ) -> Result<(), KernelError> {
        check_len("forward input", self.grid.n(), input.len())?;
        check_len("forward output", self.grid.spectrum_len(), out.len())?;
        check_len("forward scratch", self.scratch_len(), scratch.len())?;
        self.plan.process_with_scratch(input, out, scratch).map_err(|e| from_realfft(&FORWARD, e))?;
        let h = self.grid.h();
        for (m, z) in out.iter_mut().enumerate() {
            *z *= if m % 2 == 0 { h } else { -h };
        }
        Ok(())
    }
}

/// Transform samples → grid samples.
#[derive(Clone)]
pub struct InverseTransform {
    grid: Grid1,
    plan: Arc<dyn ComplexToReal<f64>>,
}

impl std::fmt::Debug for InverseTransform {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "InverseTransform(n = {})", self.grid.n())
    }
}

impl InverseTransform {
    /// The grid this transform is for.
    pub fn grid(&self) -> Grid1 {
        self.grid
    }

    /// Length of the scratch buffer for [`Self::process_with_scratch`].
    pub fn scratch_len(&self) -> usize {
        self.plan.get_scratch_len()
    }

    /// Transform `input` (length `n/2 + 1`, destroyed) into grid samples
    /// `out` (length `n`). The imaginary parts of the `m = 0` and `m = n/2`
    /// samples are ignored (they vanish for a real function).
    pub fn process(&self, input: &mut [Complex64], out: &mut [f64]) -> Result<(), KernelError> {
        let mut scratch = vec![Complex64::new(0.0, 0.0); self.scratch_len()];
        self.process_with_scratch(input, out, &mut scratch)
    }

    /// As [`Self::process`], with caller-provided scratch.
    pub fn process_with_scratch(
        &self,
        input: &mut [Complex64],
        out: &mut [f64],
        scratch: &mut [Complex64],
    ) -> Result<(), KernelError> {
        check_len("inverse input", self.grid.spectrum_len(), input.len())?;
        check_len("inverse output", self.grid.n(), out.len())?;
        check_len("inverse scratch", self.scratch_len(), scratch.len())?;
        let scale = 0.5 / self.grid.half_width();
        for (m, z) in input.iter_mut().enumerate() {
            *z *= if m % 2 == 0 { scale } else { -scale };
        }
        let last = input.len() - 1;
        input[0].im = 0.0;
        input[last].im = 0.0;
        self.plan.process_with_scratch(input, out, scratch).map_err(|e| from_realfft(&INVERSE, e))?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::normal;

    #[test]
    fn forward_of_gaussian_is_its_characteristic_function() {
        let var: f64 = 1.7;
        let grid = Grid1::with_half_width(256, 12.0 * var.sqrt()).unwrap();
        let mut f: Vec<f64> = grid.points().iter().map(|&x| normal::pdf(x, var)).collect();
        let mut out = vec![Complex64::new(0.0, 0.0); grid.spectrum_len()];
        SpectralPlanner::new().forward(grid).process(&mut f, &mut out).unwrap();
        for (m, z) in out.iter().enumerate() {
            let nu = m as f64 * grid.frequency_step();
            assert!((z - normal::char_fn(nu, var)).norm() < 1e-14, "m = {m}: {z}");
        }
    }

    #[test]
    fn inverse_undoes_forward() {
        let grid = Grid1::with_half_width(96, 9.0).unwrap();
        let orig: Vec<f64> =
            grid.points().iter().map(|&x| (-(x - 0.3).powi(2)).exp() * (1.0 + x.sin())).collect();
        let mut work = orig.clone();
        let mut planner = SpectralPlanner::new();
        let mut spec = vec![Complex64::new(0.0, 0.0); grid.spectrum_len()];
        planner.forward(grid).process(&mut work, &mut spec).unwrap();
        let mut back = vec![0.0; grid.n()];
        planner.inverse(grid).process(&mut spec, &mut back).unwrap();
        for (a, b) in orig.iter().zip(&back) {
            assert!((a - b).abs() < 1e-14);
        }
    }

    #[test]
    fn length_errors_carry_sizes() {
        let grid = Grid1::new(8, 1.0).unwrap();
        let mut f = vec![0.0; 7];
        let mut out = vec![Complex64::new(0.0, 0.0); 5];
        let err = SpectralPlanner::new().forward(grid).process(&mut f, &mut out).unwrap_err();
        assert_eq!(err, KernelError::LengthMismatch { what: "forward input", expected: 8, got: 7 });
    }
}
