//! Uniform grids.

use crate::KernelError;

/// A grid of points in `R^n`, the common face of the 1-D grid now and of
/// the 2-D grids on the roadmap.
pub trait Grid {
    /// Dimension of the space.
    fn dim(&self) -> usize;
    /// Number of grid points.
    fn len(&self) -> usize;
    /// Whether the grid has no points (never true for a valid grid).
    fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// Volume element of one cell (the trapezoid weight of one point).
    fn cell_volume(&self) -> f64;
}

/// A centred uniform 1-D grid: `x_k = (k − n/2)·h`, `k = 0..n`, `n` even,
/// covering the periodic cell `[−L, L)` with `L = n·h/2`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Grid1 {
    n: usize,
    h: f64,
}

impl Grid1 {
    /// A grid of `n` points (even, ≥ 2) with spacing `h > 0`.
    pub fn new(n: usize, h: f64) -> Result<Self, KernelError> {
        if n < 2 || !n.is_multiple_of(2) {
            return Err(KernelError::OutOfRange {
                what: "grid points n",
                value: n as f64,
                range: "even and ≥ 2",
            });
        }
        if !(h.is_finite() && h > 0.0) {
            return Err(KernelError::OutOfRange { what: "grid spacing h", value: h, range: "(0, ∞)" });
        }
        Ok(Self { n, h })
    }

    /// A grid of `n` points whose periodic cell is `[−half_width, half_width)`.
    pub fn with_half_width(n: usize, half_width: f64) -> Result<Self, KernelError> {
        Self::new(n, 2.0 * half_width / n as f64)
    }

    /// Number of points.
    pub fn n(&self) -> usize {
        self.n
    }

    /// Spacing.
    pub fn h(&self) -> f64 {
        self.h
    }

    /// Half-width `L` of the periodic cell `[−L, L)`.
    pub fn half_width(&self) -> f64 {
        0.5 * self.n as f64 * self.h
    }

    /// The `k`-th point.
    pub fn x(&self, k: usize) -> f64 {
        (k as f64 - 0.5 * self.n as f64) * self.h
    }

    /// All points.
    pub fn points(&self) -> Vec<f64> {
        (0..self.n).map(|k| self.x(k)).collect()
    }

    /// Spacing of the transform samples, `π / L`.
    pub fn frequency_step(&self) -> f64 {
        std::f64::consts::PI / self.half_width()
    }

    /// Number of transform samples `n/2 + 1` (`m = 0..=n/2`).
    pub fn spectrum_len(&self) -> usize {
        self.n / 2 + 1
    }
}

impl Grid for Grid1 {
    fn dim(&self) -> usize {
        1
    }
    fn len(&self) -> usize {
        self.n
    }
    fn cell_volume(&self) -> f64 {
        self.h
    }
}
