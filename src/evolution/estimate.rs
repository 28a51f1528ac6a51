//! A-posteriori error estimate: the same evolution with refined settings.

use super::params::EvolutionParams;
use super::solve::{evolve, EvolutionProblem, EvolutionResult};
use crate::error::EtdeError;
use crate::par::Par;

/// Estimated errors of an [`EvolutionResult`].
#[derive(Debug, Clone)]
pub struct ErrorEstimate {
    /// Absolute error estimate of `p_γ,d`, `d = 1..=D`:
    /// `|p(base) − p(refined)|` plus the bound on mass outside the grid.
    pub p_event: Vec<f64>,
    /// Relative error estimate of `Var φ_d`, `d = 0..=D`.
    pub variance_relative: Vec<f64>,
}

impl ErrorEstimate {
    /// Largest `p_event` estimate.
    pub fn max_p_event(&self) -> f64 {
        self.p_event.iter().copied().fold(0.0, f64::max)
    }

    /// Largest relative variance estimate.
    pub fn max_variance_relative(&self) -> f64 {
        self.variance_relative.iter().copied().fold(0.0, f64::max)
    }
}

/// Run at `params` and at [`EvolutionParams::refined`]; the base result is
/// returned with the difference as its error estimate. For a spectrally
/// convergent method the difference is dominated by the base run's error.
/// The two runs are independent; `par` only decides whether they overlap.
pub fn evolve_with_estimate(
    problem: &EvolutionProblem,
    params: &EvolutionParams,
    par: Par,
) -> Result<(EvolutionResult, ErrorEstimate), EtdeError> {
    evolve_with_refined(problem, params, par).map(|(base, _, est)| (base, est))
}

/// As [`evolve_with_estimate`], also returning the refined run (for callers
/// that compare more than `p_event` and the variances, e.g. the CDFs).
pub fn evolve_with_refined(
    problem: &EvolutionProblem,
    params: &EvolutionParams,
    par: Par,
) -> Result<(EvolutionResult, EvolutionResult, ErrorEstimate), EtdeError> {
    let refined = params.refined();
    let (base, fine) = par.join(|| evolve(problem, params), || evolve(problem, &refined));
    let (base, fine) = (base?, fine?);
    let p_event = base
        .p_event
        .iter()
        .zip(&fine.p_event)
        .zip(&base.mass_outside_bound)
        .map(|((a, b), tail)| (a - b).abs() + tail)
        .collect();
    let variance_relative = base
        .variance_predicted
        .iter()
        .zip(&fine.variance_predicted)
        .map(|(a, b)| ((a - b) / b).abs())
        .collect();
    Ok((base, fine, ErrorEstimate { p_event, variance_relative }))
}
