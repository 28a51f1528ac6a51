//! An order-n engine request: the plant, the [`Schedule`] and the
//! [`Horizon`] (the types of the scalar engine's request), the delivery
//! probability and the delays whose densities are kept.

use super::plant::VectorPlant;
use crate::engine::{Horizon, Schedule};
use crate::error::{invalid, EtdeError};

/// One order-n evolution, for any of the three engines
/// ([`super::evolve_quadrature`], [`super::evolve_grid`],
/// [`super::evolve_particles`]).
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
}

impl<'a> VectorRequest<'a> {
    /// The schedule over its own list (`Horizon::Fixed(len)`), keeping no
    /// density.
    pub fn new(plant: &'a VectorPlant, schedule: Schedule, delivery: f64) -> Self {
        Self { plant, horizon: Horizon::of(&schedule), schedule, delivery, keep: Vec::new() }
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
