//! Tuning of the density evolution.

use crate::error::{invalid, EtdeError};
use crate::tolerances as tol;

/// Accuracy and grid settings of the density evolution. `Default` gives
/// the settings tested to reach [`tol::TARGET_ACCURACY`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EvolutionParams {
    /// Gauss–Legendre nodes per panel on `[−Δ_d, Δ_d]`.
    pub panel_nodes: usize,
    /// Phase the fastest oscillation may turn through on one panel (radians).
    pub panel_phase: f64,
    /// Grid half-width in standard deviations of the majorizing Gaussian.
    pub domain_sigmas: f64,
    /// Modes with noise characteristic function below this are dropped.
    pub band_eps: f64,
    /// Grid points per retained mode pair (≥ 1).
    pub oversample: f64,
    /// Smallest grid.
    pub min_points: usize,
    /// Largest grid.
    pub max_points: usize,
}

impl Default for EvolutionParams {
    fn default() -> Self {
        Self {
            panel_nodes: tol::PANEL_NODES,
            panel_phase: tol::PANEL_PHASE,
            domain_sigmas: tol::DOMAIN_SIGMAS,
            band_eps: tol::BAND_EPS,
            oversample: tol::OVERSAMPLE,
            min_points: tol::MIN_POINTS,
            max_points: tol::MAX_POINTS,
        }
    }
}

impl EvolutionParams {
    /// The settings of the reference run used for the a-posteriori error
    /// estimate: more nodes per panel, shorter panels, wider domain and a
    /// tighter spectral cut.
    pub fn refined(&self) -> Self {
        Self {
            panel_nodes: self.panel_nodes + self.panel_nodes / 2,
            panel_phase: self.panel_phase * 0.75,
            domain_sigmas: self.domain_sigmas + 2.0,
            band_eps: (self.band_eps * 1e-4).max(1e-300),
            oversample: self.oversample,
            min_points: self.min_points,
            max_points: self.max_points.saturating_mul(2),
        }
    }

    /// Check ranges; errors name the `[numerics]` key.
    pub fn validate(&self) -> Result<(), EtdeError> {
        if !(2..=64).contains(&self.panel_nodes) {
            return Err(invalid("numerics.panel_nodes", self.panel_nodes, "an integer in 2..=64"));
        }
        if !(self.panel_phase.is_finite() && self.panel_phase > 0.1 && self.panel_phase <= 40.0) {
            return Err(invalid("numerics.panel_phase", self.panel_phase, "a number in (0.1, 40]"));
        }
        if !(self.domain_sigmas.is_finite() && (3.0..=40.0).contains(&self.domain_sigmas)) {
            return Err(invalid("numerics.domain_sigmas", self.domain_sigmas, "a number in [3, 40]"));
        }
        if !(self.band_eps.is_finite() && self.band_eps > 0.0 && self.band_eps <= 1e-3) {
            return Err(invalid("numerics.band_eps", self.band_eps, "a number in (0, 1e-3]"));
        }
        if !(self.oversample.is_finite() && (1.0..=64.0).contains(&self.oversample)) {
            return Err(invalid("numerics.oversample", self.oversample, "a number in [1, 64]"));
        }
        if !(8..=(1 << 26)).contains(&self.min_points) {
            return Err(invalid("numerics.min_points", self.min_points, "an integer in 8..=2^26"));
        }
        if self.max_points < self.min_points || self.max_points > (1 << 27) {
            return Err(invalid("numerics.max_points", self.max_points, "an integer in min_points..=2^27"));
        }
        Ok(())
    }
}
