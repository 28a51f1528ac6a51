//! One point of the region under the coupled network model: `M`
//! identical loops whose thresholds hit `p_γ` at every delay `d = 1..=D`,
//! on a network of persistence `pα`, solved by the coupled fixed point
//! ([`crate::model::coupled::solve`]). Unlike Bianchi's and the exact
//! model there is no closed form: the loops' class-resolved evolutions
//! decide how failures run on, so a point costs a fixed point of
//! evolutions (0.1 s to tens of seconds).
//!
//! `p_γ = 1` is the exception: every threshold is 0, every loop contends
//! in every period, contention is fresh each period and the exact
//! intra-period model is the real network (no model error).

use crate::engine::scalar::{solve as evolve, DeliveryLaw, EvolutionParams};
use crate::engine::Schedule;
use crate::error::EtdeError;
use crate::model::coupled::{self, CoupledSettings};
use crate::model::joint::LoopType;
use crate::model::network::{Csma, NetworkModel};
use crate::par::Par;
use crate::progress::Progress;

/// What the coupled model needs beyond the closed form's inputs.
#[derive(Debug, Clone, PartialEq)]
pub struct CoupledRegion {
    /// The plant's noise variance `Σw`.
    pub noise_var: f64,
    /// Delays `D` the thresholds are designed for (the last repeats).
    pub delays: usize,
    /// The evolutions' numerics.
    pub params: EvolutionParams,
}

/// The coupled model at one point for one plant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CoupledPoint {
    /// `s̄ = π(I,0)/τ`, the mean delivery probability of an event.
    pub delivery: f64,
    /// `π(I,0)`.
    pub reliability: f64,
    /// Model error of `π(I,0)` (`coupled::model_error`).
    pub reliability_model_error: f64,
    /// `λ*`, the decay rate of long failure runs.
    pub failure_run_rate: f64,
    /// Model error of `λ*`.
    pub failure_run_rate_model_error: f64,
}

/// Everything one plant at one grid point needs.
#[derive(Debug, Clone, Copy)]
pub struct PointInput<'a> {
    /// `|A|` (the sign does not change a scalar loop's figures).
    pub rho: f64,
    /// `p_γ`.
    pub p_event: f64,
    /// `pα`.
    pub persistence: f64,
    /// `M`.
    pub nodes: usize,
    /// `R`.
    pub attempts: usize,
    /// The model's settings.
    pub settings: &'a CoupledRegion,
}

/// The coupled model at `input`.
pub fn point(input: PointInput<'_>, progress: &Progress) -> Result<CoupledPoint, EtdeError> {
    let csma = Csma { persistence: vec![input.persistence; input.attempts], model: NetworkModel::Coupled };
    if input.p_event >= crate::tolerances::REGION_P_ALWAYS {
        let s = csma.state(&vec![1.0; input.nodes]).delivery[0];
        return Ok(CoupledPoint {
            delivery: s,
            reliability: s,
            reliability_model_error: 0.0,
            failure_run_rate: 1.0 - s,
            failure_run_rate_model_error: 0.0,
        });
    }
    let cr = input.settings;
    let lt = LoopType {
        a: input.rho,
        noise_var: cr.noise_var,
        schedule: Schedule::Targets(vec![input.p_event; cr.delays]),
        count: input.nodes,
        auto: false,
    };
    let net = coupled::solve(
        std::slice::from_ref(&lt),
        &csma,
        &cr.params,
        &CoupledSettings::default(),
        Par::Seq,
        progress,
    )?;
    let l = &net.loops[0];
    let reliability = reliability_under(&lt, &l.law, &cr.params, progress)?;
    let lower = reliability_under(&lt, &l.law_independent, &cr.params, progress)?;
    Ok(CoupledPoint {
        delivery: reliability / l.event_rate,
        reliability,
        reliability_model_error: coupled::model_error(reliability, lower),
        failure_run_rate: l.failure_run_rate,
        failure_run_rate_model_error: coupled::model_error(
            l.failure_run_rate,
            l.failure_run_rate_independent,
        ),
    })
}

/// `π(I,0)` of the loop on its refined grid under `law` (the figure
/// `etde thresholds` prints for the same job).
fn reliability_under(
    lt: &LoopType,
    law: &DeliveryLaw,
    params: &EvolutionParams,
    progress: &Progress,
) -> Result<f64, EtdeError> {
    let ev = evolve(&lt.under_law(law, params, None), Par::Seq, progress)?;
    Ok(ev.result.idle(law.at(0, 0)).pi_idle[0])
}
