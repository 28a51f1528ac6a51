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
    /// Points of the resolved window that long horizons with `|A| > 1`
    /// are cut down to (the grid stops growing there).
    pub window_points: usize,
    /// `delays = "auto"`: the horizon's effect on `π(I,0)`, `s` and the
    /// expected variance must be below this.
    pub horizon_tol: f64,
    /// `delays = "auto"`: the longest horizon tried.
    pub max_delays: usize,
    /// Memory that kept densities may take (bytes).
    pub max_memory: u64,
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
            window_points: tol::WINDOW_POINTS,
            horizon_tol: tol::HORIZON_TOL,
            max_delays: tol::MAX_DELAYS,
            max_memory: tol::default_max_memory(),
        }
    }
}

impl EvolutionParams {
    /// The settings of the reference run used for the a-posteriori error
    /// estimate: more nodes per panel (1.5×), shorter panels (0.75×), a
    /// wider domain (+2σ) and a tighter spectral cut (10⁻⁴×), each clamped
    /// to the range [`Self::validate`] accepts, so the refined settings of
    /// valid settings are always valid (at a limit the refinement of that
    /// setting is simply smaller, down to none).
    pub fn refined(&self) -> Self {
        Self {
            panel_nodes: (self.panel_nodes + self.panel_nodes / 2).min(64),
            panel_phase: (self.panel_phase * 0.75).max(self.panel_phase.min(0.1000001)),
            domain_sigmas: (self.domain_sigmas + 2.0).min(40.0),
            band_eps: (self.band_eps * 1e-4).max(tol::TINY),
            oversample: self.oversample,
            min_points: self.min_points,
            max_points: self.max_points.saturating_mul(2).min(1 << 27),
            window_points: self.window_points,
            horizon_tol: self.horizon_tol,
            max_delays: self.max_delays,
            max_memory: self.max_memory,
        }
    }

    /// Cheaper settings for inner iterations whose own accuracy need not
    /// exceed about 1e-8 (the coupled network model's fixed point, whose
    /// model error is orders above): fewer nodes on longer panels, a
    /// looser spectral cut and horizon, each no finer than `self`.
    pub fn coarse(&self) -> Self {
        Self {
            panel_nodes: self.panel_nodes.min(tol::COARSE_PANEL_NODES),
            panel_phase: self.panel_phase.max(tol::COARSE_PANEL_PHASE),
            band_eps: self.band_eps.max(tol::COARSE_BAND_EPS),
            horizon_tol: self.horizon_tol.max(tol::COARSE_HORIZON_TOL),
            ..*self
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
        if !(64..=(1 << 22)).contains(&self.window_points) {
            return Err(invalid("numerics.window_points", self.window_points, "an integer in 64..=2^22"));
        }
        if !(self.horizon_tol.is_finite()
            && self.horizon_tol >= tol::MIN_HORIZON_TOL
            && self.horizon_tol <= 1e-2)
        {
            return Err(invalid("numerics.horizon_tol", self.horizon_tol, "a number in [1e-15, 1e-2]"));
        }
        if !(1..=tol::MAX_DELAYS_LIMIT).contains(&self.max_delays) {
            return Err(invalid("numerics.max_delays", self.max_delays, "an integer in 1..=100000"));
        }
        if self.max_memory < (1 << 20) {
            return Err(invalid("numerics.max_memory", self.max_memory, "at least 1048576 bytes (1 MiB)"));
        }
        Ok(())
    }
}
