//! Fixed-point iteration as a state and a step (argmin style); the driver
//! says why it stopped.

use crate::error::EtdeError;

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
        Self { tol: 1e-14, max_iters: 2000, damping: 1.0 }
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
        let res = self.x.iter().zip(&y).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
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

/// Iterate to a fixed point of `map` from `x0`.
pub fn solve(
    x0: Vec<f64>,
    params: &FixedPointParams,
    mut map: impl FnMut(&[f64]) -> Result<Vec<f64>, EtdeError>,
) -> Result<(Vec<f64>, FixedPointReport), EtdeError> {
    let mut st = FixedPointState::new(x0);
    let reason = loop {
        st.step(params, &mut map)?;
        if !st.residual.is_finite() || st.growth >= 50 {
            break StopReason::Diverged;
        }
        if st.x.iter().all(|&s| s < 1e-12) {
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
    fn collapse_to_zero_is_saturation() {
        let (_, r) = solve(vec![0.5], &FixedPointParams::default(), |x| Ok(vec![0.01 * x[0]])).unwrap();
        assert_eq!(r.reason, StopReason::Saturated);
    }
}
