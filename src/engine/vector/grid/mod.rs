//! The order-n grid engine (n = 2, 3): `φ_d` on a lattice whose frame
//! moves with A, the noise's full covariance applied in Fourier space, the
//! cut by quadrature on the ellipse (exact, so convergence stays
//! spectral), a refitted frame when the moved one stops serving. See
//! `src/engine/vector/grid/README.md`.

mod density;
mod fits;
mod frame;
mod memory;
mod params;
mod solve;
mod stencil;

pub use density::GridDensity;
pub use fits::serves;
pub use frame::{Frame, Hold};
pub use memory::Budget;
pub use params::GridParams;
pub use solve::evolve_grid;
