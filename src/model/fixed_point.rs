//! Fixed-point iteration as a state and a step (argmin style); the driver
//! says why it stopped.

use crate::error::EtdeError;
use crate::tolerances::{FIXED_POINT_TOL, SATURATED_DELIVERY};
use etde_kernels::root::Termination;

/// Why a fixed-point iteration stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StopReason {
    /// The residual fell below the tolerance.
    Converged,
    /// The iteration limit was reached first.
    MaxIters,
    /// The residual became non-finite or grew persistently.
    Diverged,
    /// Delivery probabilities fell to ~0: the network has no steady state
    /// (busy probability → 1, nothing gets through).
    Saturated,
}

impl std::fmt::Display for StopReason {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            StopReason::Converged => "converged",
            StopReason::MaxIters => "max iterations",
            StopReason::Diverged => "diverged",
            StopReason::Saturated => "saturated (busy -> 1, nothing gets through)",
        })
    }
}

/// Settings of the iteration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FixedPointParams {
    /// Stop when `max |x' − x| ≤ tol`.
    pub tol: f64,
    /// Iteration limit.
    pub max_iters: usize,
    /// `x ← (1 − θ) x + θ x'`, `θ ∈ (0, 1]`.
    pub damping: f64,
}

impl Default for FixedPointParams {
    fn default() -> Self {
        Self { tol: FIXED_POINT_TOL, max_iters: 2000, damping: 1.0 }
    }
}

/// How a solve ended.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FixedPointReport {
    /// Map evaluations.
    pub iterations: usize,
    /// Final `max |x' − x|`.
    pub residual: f64,
    /// Why it stopped.
    pub reason: StopReason,
}

/// The iteration state.
#[derive(Debug, Clone)]
pub struct FixedPointState {
    /// Current iterate.
    pub x: Vec<f64>,
    /// Map evaluations so far.
    pub iterations: usize,
    /// Last residual.
    pub residual: f64,
    growth: usize,
}

impl FixedPointState {
    /// Start at `x0`.
    pub fn new(x0: Vec<f64>) -> Self {
        Self { x: x0, iterations: 0, residual: f64::INFINITY, growth: 0 }
    }

    /// One damped step `x ← (1 − θ) x + θ map(x)`.
    pub fn step(
        &mut self,
        params: &FixedPointParams,
        map: &mut impl FnMut(&[f64]) -> Result<Vec<f64>, EtdeError>,
    ) -> Result<(), EtdeError> {
        let y = map(&self.x)?;
        let res = crate::reduce::max_nan(self.x.iter().zip(&y).map(|(a, b)| (a - b).abs()));
        let res = if y.iter().all(|v| v.is_finite()) { res } else { f64::NAN };
        if res > self.residual {
            self.growth += 1;
        } else {
            self.growth = 0;
        }
        self.residual = res;
        self.iterations += 1;
        let t = params.damping;
        for (a, b) in self.x.iter_mut().zip(&y) {
            *a = (1.0 - t) * *a + t * b;
        }
        Ok(())
    }
}

/// One unknown in `[SATURATED_DELIVERY, 1]`: Brent's method on `g(x) = map(x) − x`
/// (bisection safeguarded inverse quadratic interpolation), which converges
/// whatever the slope of `map` (plain iteration oscillates or diverges when
/// the slope is below −1). `g(SATURATED_DELIVERY) ≤ 0` is saturation (no fixed
/// point with positive delivery); `map(1) = 1` is the fixed point 1.
pub(crate) fn solve_bracketed(
    params: &FixedPointParams,
    mut map: impl FnMut(f64) -> Result<f64, EtdeError>,
) -> Result<(f64, FixedPointReport), EtdeError> {
    let mut evals = 0usize;
    let mut g = |x: f64, evals: &mut usize| -> Result<f64, EtdeError> {
        *evals += 1;
        let y = map(x)?;
        if y.is_finite() {
            Ok(y - x)
        } else {
            Err(EtdeError::Numerics(format!("the network map returned {y} at delivery {x:e}")))
        }
    };
    let report = |x: f64, res: f64, evals: usize, reason: StopReason| {
        (x, FixedPointReport { iterations: evals, residual: res, reason })
    };
    let (a, b) = (SATURATED_DELIVERY, 1.0);
    let fb = g(b, &mut evals)?;
    if fb >= 0.0 {
        return Ok(report(b, fb.abs(), evals, StopReason::Converged));
    }
    let fa = g(a, &mut evals)?;
    if fa <= 0.0 {
        return Ok(report(a, fa.abs(), evals, StopReason::Saturated));
    }
    // Brent's evaluations come after the two at the bracket's ends.
    let budget = params.max_iters.saturating_sub(evals);
    let root = etde_kernels::root::brent((a, fa), (b, fb), |x| g(x, &mut evals), params.tol, budget)?;
    let reason = match root.termination {
        Termination::Converged => StopReason::Converged,
        Termination::MaxIters => StopReason::MaxIters,
    };
    Ok(report(root.x, root.value.abs(), evals, reason))
}

