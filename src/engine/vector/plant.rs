//! A plant of order n for density evolution: `A` (any real n×n), `Σw`
//! (symmetric positive definite) and the trigger weight `W` (symmetric
//! positive definite; the event fires when `xᵀWx > Δ²`, `W = I` is the
//! paper's Euclidean ball).

use crate::error::{invalid, EtdeError};
use crate::tolerances::{DEFINITE_MIN_RATIO, SYMMETRY_TOL};
use nalgebra::DMatrix;

/// Largest order on the quadrature engine (particles take any n).
pub(crate) const MAX_QUADRATURE_ORDER: usize = 3;
/// Largest order at all.
pub(crate) const MAX_ORDER: usize = 64;

/// A validated plant of order n.
#[derive(Debug, Clone, PartialEq)]
pub struct VectorPlant {
    a: DMatrix<f64>,
    noise_cov: DMatrix<f64>,
    weight: DMatrix<f64>,
    rho: f64,
}

/// Check that `m` is symmetric positive definite; `key` names it.
pub(crate) fn check_spd(m: &DMatrix<f64>, key: &str) -> Result<(), EtdeError> {
    let scale = m.abs().max().max(f64::MIN_POSITIVE);
    if !m.is_square() {
        return Err(invalid(key, format!("a {}×{} matrix", m.nrows(), m.ncols()), "a square matrix"));
    }
    if let Some(x) = m.iter().find(|x| !x.is_finite()) {
        return Err(invalid(key, x, "finite entries"));
    }
    if (m - m.transpose()).abs().max() > SYMMETRY_TOL * scale {
        return Err(invalid(key, "not symmetric", "a symmetric positive definite matrix"));
    }
    let eig = m.clone().symmetric_eigenvalues();
    let min = eig.iter().copied().fold(f64::INFINITY, f64::min);
    let max = crate::reduce::max_nan(eig.iter().copied());
    if !(min > 0.0 && min > DEFINITE_MIN_RATIO * max) || m.clone().cholesky().is_none() {
        return Err(invalid(
            key,
            format!("a matrix with smallest eigenvalue {min:e}"),
            "a symmetric positive definite matrix (all eigenvalues > 0)",
        ));
    }
    Ok(())
}

impl VectorPlant {
    /// Validate `A` (square, finite), `Σw` and `W` (SPD, same size);
    /// `table` names the keys in errors (`system`, `systems[2]`).
    pub fn new(
        a: DMatrix<f64>,
        noise_cov: DMatrix<f64>,
        weight: Option<DMatrix<f64>>,
        table: &str,
    ) -> Result<Self, EtdeError> {
        let n = a.nrows();
        if !a.is_square() || n == 0 {
            return Err(invalid(
                &format!("{table}.A"),
                format!("a {}×{} matrix", a.nrows(), a.ncols()),
                "a square matrix",
            ));
        }
        if n > MAX_ORDER {
            return Err(invalid(
                &format!("{table}.A"),
                format!("{n}×{n}"),
                &format!("an order of at most {MAX_ORDER}"),
            ));
        }
        if let Some(x) = a.iter().find(|x| !x.is_finite()) {
            return Err(invalid(&format!("{table}.A"), x, "finite entries"));
        }
        let same = |m: &DMatrix<f64>, key: &str| -> Result<(), EtdeError> {
            if m.nrows() != n || m.ncols() != n {
                return Err(invalid(
                    &format!("{table}.{key}"),
                    format!("a {}×{} matrix", m.nrows(), m.ncols()),
                    &format!("the size of A ({n}×{n})"),
                ));
            }
            check_spd(m, &format!("{table}.{key}"))
        };
        same(&noise_cov, "noise_cov")?;
        let weight = weight.unwrap_or_else(|| DMatrix::identity(n, n));
        same(&weight, "trigger_weight")?;
        let rho = spectral_radius(&a);
        if !rho.is_finite() {
            return Err(invalid(
                &format!("{table}.A"),
                "(eigenvalues not finite)",
                "a matrix with finite eigenvalues",
            ));
        }
        Ok(Self { a, noise_cov, weight, rho })
    }

    /// The order n.
    pub fn n(&self) -> usize {
        self.a.nrows()
    }

    /// `A`.
    pub fn a(&self) -> &DMatrix<f64> {
        &self.a
    }

    /// `Σw`.
    pub fn noise_cov(&self) -> &DMatrix<f64> {
        &self.noise_cov
    }

    /// `W`.
    pub fn weight(&self) -> &DMatrix<f64> {
        &self.weight
    }

    /// The noise's smallest standard deviation, `√λ_min(Σw)`.
    pub(crate) fn noise_sigma_min(&self) -> f64 {
        self.noise_cov.clone().symmetric_eigenvalues().iter().copied().fold(f64::INFINITY, f64::min).sqrt()
    }

    /// `ρ(A)`, the spectral radius.
    pub fn spectral_radius(&self) -> f64 {
        self.rho
    }

    /// `‖A‖₂`, the largest singular value (`= ρ(A)` for normal A).
    pub fn norm2(&self) -> f64 {
        crate::reduce::max_nan(self.a.clone().singular_values().iter().copied())
    }

    /// `m_d = ‖A‖₂² m_{d−1} + tr Σw`, `m_0 = tr Σw`, `d = 0..=horizon`: a
    /// bound on `E‖x‖²` under `φ_d` (hence on `tr Cov φ_d`) for any A when W = I. The
    /// filter only lowers the weight outside a centred ball, so it never
    /// raises `E‖x‖²`; the push raises it by at most `‖A‖₂²`. With ρ(A) in
    /// place of ‖A‖₂ (Lemma 4, `Self::bound_traces`) the bound can fail
    /// for non-normal A.
    pub fn norm_bound_traces(&self, horizon: usize) -> Vec<f64> {
        let t = self.noise_cov.trace();
        let r2 = self.norm2().powi(2);
        let mut v = vec![t];
        for _ in 0..horizon {
            let next = r2 * v[v.len() - 1] + t;
            v.push(next);
        }
        v
    }

    /// `tr P̂_d`, `d = 0..=horizon`, of the majorizing system
    /// `P̂_d = ρ(A)² P̂_{d−1} + Σw`, `P̂_0 = Σw` (Lemma 4's bound on
    /// `tr Cov φ_d`; it holds for normal A, not always otherwise: see
    /// [`Self::norm_bound_traces`]).
    pub(crate) fn bound_traces(&self, horizon: usize) -> Vec<f64> {
        let t = self.noise_cov.trace();
        let r2 = self.rho * self.rho;
        let mut v = Vec::with_capacity(horizon + 1);
        let mut p = t;
        v.push(p);
        for _ in 0..horizon {
            p = r2 * p + t;
            v.push(p);
        }
        v
    }
}

/// The spectral radius of a square matrix (largest eigenvalue modulus).
pub fn spectral_radius(a: &DMatrix<f64>) -> f64 {
    if a.nrows() == 1 {
        return a[(0, 0)].abs();
    }
    crate::reduce::max_nan(a.complex_eigenvalues().iter().map(|z| z.norm()))
}
