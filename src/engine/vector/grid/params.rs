//! Tuning of the order-n grid engine, in one place.

use crate::engine::vector::QuadratureParams;
use crate::error::{invalid, EtdeError};

/// Tuning of the grid engine (lengths in grid spacings).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GridParams {
    /// Smallest noise standard deviation, in grid spacings (in every
    /// direction, after the push). The Fourier multiplier of the noise
    /// at the Nyquist frequency is `exp(−π² c²/2)`: 2.8 gives 1e-17.
    pub resolution: f64,
    /// Standard deviation of the Gaussian that grids the ball nodes onto
    /// the lattice and interpolates the density at them (`√2 a < c`).
    pub gridding: f64,
    /// Stencil radius of that Gaussian, in units of `gridding`.
    pub stencil: f64,
    /// Box half-width in standard deviations of the covariance the box
    /// must hold (φ_d pushed plus the noise).
    pub cover: f64,
    /// A new frame is made `slack` times finer than needed and its box
    /// `1/slack` times wider, so that it serves several steps.
    pub slack: f64,
    /// Resolution, gridding width and stencil radius of the refined run
    /// (error estimate), relative.
    pub refine: f64,
    /// A new frame serves as many steps ahead as fit in `lookahead` times
    /// the points of a one-step frame.
    pub lookahead: f64,
    /// Largest grid (points).
    pub max_points: usize,
    /// The ball quadrature (nodes on the ellipse: the cut is exact).
    pub nodes: QuadratureParams,
    /// Memory the whole evolution may take (both runs' lattices and the
    /// kept densities), bytes: `numerics.max_memory`.
    pub max_memory: u64,
}

impl GridParams {
    /// Defaults for order `n`: 2-D aims at rounding (1e-15), 3-D at 1e-8
    /// (the 1e-6 with margin) on grids of ~50³.
    pub fn for_order(n: usize) -> Self {
        if n >= 3 {
            Self {
                resolution: 2.2,
                gridding: 1.1,
                stencil: 6.2,
                cover: 6.0,
                slack: 0.9,
                refine: 1.25,
                lookahead: 4.0,
                max_points: 1 << 23,
                nodes: QuadratureParams { radial: 5, per_sigma: 1.5, refine: 1.4 },
                max_memory: crate::tolerances::default_max_memory(),
            }
        } else {
            Self {
                resolution: 2.8,
                gridding: 1.75,
                stencil: 8.8,
                cover: 10.0,
                slack: 0.8,
                refine: 1.25,
                lookahead: 2.5,
                max_points: 1 << 24,
                nodes: QuadratureParams::default(),
                max_memory: crate::tolerances::default_max_memory(),
            }
        }
    }

    /// The refined run's parameters.
    pub fn refined(&self) -> Self {
        Self {
            resolution: self.resolution * self.refine,
            gridding: self.gridding * self.refine,
            stencil: self.stencil * self.refine,
            ..*self
        }
    }

    /// Check the relations the engine relies on.
    pub fn validate(&self) -> Result<(), EtdeError> {
        let pos = |v: f64, key: &str| -> Result<(), EtdeError> {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(invalid(key, v, "a positive number"))
            }
        };
        pos(self.resolution, "grid.resolution")?;
        pos(self.gridding, "grid.gridding")?;
        pos(self.stencil, "grid.stencil")?;
        pos(self.cover, "grid.cover")?;
        if self.gridding * std::f64::consts::SQRT_2 >= 0.95 * self.resolution {
            return Err(invalid(
                "grid.gridding",
                self.gridding,
                "below 0.67 × grid.resolution (C ≥ 2a² with margin)",
            ));
        }
        if self.lookahead.is_nan() || self.lookahead < 1.0 {
            return Err(invalid("grid.lookahead", self.lookahead, "≥ 1"));
        }
        if !(self.slack > 0.1 && self.slack <= 1.0) {
            return Err(invalid("grid.slack", self.slack, "(0.1, 1]"));
        }
        Ok(())
    }
}
