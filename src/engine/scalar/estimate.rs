//! A-posteriori error estimate: the same evolution with refined settings.

use super::evolve::EvolutionResult;
use crate::tolerances::ROUNDING_FLOOR;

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
    /// The estimate from a base run and a refined run of the same horizon:
    /// `|base − refined|`, plus the bound on what the grid does not hold
    /// (`p_event`), plus a rounding floor that grows with `d`
    /// ([`ROUNDING_FLOOR`]` · (1 + d)`, absolute for `p_event`, relative for
    /// the variance), so that no computed value has a zero estimate.
    pub fn between(base: &EvolutionResult, fine: &EvolutionResult) -> Self {
        // Mixture-tail probabilities (small ones) are relatively accurate: their
        // floor is relative and the grid's outside mass does not enter them.
        let p_event = base
            .p_event
            .iter()
            .zip(&fine.p_event)
            .zip(&base.mass_outside_bound[1..])
            .enumerate()
            .map(|(i, ((a, b), tail))| {
                let floor = ROUNDING_FLOOR * (2 + i) as f64;
                if base.p_event_relative.get(i).copied().unwrap_or(false) {
                    (a - b).abs() + floor * a
                } else {
                    (a - b).abs() + tail + floor
                }
            })
            .collect();
        let variance_relative = base
            .variance_predicted
            .iter()
            .zip(&fine.variance_predicted)
            .enumerate()
            .map(|(d, (a, b))| ((a - b) / b).abs() + ROUNDING_FLOOR * (1 + d) as f64)
            .collect();
        Self { p_event, variance_relative }
    }

    /// Largest `p_event` estimate.
    pub(crate) fn max_p_event(&self) -> f64 {
        crate::reduce::max_nan(self.p_event.iter().copied())
    }

    /// Largest relative variance estimate.
    pub(crate) fn max_variance_relative(&self) -> f64 {
        crate::reduce::max_nan(self.variance_relative.iter().copied())
    }
}
