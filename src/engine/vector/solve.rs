//! The order-n front door, as `engine::scalar::solve` is the scalar one:
//! `solve(&VectorRequest, par, progress)` runs the request on the engine
//! it names ([`VectorEngine`]: quadrature, grid or particles).

use super::grid::evolve_grid;
use super::particles::{evolve_particles, ParticleEvolution};
use super::quadrature::{evolve_quadrature, VectorEvolution};
use super::request::{VectorEngine, VectorRequest};
use crate::error::EtdeError;
use crate::par::Par;
use crate::progress::Progress;

/// What [`solve`] returns: the densities' evolution (quadrature and grid
/// engines, with error estimates) or the particles' estimates (with
/// standard errors).
#[derive(Debug, Clone)]
#[non_exhaustive]
pub enum VectorSolution {
    /// The quadrature or the grid engine.
    Densities(VectorEvolution),
    /// The particle engine.
    Particles(ParticleEvolution),
}

impl VectorSolution {
    /// `p_γ,d`, `d = 1..=D`.
    pub fn p_event(&self) -> &[f64] {
        match self {
            Self::Densities(e) => &e.p_event,
            Self::Particles(p) => &p.p_event,
        }
    }
}

/// Run the request on its engine. `par` runs the base and refined runs
/// (quadrature, grid) or the replications (particles) side by side; the
/// results do not depend on it.
pub fn solve(req: &VectorRequest<'_>, par: Par, progress: &Progress) -> Result<VectorSolution, EtdeError> {
    Ok(match &req.engine {
        VectorEngine::Quadrature(p) => VectorSolution::Densities(evolve_quadrature(req, p, par, progress)?),
        VectorEngine::Grid(p) => VectorSolution::Densities(evolve_grid(req, p, par, progress)?),
        VectorEngine::Particles(p) => VectorSolution::Particles(evolve_particles(req, p, par)?),
    })
}
