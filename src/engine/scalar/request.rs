//! The scalar engine's request: an [`EvolutionRequest`] (plant, noise,
//! delivery, [`Schedule`], [`Horizon`], settings, the densities to keep,
//! the error estimate wanted), which [`super::solve`] runs.

use super::evolve::{DensitySelection, EvolutionProblem};
use super::law::DeliveryLaw;
use super::params::EvolutionParams;
use crate::engine::{Horizon, Schedule};

/// Which error estimate an evolution comes with.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Estimate {
    /// None: one run.
    #[default]
    None,
    /// A second run at [`EvolutionParams::refined`] of the same horizon
    /// (after the first with [`Horizon::Auto`], beside it otherwise); the
    /// difference is the estimate ([`super::ErrorEstimate::between`]).
    Refined,
}

/// One scalar evolution: plant `x⁺ = A x + w`, `w ~ N(0, Σw)`, delivery
/// probability `s`, thresholds given or synthesized for targets, over a
/// fixed or a chosen horizon.
#[derive(Debug, Clone, PartialEq)]
pub struct EvolutionRequest {
    /// `A` (any finite real; `0` allowed).
    pub a: f64,
    /// `Σw > 0`.
    pub noise_var: f64,
    /// `s ∈ (0, 1]`.
    pub delivery: f64,
    /// Thresholds or targets.
    pub schedule: Schedule,
    /// `D`, or `delays = "auto"`.
    pub horizon: Horizon,
    /// Numerical settings.
    pub params: EvolutionParams,
    /// The densities `φ_d` kept.
    pub keep: DensitySelection,
    /// The error estimate wanted.
    pub estimate: Estimate,
    /// `Some(law)`: the events are delivered by the law of their class
    /// (delay and failure run), and the evolution runs by failure-run
    /// class (`classes.rs`); `delivery` is then not read.
    pub delivery_law: Option<DeliveryLaw>,
}

impl EvolutionRequest {
    /// A request over the schedule's own list (`Horizon::Fixed(len)`), at
    /// default settings, keeping every density, without an estimate.
    pub fn new(a: f64, noise_var: f64, delivery: f64, schedule: Schedule) -> Self {
        Self {
            a,
            noise_var,
            delivery,
            horizon: Horizon::of(&schedule),
            schedule,
            params: EvolutionParams::default(),
            keep: DensitySelection::All,
            estimate: Estimate::None,
            delivery_law: None,
        }
    }

    /// With the delivery law by failure run `s_k`, `k = 0..` (the last
    /// value repeats): the class-resolved evolution.
    pub fn by_run(self, law: Vec<f64>) -> Self {
        self.law(DeliveryLaw::by_run(&law))
    }

    /// With a delivery law by class: the class-resolved evolution.
    pub fn law(self, law: DeliveryLaw) -> Self {
        Self { delivery_law: Some(law), ..self }
    }

    /// Under `law` where there is one (else unchanged).
    pub(crate) fn law_if(self, law: Option<&DeliveryLaw>) -> Self {
        match law {
            Some(law) => self.law(law.clone()),
            None => self,
        }
    }

    /// With horizon `h`.
    pub fn horizon(self, horizon: Horizon) -> Self {
        Self { horizon, ..self }
    }

    /// With settings `p`.
    pub fn params(self, params: EvolutionParams) -> Self {
        Self { params, ..self }
    }

    /// Keeping the selected densities.
    pub fn keep(self, keep: DensitySelection) -> Self {
        Self { keep, ..self }
    }

    /// With the estimate `e`.
    pub fn estimate(self, estimate: Estimate) -> Self {
        Self { estimate, ..self }
    }
}

impl From<&EvolutionProblem> for EvolutionRequest {
    /// The problem's thresholds over their own horizon.
    fn from(p: &EvolutionProblem) -> Self {
        Self::new(p.a, p.noise_var, p.delivery, Schedule::Thresholds(p.thresholds.clone()))
    }
}
