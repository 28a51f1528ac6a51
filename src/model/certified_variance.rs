//! The certified variance bound: how large the expected variance can be
//! in the real network where the certificate holds
//! (`docs/certificate.md`, §2a, has the proof).
//!
//! With `c = 1 − s_worst` and `P ≻ 0` the solution of
//! `P = c AᵀPA + I` (it exists exactly when `c ρ(A)² < 1`, the
//! certificate's condition), the long-run mean of `E‖e_k‖²` over any
//! horizon from any start is at most
//!
//! ```text
//! B = s_worst λ_max(AᵀPA) Δ_e² m + tr(P Σw),
//! Δ_e = Δ_max / √λ_min(W),   m = P(|N(0, λ_max(Σw))| ≤ Δ_e)
//! ```
//!
//! (`W` the trigger weight, an event when `eᵀWe > Δ_d²`; `W = I` is the
//! ball `‖e‖ > Δ_d`, and `m ≤ 1` because the error at a check is a
//! Gaussian draw around a point fixed by the past.)
//!
//! For `n = 1`: `B = (s_worst A² Δ_max² m + Σw) / (1 − (1 − s_worst) A²)`.

use nalgebra::DMatrix;

/// The certified bound of one loop and its rounding error.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CertifiedVariance {
    /// `B`, its rounding error estimate added.
    pub value: f64,
    /// Rounding error estimate of `value`: the solved `P`'s residual
    /// `‖R‖₂` bounds its relative error in the Loewner order for any `A`
    /// (`|P̃ − P| ⪯ ‖R‖ P`), plus the last sums' rounding.
    pub error: f64,
}

/// The loop's data the bound needs.
#[derive(Debug, Clone, Copy)]
pub struct BoundInputs<'a> {
    /// `A` (n × n).
    pub a: &'a DMatrix<f64>,
    /// `Σw` (n × n).
    pub noise_cov: &'a DMatrix<f64>,
    /// `Δ_max`, the largest threshold.
    pub delta_max: f64,
    /// `λ_min(W)` of the trigger weight (1 for the ball).
    pub weight_min: f64,
    /// `s_worst`.
    pub worst: f64,
}

/// `B` where `(1 − s_worst) ρ(A)² < 1`; `None` where the certificate does
/// not hold (no such `P`), or `Δ_max` is not finite.
pub fn certified_variance(inp: &BoundInputs<'_>) -> Option<CertifiedVariance> {
    let n = inp.a.nrows();
    let c = 1.0 - inp.worst;
    let rho = crate::engine::vector::plant::spectral_radius(inp.a);
    let r = c * rho * rho;
    if !(r < 1.0 && inp.delta_max.is_finite() && inp.delta_max >= 0.0 && inp.weight_min > 0.0) {
        return None;
    }
    // Inside the trigger's ellipse ‖e‖ ≤ Δ_e.
    let delta = inp.delta_max / inp.weight_min.sqrt();
    // vec(AᵀPA) = (Aᵀ ⊗ Aᵀ) vec(P) (column-major vec).
    let at = inp.a.transpose();
    let k = at.kronecker(&at);
    // I − c K written as (I − K) + s K: exact where s_worst is tiny and
    // ρ(A) near 1 (1 − c A² = s A² + 1 − A², no cancellation in c).
    let lhs = (DMatrix::<f64>::identity(n * n, n * n) - &k) + k * inp.worst;
    let rhs = DMatrix::<f64>::identity(n, n).reshape_generic(nalgebra::Dyn(n * n), nalgebra::Dyn(1));
    let vec_p = lhs.lu().solve(&rhs)?;
    let p = vec_p.reshape_generic(nalgebra::Dyn(n), nalgebra::Dyn(n));
    let p = (&p + p.transpose()) * 0.5;
    // The computed P̃ solves P̃ = c AᵀP̃A + I + R exactly, with R its
    // residual; P̃ − P = Σ_j c^j (Aᵀ)^j R A^j, so −‖R‖ P ⪯ P̃ − P ⪯ ‖R‖ P
    // (any A) and B ≤ B(P̃) / (1 − ‖R‖).
    let resid = &p - (&at * &p * inp.a) * c - DMatrix::<f64>::identity(n, n);
    let resid = (&resid + resid.transpose()) * 0.5;
    let r_norm = resid.symmetric_eigenvalues().amax();
    if r_norm >= 0.5 {
        return None;
    }
    let apa = &at * &p * inp.a;
    let apa = (&apa + apa.transpose()) * 0.5;
    let lam = apa.symmetric_eigenvalues().max();
    let noise_top = inp.noise_cov.clone().symmetric_eigenvalues().max();
    let inside = etde_kernels::normal::central_mass(delta, noise_top);
    let trace = (&p * inp.noise_cov).trace();
    let value = inp.worst * lam * delta * delta * inside + trace;
    // The residual's share, and the rounding of the last sums and products
    // (a few ulps per term, n² terms).
    let error = value * (r_norm / (1.0 - r_norm) + 8.0 * f64::EPSILON * (n * n + 4) as f64);
    Some(CertifiedVariance { value: value + error, error })
}

