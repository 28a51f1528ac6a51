//! Thresholds for target event probabilities on the quadrature engine:
//! at each delay, `Δ_d` with `P_{φ_{d−1}}(xᵀWx > Δ_d²) = p_γ,d` by a
//! bracketed Illinois (regula falsi) iteration, then the step.

use super::mixture::Mixture;
use super::solve::{rule_for, QuadratureParams};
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
pub fn threshold_for(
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
    plant: &crate::vector::VectorPlant,
    mean: &[f64],
    cov: &nalgebra::DMatrix<f64>,
    target: f64,
    mut p_of: impl FnMut(f64) -> Result<f64, EtdeError>,
) -> Result<f64, EtdeError> {
    if !(target > 0.0 && target < 1.0) {
        return Err(EtdeError::Numerics(format!("target event probability {target} outside (0, 1)")));
    }
    let wmax = plant.weight().clone().symmetric_eigenvalues().iter().copied().fold(0.0, f64::max);
    let spread = (cov.trace() + mean.iter().map(|x| x * x).sum::<f64>()).sqrt() * wmax.sqrt();
    let (mut a, mut fa) = (0.0, 1.0 - target);
    let mut b = 2.0 * spread;
    let mut fb = p_of(b)? - target;
    let mut grow = 0;
    while fb > 0.0 {
        a = b;
        fa = fb;
        b *= 2.0;
        fb = p_of(b)? - target;
        grow += 1;
        if grow > 60 {
            return Err(EtdeError::Numerics(format!("no threshold reaches p_event = {target:e}")));
        }
    }
    // Illinois: regula falsi that halves the stale end's value.
    let mut side = 0;
    for _ in 0..200 {
        let c = if (fa - fb).abs() > 0.0 { b - fb * (b - a) / (fb - fa) } else { 0.5 * (a + b) };
        let c = if c > a.min(b) && c < a.max(b) { c } else { 0.5 * (a + b) };
        let fc = p_of(c)? - target;
        if fc == 0.0 || (b - a).abs() <= 4.0 * f64::EPSILON * c.abs() {
            return Ok(c);
        }
        if (fc > 0.0) == (fa > 0.0) {
            a = c;
            fa = fc;
            if side == -1 {
                fb *= 0.5;
            }
            side = -1;
        } else {
            b = c;
            fb = fc;
            if side == 1 {
                fa *= 0.5;
            }
            side = 1;
        }
        if fa.abs() < 1e-16 * target || fb.abs() < 1e-16 * target {
            return Ok(if fa.abs() < fb.abs() { a } else { b });
        }
    }
    Ok(0.5 * (a + b))
}
