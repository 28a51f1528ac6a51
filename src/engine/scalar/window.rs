//! The resolved window for long horizons with `|A| > 1`.
//!
//! For `|A| > 1` the density spreads like `|A|^d`, but only its part near
//! the balls affects later event probabilities: mass at `|x| ≥ X₁` is
//! pushed to `|A x| ≥ |A| X₁` and, when `(|A| − 1) X₁` exceeds the taper
//! plus `c·σ` (`c = domain_sigmas`, `σ = √Σw`), never returns to the window
//! except through a Gaussian tail below `erfc(c/√2)`. So once the grid
//! that follows the spread would exceed the window, each new density is
//! multiplied by a smooth taper `χ` (1 on `|x| ≤ X₁`, 0 beyond
//! `X₂ = X₁ + 2·6.5·w`, `w = TAPER_SIGMAS·σ`) and kept on a grid of
//! half-width `L ≥ X₂ + c σ/|A|`; the pushed taper then fits the next grid
//! without wrap-around. What the taper removes is not lost: the mean and
//! second moment are carried by the exact moment recursion, and the event
//! probabilities only read the density inside the balls (`Δ_d ≤ X₁`).
//!
//! The taper widens the spectrum: `χ φ` has a Gaussian spectral envelope
//! of variance `1/(1/σ² + 2/w²)` instead of `σ²`, so its band limit is
//! `√(1 + 2σ²/w²)` times the noise's (1.22× for `w = 2σ`).

use super::params::EvolutionParams;
use std::f64::consts::PI;

/// Width of the taper in noise standard deviations.
pub(crate) const TAPER_SIGMAS: f64 = 2.0;

/// Half-length of the taper's transition in taper widths: `erfc(6.5) = 3.8e-20`.
const TAPER_REACH: f64 = 6.5;

/// A resolved window: the density is exact on `|x| ≤ resolved`, tapered
/// to zero by `|x| = resolved + 2·reach`, and held on a grid of half-width
/// at least `half_width`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Window {
    resolved: f64,
    width: f64,
    half_width: f64,
    band_factor: f64,
    leak: f64,
}

impl Window {
    /// The window for `|A| = abs_a > 1`, noise variance `noise_var`, balls
    /// up to `delta_max` and grids with `omega_cut` retained frequency; the
    /// window is widened to `params.window_points` grid points (fewer when
    /// the pushed grid, `|A|` times larger, would exceed half of
    /// `params.max_points`).
    /// `None` for `|A| ≤ 1` (the grid is bounded there).
    pub fn new(
        abs_a: f64,
        noise_var: f64,
        delta_max: f64,
        omega_cut: f64,
        params: &EvolutionParams,
    ) -> Option<Self> {
        if abs_a <= 1.0 || !abs_a.is_finite() {
            return None;
        }
        let sigma = noise_var.sqrt();
        let c = params.domain_sigmas;
        let width = TAPER_SIGMAS * sigma;
        let taper = 2.0 * TAPER_REACH * width;
        // Leakage: (|A| − 1) X₁ ≥ taper + c σ; the balls inside; the bulk of
        // a fresh N(0, Σw) inside.
        let mut resolved = ((taper + c * sigma) / (abs_a - 1.0)).max(delta_max).max(c * sigma);
        let min_half = resolved + taper + c * sigma / abs_a;
        // Widen to the configured grid size when the pushed grid allows it.
        let oversample = params.oversample.max(2.0);
        // The pushed grid is |A| times the window: keep it within max_points.
        let points = (params.window_points as f64).min(params.max_points as f64 / (2.0 * abs_a));
        let points_half = points * PI / (2.0 * oversample * omega_cut);
        let half_width = if points_half > min_half {
            resolved += points_half - min_half;
            points_half
        } else {
            min_half
        };
        let leak = etde_kernels::normal::two_sided_tail(c, 1.0);
        Some(Self {
            resolved,
            width,
            half_width,
            band_factor: 1.05 * (1.0 + 2.0 * noise_var / (width * width)).sqrt(),
            leak,
        })
    }

    /// Radius inside which the windowed density is exact.
    pub fn resolved(&self) -> f64 {
        self.resolved
    }

    /// Smallest half-width of a windowed grid.
    pub(crate) fn half_width(&self) -> f64 {
        self.half_width
    }

    /// Factor by which the taper widens the band limit.
    pub(crate) fn band_factor(&self) -> f64 {
        self.band_factor
    }

    /// Bound on the relative L¹ contribution that the removed far part can
    /// make to the window in one step (`erfc(c/√2)`).
    pub(crate) fn leak_per_step(&self) -> f64 {
        self.leak
    }

    /// The taper `χ(x) = ½ erfc((|x| − m)/w)`, `m = X₁ + 6.5 w`.
    pub fn taper(&self, x: f64) -> f64 {
        let mid = self.resolved + TAPER_REACH * self.width;
        0.5 * etde_kernels::normal::erfc((x.abs() - mid) / self.width)
    }
}