/// [`certified_variance`] for a scalar plant.
pub(crate) fn certified_variance_scalar(
    a: f64,
    noise_var: f64,
    delta_max: f64,
    worst: f64,
) -> Option<CertifiedVariance> {
    let a = DMatrix::from_element(1, 1, a);
    let q = DMatrix::from_element(1, 1, noise_var);
    certified_variance(&BoundInputs { a: &a, noise_cov: &q, delta_max, weight_min: 1.0, worst })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_scalar_bound_is_its_closed_form() {
        for &(a, q, d, s) in
            &[(1.5, 1.0, 2.0, 0.7), (1.0, 0.5, 0.25, 5.9e-8), (-1.2, 2.0, 3.0, 0.4), (0.5, 1.0, 1.0, 0.0)]
        {
            let b = certified_variance_scalar(a, q, d, s).unwrap();
            let m = etde_kernels::normal::central_mass(d, q);
            let closed = (s * a * a * d * d * m + q) / (s * a * a + (1.0 - a * a));
            assert!(
                (b.value - closed).abs() <= b.error + 1e-12 * closed,
                "{a} {q} {d} {s}: {} vs {closed} (error {})",
                b.value,
                b.error
            );
            assert!(b.value >= closed);
        }
        // No bound where the certificate fails.
        assert!(certified_variance_scalar(1.5, 1.0, 2.0, 0.5).is_none());
    }

    #[test]
    fn a_diagonal_plant_is_the_worst_of_its_modes_summed() {
        // A = diag(1.2, 0.5), Σw = diag(1, 2): P = diag(1/(1 − c a_i²)).
        let a = DMatrix::from_row_slice(2, 2, &[1.2, 0.0, 0.0, 0.5]);
        let q = DMatrix::from_row_slice(2, 2, &[1.0, 0.0, 0.0, 2.0]);
        let (d, s) = (1.5, 0.6);
        let c = 1.0 - s;
        let p = [1.0 / (1.0 - c * 1.44), 1.0 / (1.0 - c * 0.25)];
        let lam = f64::max(1.44 * p[0], 0.25 * p[1]);
        let m = etde_kernels::normal::central_mass(d, 2.0);
        let closed = s * lam * d * d * m + p[0] + 2.0 * p[1];
        let b = certified_variance(&BoundInputs {
            a: &a,
            noise_cov: &q,
            delta_max: d,
            weight_min: 1.0,
            worst: s,
        })
        .unwrap();
        // A trigger weight 4 I: the ellipse is the ball of radius d / 2.
        let w = certified_variance(&BoundInputs {
            a: &a,
            noise_cov: &q,
            delta_max: 2.0 * d,
            weight_min: 4.0,
            worst: s,
        })
        .unwrap();
        assert!((w.value - b.value).abs() <= 1e-14 * b.value);
        assert!((b.value - closed).abs() <= 1e-12 * closed, "{} vs {closed}", b.value);
    }
}
