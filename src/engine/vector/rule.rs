//! The ball quadrature's settings and the rule for a plant and a
//! threshold (shared by the quadrature and grid engines and the threshold
//! root-find).

use super::ball::BallRule;
use super::plant::VectorPlant;
use crate::error::EtdeError;

/// Tuning of the ball quadrature.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct QuadratureParams {
    /// Radial Gauss–Legendre nodes for a ball much smaller than the noise.
    pub radial: usize,
    /// Extra radial nodes per noise standard deviation of the ball's
    /// largest semi-axis; the angular rules take twice the radial count
    /// (around the circle; in 3-D also the azimuth, with the radial count
    /// in cos θ).
    pub per_sigma: f64,
    /// Node counts of the refined run (error estimate), relative.
    pub refine: f64,
}

impl Default for QuadratureParams {
    fn default() -> Self {
        // Measured on a sheared, correlated 2-D plant with an elliptic
        // trigger (semi-axis / σ = 2.8, D = 6): 8 × 16 nodes give 9e-10,
        // 10 × 20 1e-11, 12 × 24 3e-14 against 60 × 120.
        Self { radial: 6, per_sigma: 2.0, refine: 1.5 }
    }
}

/// The rule for a plant and the largest threshold, scaled by `scale`.
pub fn rule_for(
    plant: &VectorPlant,
    max_delta: f64,
    p: &QuadratureParams,
    scale: f64,
) -> Result<BallRule, EtdeError> {
    let sig = plant.noise_sigma_min();
    let wmin = plant.weight().clone().symmetric_eigenvalues().iter().copied().fold(f64::INFINITY, f64::min);
    let semi = max_delta / wmin.sqrt();
    let ratio = (semi / sig).min(1e4);
    let radial = ((p.radial as f64 + p.per_sigma * ratio) * scale).ceil() as usize;
    let angular = 2 * radial;
    if radial > 2000 || angular > 8000 {
        return Err(EtdeError::Numerics(format!(
            "the ball (largest semi-axis {semi:e}) is {ratio:.0} noise standard deviations wide: too many quadrature nodes; \
             use numerics.method = \"particles\""
        )));
    }
    BallRule::new(plant.n(), radial.max(4), angular.max(8))
}