/// Iterate to a fixed point of `map` from `x0`, damped adaptively: the
/// step `θ` halves (down to 1/64) whenever the residual does not fall, and
/// the iteration counts as diverged only when it keeps growing at the
/// smallest step.
pub(crate) fn solve_damped(
    x0: Vec<f64>,
    params: &FixedPointParams,
    map: impl FnMut(&[f64]) -> Result<Vec<f64>, EtdeError>,
) -> Result<(Vec<f64>, FixedPointReport), EtdeError> {
    iterate(x0, params, true, map)
}

/// Iterate to a fixed point of `map` from `x0` with the fixed damping of
/// `params`.
pub fn solve(
    x0: Vec<f64>,
    params: &FixedPointParams,
    map: impl FnMut(&[f64]) -> Result<Vec<f64>, EtdeError>,
) -> Result<(Vec<f64>, FixedPointReport), EtdeError> {
    iterate(x0, params, false, map)
}

fn iterate(
    x0: Vec<f64>,
    params: &FixedPointParams,
    adaptive: bool,
    mut map: impl FnMut(&[f64]) -> Result<Vec<f64>, EtdeError>,
) -> Result<(Vec<f64>, FixedPointReport), EtdeError> {
    let mut st = FixedPointState::new(x0);
    let mut p = *params;
    let reason = loop {
        let before = st.residual;
        st.step(&p, &mut map)?;
        if !st.residual.is_finite() {
            break StopReason::Diverged;
        }
        if adaptive && st.residual >= before && p.damping > 1.0 / 64.0 {
            p.damping *= 0.5;
            st.growth = 0;
        }
        if st.growth >= 50 {
            break StopReason::Diverged;
        }
        if st.x.iter().all(|&s| s < SATURATED_DELIVERY) {
            break StopReason::Saturated;
        }
        if st.residual <= params.tol {
            break StopReason::Converged;
        }
        if st.iterations >= params.max_iters {
            break StopReason::MaxIters;
        }
    };
    let report = FixedPointReport { iterations: st.iterations, residual: st.residual, reason };
    Ok((st.x, report))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn contraction_converges_and_reports() {
        let (x, r) = solve(vec![0.0], &FixedPointParams::default(), |x| Ok(vec![0.5 * x[0].cos()])).unwrap();
        assert_eq!(r.reason, StopReason::Converged);
        assert!((x[0] - 0.5 * x[0].cos()).abs() < 1e-14);
    }

    #[test]
    fn expansion_is_reported_as_diverged() {
        let (_, r) = solve(vec![1.0], &FixedPointParams::default(), |x| Ok(vec![3.0 * x[0] + 1.0])).unwrap();
        assert_eq!(r.reason, StopReason::Diverged);
    }

    #[test]
    fn slow_map_hits_the_limit() {
        let p = FixedPointParams { max_iters: 5, ..Default::default() };
        let (_, r) = solve(vec![1.0], &p, |x| Ok(vec![0.999 * x[0]])).unwrap();
        assert_eq!((r.reason, r.iterations), (StopReason::MaxIters, 5));
    }

    #[test]
    fn bracketed_solve_converges_where_iteration_oscillates() {
        // x = 1.5 (1 − x) + 0.2 has slope −1.5: plain iteration diverges.
        let p = FixedPointParams::default();
        let (_, r) = solve(vec![1.0], &p, |x| Ok(vec![(1.5 * (1.0 - x[0]) + 0.2).clamp(0.0, 1.0)])).unwrap();
        assert_ne!(r.reason, StopReason::Converged);
        let (x, r) = solve_bracketed(&p, |x| Ok((1.5 * (1.0 - x) + 0.2).clamp(0.0, 1.0))).unwrap();
        assert_eq!(r.reason, StopReason::Converged);
        assert!((x - 0.68).abs() < 1e-13, "{x}");
        let (x, r) =
            solve_damped(vec![1.0], &p, |x| Ok(vec![(1.5 * (1.0 - x[0]) + 0.2).clamp(0.0, 1.0)])).unwrap();
        assert_eq!(r.reason, StopReason::Converged, "{r:?}");
        assert!((x[0] - 0.68).abs() < 1e-13, "{x:?}");
    }

    #[test]
    fn bracketed_solve_reports_saturation() {
        let (_, r) = solve_bracketed(&FixedPointParams::default(), |x| Ok(0.01 * x)).unwrap();
        assert_eq!(r.reason, StopReason::Saturated);
    }

    #[test]
    fn collapse_to_zero_is_saturation() {
        let (_, r) = solve(vec![0.5], &FixedPointParams::default(), |x| Ok(vec![0.01 * x[0]])).unwrap();
        assert_eq!(r.reason, StopReason::Saturated);
    }
}
