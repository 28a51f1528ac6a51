//! Numerical primitives of `etde`: uniform grids, cached real-FFT plans that
//! map grid samples to samples of the Fourier transform, composite
//! Gauss–Legendre panels, spectral (trigonometric) interpolation and Fourier
//! transforms of truncated densities. This crate knows nothing of networks or
//! control.
//!
//! # Conventions
//!
//! * A one-dimensional grid ([`Grid1`]) has `n` points (even) with spacing `h`,
//!   `x_k = (k − n/2)·h`, `k = 0..n`; it covers the periodic cell `[−L, L)`
//!   with half-width `L = n·h/2`.
//! * The Fourier transform is `F(ν) = ∫ f(x) e^{−iνx} dx` (no 2π factor, so a
//!   probability density has `F(0) = 1`). On a grid, the transform is known at
//!   `ν_m = π m / L`, `m = 0..=n/2` (the other half follows from symmetry
//!   for real `f`). [`SpectralPlanner::forward`] returns these samples by the
//!   trapezoid rule, which is spectrally accurate for smooth, rapidly decaying
//!   `f`; [`SpectralPlanner::inverse`] is its exact inverse.
//! * The characteristic function of `N(0, σ²)` is `exp(−σ²ν²/2)`
//!   ([`normal::char_fn`]).

mod error;
pub mod fft;
pub mod fftn;
pub mod gauss_legendre;
pub mod grid;
pub mod normal;
pub mod oracle;
pub mod rearrange;
pub mod rng;
pub mod root;
pub mod smooth;
pub mod spectral;
pub mod sum;

pub use error::{check_len, KernelError};
pub use fft::SpectralPlanner;
pub use fftn::{FftnPlanner, RealFftN};
pub use gauss_legendre::{GaussLegendre, Panels};
pub use grid::{Grid, Grid1};
pub use num_complex::Complex64;
pub use smooth::next_smooth;
