//! The discrete algebraic Riccati equation and the LQ gain.

use crate::error::EtdeError;
use nalgebra::DMatrix;

/// Solve `P = Q + Aᵀ P A − Aᵀ P B (R + Bᵀ P B)⁻¹ Bᵀ P A` by the Riccati
/// recursion from `P = Q`, and return `(P, L)` with
/// `L = (R + Bᵀ P B)⁻¹ Bᵀ P A` (so `u = −L x`).
pub fn lq_gain(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
) -> Result<(DMatrix<f64>, DMatrix<f64>), EtdeError> {
    let mut p = q.clone();
    for _ in 0..100_000 {
        let btp = b.transpose() * &p;
        let s = r + &btp * b;
        let s_inv = s
            .clone()
            .try_inverse()
            .ok_or_else(|| EtdeError::Numerics("R + B'PB is singular in the Riccati iteration".into()))?;
        let l = &s_inv * &btp * a;
        let next = q + a.transpose() * &p * a - a.transpose() * p.clone() * b * &l;
        let next = (&next + next.transpose()) * 0.5;
        let diff = (&next - &p).abs().max();
        let scale = next.abs().max().max(1.0);
        p = next;
        if !diff.is_finite() {
            break;
        }
        if diff <= crate::tolerances::DARE_TOL * scale {
            let btp = b.transpose() * &p;
            let s_inv = (r + &btp * b)
                .try_inverse()
                .ok_or_else(|| EtdeError::Numerics("R + B'PB singular".into()))?;
            let l = s_inv * btp * a;
            return Ok((p, l));
        }
    }
    Err(EtdeError::Numerics(
        "the Riccati iteration for the LQ gain did not converge: (system.A, system.B) may not be stabilizable; \
         give the gain as system.L"
            .into(),
    ))
}
