//! A kept density `φ_d` from either deterministic engine, with what the
//! outputs need of it: moments, values, 2-D marginals and the rearranged
//! radial CDF.

use super::grid::GridDensity;
use super::mixture::Mixture;
use super::plant::VectorPlant;
use crate::error::EtdeError;
use nalgebra::DMatrix;

/// A CDF and its error estimate.
pub type CdfWithError = (Vec<f64>, Vec<f64>);

/// `φ_d` as the quadrature engine's mixture or the grid engine's lattice.
#[derive(Debug, Clone)]
#[non_exhaustive]
pub enum KeptDensity {
    /// Exact Gaussian mixture (quadrature engine).
    Mixture(Box<Mixture>),
    /// Lattice in a fitted frame (grid engine).
    Grid(Box<GridDensity>),
}

impl KeptDensity {
    /// The plant.
    pub fn plant(&self) -> &VectorPlant {
        match self {
            Self::Mixture(m) => m.plant(),
            Self::Grid(g) => g.plant(),
        }
    }

    /// Work of evaluating this density at `points` points (mixture
    /// components per point; a lattice's interpolation stencil).
    pub(crate) fn evaluation_work(&self, points: usize) -> f64 {
        match self {
            Self::Mixture(m) => m.components() as f64 * points as f64,
            Self::Grid(g) => g.stencil_points() as f64 * points as f64,
        }
    }

    /// Mean and covariance.
    pub fn moments(&self) -> (Vec<f64>, DMatrix<f64>) {
        match self {
            Self::Mixture(m) => m.moments(),
            Self::Grid(g) => g.moments(),
        }
    }

    /// Values at points (n per point).
    pub fn density(&self, xs: &[f64]) -> Vec<f64> {
        match self {
            Self::Mixture(m) => m.density(xs),
            Self::Grid(g) => g.density(xs),
        }
    }

    /// The 2-D marginal on axes `(a, b)` at `xs × ys` (row-major).
    pub(crate) fn marginal2(&self, a: usize, b: usize, xs: &[f64], ys: &[f64]) -> Vec<f64> {
        match self {
            Self::Mixture(m) => m.marginal2(a, b, xs, ys),
            Self::Grid(g) => g.marginal2(a, b, xs, ys),
        }
    }

    /// `F*(r)` of the symmetric decreasing rearrangement at `radius` and
    /// its error estimate (the change from a lattice half as fine per axis), or
    /// `None` where not available (the mixture for n = 3: it has no
    /// lattice, and one fine enough costs D × nodes per point).
    pub(crate) fn rearranged_cdf(&self, radius: &[f64]) -> Result<Option<CdfWithError>, EtdeError> {
        let (fine, coarse) = match self {
            Self::Mixture(m) if m.plant().n() == 2 => {
                let (mean, cov) = m.moments();
                (
                    mixture_rearranged(m, &mean, &cov, radius, 241),
                    mixture_rearranged(m, &mean, &cov, radius, 121),
                )
            }
            Self::Mixture(_) => return Ok(None),
            // Lattices 4× (2-D) or 2× (3-D) finer than the frame's against
            // half that; the sorted-cell error oscillates with r, so the
            // estimate takes the largest change over neighbouring radii.
            Self::Grid(g) => {
                let up = if g.plant().n() == 2 { 4.0 } else { 2.0 };
                let (fine, coarse) = (g.rearranged_cdf(radius, up), g.rearranged_cdf(radius, up / 2.0));
                let diff: Vec<f64> = fine.iter().zip(&coarse).map(|(a, b)| (a - b).abs()).collect();
                let tail = (1.0 - fine.last().copied().unwrap_or(1.0)).abs();
                let err = (0..diff.len())
                    .map(|k| {
                        crate::reduce::max_nan(
                            diff[k.saturating_sub(1)..(k + 2).min(diff.len())].iter().copied(),
                        ) + tail
                    })
                    .collect();
                return Ok(Some((fine, err)));
            }
        };
        let err = fine.iter().zip(&coarse).map(|(a, b)| (a - b).abs()).collect();
        Ok(Some((fine, err)))
    }
}

/// `F*(r)` of a 2-D mixture: the density on a `k × k` grid over mean ± 7σ
/// per axis, cells sorted by value, cumulative mass against cumulative
/// area πr² (linear in between).
fn mixture_rearranged(m: &Mixture, mean: &[f64], cov: &DMatrix<f64>, radius: &[f64], k: usize) -> Vec<f64> {
    let axis = |i: usize| -> Vec<f64> {
        let half = 7.0 * cov[(i, i)].sqrt();
        (0..k).map(|j| mean[i] - half + 2.0 * half * j as f64 / (k - 1) as f64).collect()
    };
    let (x, y) = (axis(0), axis(1));
    let cell = (x[1] - x[0]) * (y[1] - y[0]);
    let mut v = m.marginal2(0, 1, &x, &y);
    v.sort_by(|a, b| b.total_cmp(a));
    let mut out = Vec::with_capacity(radius.len());
    let (mut mass, mut area, mut i) = (0.0, 0.0, 0usize);
    for &r in radius {
        let target = std::f64::consts::PI * r * r;
        while i < v.len() && area + cell <= target {
            mass += v[i] * cell;
            area += cell;
            i += 1;
        }
        let part = if i < v.len() { v[i] * (target - area).max(0.0) } else { 0.0 };
        out.push((mass + part).min(1.0));
    }
    out
}
