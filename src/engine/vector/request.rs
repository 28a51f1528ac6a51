//! An order-n engine request: the plant, the [`Schedule`] and the
//! [`Horizon`] (the types of the scalar engine's request), the delivery
//! probability and the delays whose densities are kept.

use super::grid::GridParams;
use super::particle_params::ParticleParams;
use super::plant::VectorPlant;
use super::rule::QuadratureParams;
use crate::engine::{Horizon, Schedule};
use crate::error::{invalid, EtdeError};

/// Which order-n engine runs a request, with its settings.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum VectorEngine {
    /// The Gaussian-mixture quadrature engine ([`super::evolve_quadrature`]).
    Quadrature(QuadratureParams),
    /// The lattice engine ([`super::evolve_grid`]).
    Grid(GridParams),
    /// The particle engine ([`super::evolve_particles`]).
    Particles(ParticleParams),
}

/// One order-n evolution, run by [`super::solve`] on the engine it names
/// (the quadrature engine at its defaults unless [`VectorRequest::engine`]
/// says otherwise).
#[derive(Debug, Clone)]
pub struct VectorRequest<'a> {
    /// The plant.
    pub plant: &'a VectorPlant,
    /// Thresholds or targets.
    pub schedule: Schedule,
    /// `D` (order-n engines take a fixed horizon).
    pub horizon: Horizon,
    /// `s ∈ [0, 1]`.
    pub delivery: f64,
    /// The delays whose densities are kept (quadrature and grid engines).
    pub keep: Vec<usize>,
    /// The engine that runs it.
    pub engine: VectorEngine,
}

impl<'a> VectorRequest<'a> {
    /// The schedule over its own list (`Horizon::Fixed(len)`), keeping no
    /// density.
    pub fn new(plant: &'a VectorPlant, schedule: Schedule, delivery: f64) -> Self {
        Self {
            plant,
            horizon: Horizon::of(&schedule),
            schedule,
            delivery,
            keep: Vec::new(),
            engine: VectorEngine::Quadrature(QuadratureParams::default()),
        }
    }

    /// Run on `engine`.
    pub fn engine(self, engine: VectorEngine) -> Self {
        Self { engine, ..self }
    }

    /// Keeping the densities of `keep`.
    pub fn keep(self, keep: Vec<usize>) -> Self {
        Self { keep, ..self }
    }

    /// The schedule's values over the horizon (`D` of them).
    pub(crate) fn resolved(&self) -> Result<Schedule, EtdeError> {
        let Horizon::Fixed(d) = self.horizon else {
            return Err(invalid("thresholds.delays", "\"auto\"", "a number of delays (order-n plants)"));
        };
        let values = self.schedule.values_to(d);
        Ok(match &self.schedule {
            Schedule::Thresholds(_) => Schedule::Thresholds(values),
            Schedule::Targets(_) => Schedule::Targets(values),
        })
    }
}
