//! The lattice's frame: `x = L u`, `u` on the integer lattice of a box of
//! `N_0 × … × N_{n−1}` cells centred at 0. The push by A is free when the
//! next frame is `A L` (the samples keep their values, their positions
//! move with the density); [`Frame::fit`] makes a new frame when the
//! pushed one no longer resolves the noise or no longer holds the density.

use super::params::GridParams;
use crate::engine::vector::VectorPlant;
use crate::error::EtdeError;
use nalgebra::DMatrix;

/// A lattice frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Frame {
    l: DMatrix<f64>,
    linv: DMatrix<f64>,
    det: f64,
    shape: Vec<usize>,
}

fn eig_min(m: &DMatrix<f64>) -> f64 {
    m.clone().symmetric_eigenvalues().iter().copied().fold(f64::INFINITY, f64::min)
}

impl Frame {
    fn new(l: DMatrix<f64>, shape: Vec<usize>) -> Result<Self, EtdeError> {
        let det = l.determinant().abs();
        let linv = l
            .clone()
            .try_inverse()
            .filter(|_| det > 0.0 && det.is_finite())
            .ok_or_else(|| EtdeError::Numerics("the grid frame became singular".into()))?;
        Ok(Self { l, linv, det, shape })
    }

    /// `L`.
    pub fn l(&self) -> &DMatrix<f64> {
        &self.l
    }

    /// `L⁻¹`.
    pub(crate) fn linv(&self) -> &DMatrix<f64> {
        &self.linv
    }

    /// `|det L|`: the x-volume of one cell.
    pub fn cell(&self) -> f64 {
        self.det
    }

    /// Cells per axis.
    pub fn shape(&self) -> &[usize] {
        &self.shape
    }

    /// Lattice points.
    pub fn points(&self) -> usize {
        self.shape.iter().product()
    }

    /// The frame after the push: `A L`.
    pub fn pushed(&self, a: &DMatrix<f64>, ainv: &DMatrix<f64>) -> Result<Self, EtdeError> {
        let det = self.det * a.determinant().abs();
        Ok(Self { l: a * &self.l, linv: &self.linv * ainv, det, shape: self.shape.clone() }).and_then(|f| {
            if det > 0.0 && det.is_finite() {
                Ok(f)
            } else {
                Err(EtdeError::Numerics("the pushed grid frame is singular".into()))
            }
        })
    }

    /// `L⁻¹ M L⁻ᵀ`: a covariance in lattice units.
    pub(crate) fn in_cells(&self, m: &DMatrix<f64>) -> DMatrix<f64> {
        &self.linv * m * self.linv.transpose()
    }

    /// Whether this frame serves the step from the density `hold`
    /// describes: after the push `A L` the noise spans at least
    /// `resolution` cells in every direction, and the box holds what
    /// `Hold::half_widths` asks.
    pub fn serves(
        &self,
        plant: &VectorPlant,
        ainv: &DMatrix<f64>,
        hold: &Hold,
        p: &GridParams,
        reach: i64,
    ) -> bool {
        let next = match self.pushed(plant.a(), ainv) {
            Ok(f) => f,
            Err(_) => return false,
        };
        let lmin = eig_min(&next.in_cells(plant.noise_cov()));
        if lmin.is_nan() || lmin < p.resolution * p.resolution {
            return false;
        }
        let half = hold.half_widths(&self.linv, ainv, plant, p, reach);
        half.iter().zip(&self.shape).all(|(&h, &k)| h <= (k / 2) as f64)
    }

