//! Plants of order n: the density evolution of the paper's model for
//! x ∈ Rⁿ (truncation at the ellipsoid `xᵀWx ≤ Δ_d²`, push-forward by a
//! general A, Gaussian noise with full covariance), on two engines:
//!
//! * **quadrature** (n = 1, 2, 3): `φ_d` as an exact Gaussian mixture plus
//!   high-order quadrature on the balls (polar / spherical Gauss–Legendre ×
//!   trapezoid); nothing leaves a domain, the error estimate comes from a
//!   refined rule. See `src/engine/vector/README.md`.
//! * **grid** (n = 2, 3; invertible A): `φ_d` on a lattice whose frame
//!   moves with A, the noise in Fourier space, the cut by the same ball
//!   quadrature; error estimate from a refined lattice. See
//!   `src/engine/vector/grid/README.md`.
//! * **particles** (any n): weighted particles with resampling; standard
//!   errors from independent replications.
//!
//! Conventions as in 1-D: `p_event[d−1] = p_γ,d` for `d = 1..=D`; moments
//! and bounds for `d = 0..=D`.

pub mod ball;
pub mod choose;
mod eta;
pub mod grid;
pub mod kept;
pub mod mixture;
mod particle_params;
pub mod particles;
pub mod plant;
mod quadrature;
mod request;
pub mod rule;
mod solve;
pub mod threshold;

pub use grid::{evolve_grid, GridDensity, GridParams};
pub use kept::KeptDensity;
pub use mixture::Mixture;
pub use particles::{evolve_particles, ParticleEvolution, ParticleParams};
pub use plant::{spectral_radius, VectorPlant};
pub use quadrature::{evolve_quadrature, GridInfo, VectorEvolution};
pub use request::{VectorEngine, VectorRequest};
pub use rule::{rule_for, QuadratureParams};
pub use solve::{solve, VectorSolution};
