//! Thresholds for target event probabilities on the quadrature engine:
//! at each delay, `Δ_d` with `P_{φ_{d−1}}(xᵀWx > Δ_d²) = p_γ,d` by a
//! bracketed Illinois (regula falsi) iteration ([`etde_kernels::root::illinois`]),
//! then the step.

use super::mixture::Mixture;
use super::rule::{rule_for, QuadratureParams};
use crate::error::EtdeError;

/// `p(Δ) = P_{φ}(xᵀWx > Δ²)` of the mixture.
fn p_of(m: &Mixture, delta: f64, params: &QuadratureParams, scale: f64) -> Result<f64, EtdeError> {
    if delta <= 0.0 {
        return Ok(1.0);
    }
    let rule = rule_for(m.plant(), delta, params, scale)?;
    Ok((1.0 - m.inside(delta, m.plant().weight(), &rule)).clamp(0.0, 1.0))
}

/// `Δ` with `p(Δ) = target` for the current density of `m`.
pub(crate) fn threshold_for(
    m: &Mixture,
    target: f64,
    params: &QuadratureParams,
    scale: f64,
) -> Result<f64, EtdeError> {
    let (mean, cov) = m.moments();
    solve_target(m.plant(), &mean, &cov, target, |d| p_of(m, d, params, scale))
}

/// `Δ` with `p_of(Δ) = target`, `p_of` decreasing from 1 at Δ = 0, for a
/// density of the given moments (they set the first bracket).
pub(crate) fn solve_target(
    plant: &crate::engine::vector::VectorPlant,
    mean: &[f64],
    cov: &nalgebra::DMatrix<f64>,
    target: f64,
    mut p_of: impl FnMut(f64) -> Result<f64, EtdeError>,
) -> Result<f64, EtdeError> {
    if !(target > 0.0 && target < 1.0) {
        return Err(EtdeError::Numerics(format!("target event probability {target} outside (0, 1)")));
    }
    let wmax = crate::reduce::max_nan(plant.weight().clone().symmetric_eigenvalues().iter().copied());
    let spread = (cov.trace() + mean.iter().map(|x| x * x).sum::<f64>()).sqrt() * wmax.sqrt();
    // The root of g = ln p − ln p_γ on x = Δ²: for Gaussian-like tails g is
    // close to linear there, so the regula falsi needs a handful of steps
    // even for tiny targets (on p itself it needed dozens, each a full
    // density evaluation on a rule that grows with Δ). Done once p is
    // within its rounding floor of the target.
    let lt = target.ln();
    let g = |p: f64| p.max(f64::MIN_POSITIVE).ln() - lt;
    let close = |p: f64| {
        (p - target).abs()
            <= crate::tolerances::ORDER_N_P_FLOOR.max(crate::tolerances::ORDER_N_P_REL_TOL * target)
    };
    let (mut a, mut fa) = (0.0, -lt);
    let mut b = 2.0 * spread;
    let pb = p_of(b)?;
    if close(pb) {
        return Ok(b);
    }
    let mut fb = g(pb);
    let mut grow = 0;
    while fb > 0.0 {
        a = b;
        fa = fb;
        b *= 2.0;
        let pb = p_of(b)?;
        if close(pb) {
            return Ok(b);
        }
        fb = g(pb);
        grow += 1;
        if grow > 60 {
            return Err(EtdeError::Numerics(format!("no threshold reaches p_event = {target:e}")));
        }
    }
    // Illinois on x = Δ² (the estimate after 200 steps: the bracket's midpoint).
    let at = |xc: f64| p_of(xc.sqrt()).map(|pc| (g(pc), close(pc)));
    let root = etde_kernels::root::illinois((a * a, fa), (b * b, fb), at, 8.0 * f64::EPSILON, 200)?;
    Ok(root.x.sqrt())
}