    /// A frame for the density `hold` describes, made to serve up to
    /// `ahead` steps: for k = 1, 2, … the spacing resolves the noise as
    /// pushed k times (`resolution / slack` cells) and the box holds the
    /// density's growth over k steps (`cov + Σ_{j≤k} A⁻ʲ Σw A⁻ʲᵀ` in the
    /// frame's own cells); the largest k whose lattice stays within
    /// `lookahead` times the one-step lattice wins (a refit costs a
    /// stencil per point, far more than a step). Axes along the principal
    /// axes of what the box holds (it fits rotated and correlated
    /// densities) and then turned by `orient` (a refit turns them so that
    /// old cells per new cell are upper triangular, which makes the
    /// resampling separable), half-widths `1/slack` times
    /// `Hold::half_widths`.
    pub fn fit(
        plant: &VectorPlant,
        ainv: &DMatrix<f64>,
        hold: &Hold,
        p: &GridParams,
        reach: i64,
        ahead: usize,
        orient: &dyn Fn(DMatrix<f64>) -> DMatrix<f64>,
    ) -> Result<Self, EtdeError> {
        let n = plant.n();
        let pulled1 = ainv * plant.noise_cov() * ainv.transpose();
        let mut sig2 = eig_min(plant.noise_cov());
        let mut apow = DMatrix::identity(n, n);
        let mut extra = DMatrix::zeros(n, n);
        let mut best: Option<(Vec<usize>, DMatrix<f64>)> = None;
        let mut first = 0.0;
        for k in 1..=ahead.max(1) {
            apow = &apow * ainv;
            let pk = &apow * plant.noise_cov() * apow.transpose();
            sig2 = sig2.min(eig_min(&pk));
            if k >= 2 {
                extra += &pk;
            }
            let ell = p.slack * sig2.sqrt() / p.resolution;
            let held = Hold { cov: &hold.cov + &extra, weight: hold.weight, gauss: &hold.gauss + &extra };
            let m = &held.cov + &pulled1;
            let m = (&m + m.transpose()) * 0.5;
            let v = orient(m.symmetric_eigen().eigenvectors * ell);
            let Some(linv) = v.clone().try_inverse() else { break };
            let half = held.half_widths(&linv, ainv, plant, p, reach);
            let mut shape = Vec::with_capacity(n);
            for h in half {
                let h = h / p.slack + 1.0;
                if !(h.is_finite() && h < 1e6) {
                    shape.clear();
                    break;
                }
                shape.push(etde_kernels::next_smooth(2 * h.ceil() as usize));
            }
            if shape.len() != n {
                break;
            }
            let total: f64 = shape.iter().map(|&k| k as f64).product();
            if k == 1 {
                first = total;
                if total > p.max_points as f64 {
                    return Err(EtdeError::Numerics(format!(
                        "the order-n grid would need {shape:?} = {total:e} points (more than {}): the density is too wide \
                         or too stretched against the noise; use numerics.method = \"quadrature\" or \"particles\"",
                        p.max_points
                    )));
                }
            } else if total > p.lookahead * first || total > p.max_points as f64 {
                break;
            }
            best = Some((shape, v));
        }
        let (shape, v) = best.ok_or_else(|| {
            EtdeError::Numerics(
                "the order-n grid cannot fit the density (its frame would be singular or unbounded): \
                 use numerics.method = \"quadrature\""
                    .into(),
            )
        })?;
        Self::new(v, shape)
    }
}

/// What a box must hold at a step: the density's covariance, and its exact
/// Gaussian part `g N(0, Q)` (the untruncated remainder, whose tails can
/// be wider than the covariance says when `g` is small and `Q` large).
#[derive(Debug, Clone)]
pub struct Hold {
    /// `Cov φ_d`.
    pub cov: DMatrix<f64>,
    /// `g_d`.
    pub weight: f64,
    /// `Q_{d+1}`.
    pub gauss: DMatrix<f64>,
}

impl Hold {
    /// Half-widths (cells, in the frame `L⁻¹`) that hold `cover` standard
    /// deviations of `cov + A⁻¹ Σw A⁻ᵀ` (the pushed density and its noise, in
    /// the pushed frame), the Gaussian part `g N(0, Q + A⁻¹ Σw A⁻ᵀ)` down to
    /// `g · exp(−r²/2σ²) = exp(−cover²/2)`, plus the stencil.
    pub(crate) fn half_widths(
        &self,
        linv: &DMatrix<f64>,
        ainv: &DMatrix<f64>,
        plant: &VectorPlant,
        p: &GridParams,
        reach: i64,
    ) -> Vec<f64> {
        let pulled = ainv * plant.noise_cov() * ainv.transpose();
        let cells = |m: &DMatrix<f64>| linv * m * linv.transpose();
        let a = cells(&(&self.cov + &pulled));
        let b = cells(&(&self.gauss + &pulled));
        // g exp(−r²/2σ²) = exp(−cover²/2), the covariance criterion's level.
        let k2 = (p.cover * p.cover + 2.0 * self.weight.max(f64::MIN_POSITIVE).ln()).max(0.0);
        (0..linv.nrows())
            .map(|i| {
                let r2 = (p.cover * p.cover * a[(i, i)]).max(k2 * b[(i, i)]);
                r2.max(0.0).sqrt() + reach as f64 + 1.0
            })
            .collect()
    }
}

/// `M = R Q` with `R` upper triangular and `Q` orthogonal (via QR of the
/// flipped transpose).
pub(super) fn rq(m: &DMatrix<f64>) -> (DMatrix<f64>, DMatrix<f64>) {
    let n = m.nrows();
    let p = DMatrix::from_fn(n, n, |i, j| if i + j == n - 1 { 1.0 } else { 0.0 });
    let x = &p * m.transpose() * &p;
    let qr = x.qr();
    let (q1, r1) = (qr.q(), qr.r());
    (&p * r1.transpose() * &p, &p * q1.transpose() * &p)
}
