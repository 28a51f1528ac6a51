//! The coupled network's fixed point: each loop type's class-resolved
//! evolution under its delivery law `s_k` gives the network's view of the
//! loop (class masses and event probabilities); the counted closure
//! ([`crate::model::network::coupled`]) gives every type's `s_k` from the
//! views; iterate until the laws stop moving. The start is the exact
//! intra-period model's fixed point (one `s` for every `k`).

use crate::engine::markov::{event_rate, idle_distribution_by_delay};
use crate::engine::scalar::{
    solve as evolve, DeliveryLaw, DensitySelection, EvolutionParams, EvolutionRequest,
};
use crate::engine::Horizon;
use crate::error::EtdeError;
use crate::model::fixed_point::{FixedPointParams, StopReason};
use crate::model::joint::{self, LoopType};
use crate::model::network::coupled::{
    run_delivery_from, Closure, CoupledParams, CoupledType, LoopView, WarmStart,
};
use crate::model::network::{Csma, NetworkModel};
use crate::par::Par;
use crate::progress::Progress;

/// Settings of the coupled fixed point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CoupledSettings {
    /// Fresh states of a loop's view (delays from `fresh_cap` on pooled).
    pub fresh_cap: usize,
    /// Run lengths with a delivery of their own (`s_k`, `k < run_cap`; the
    /// last pools the longer runs).
    pub run_cap: usize,
    /// Fresh states of the view of a loop among the others.
    pub others_fresh_cap: usize,
    /// Run states of the view of a loop among the others.
    pub others_run_cap: usize,
    /// Stop when no `s_k` moves by more than this.
    pub tol: f64,
    /// Iterations at most.
    pub max_iters: usize,
    /// The closure's chain.
    pub chain: CoupledParams,
}

impl Default for CoupledSettings {
    fn default() -> Self {
        Self {
            fresh_cap: 8,
            run_cap: 16,
            others_fresh_cap: 8,
            others_run_cap: 8,
            tol: 1e-9,
            max_iters: 200,
            chain: CoupledParams::default(),
        }
    }
}

/// One loop type in the coupled network.
#[derive(Debug, Clone, PartialEq)]
pub struct CoupledLoop {
    /// The delivery of an event by the loop's class (fresh by delay, runs
    /// by length): what the class-resolved evolution reads.
    pub law: DeliveryLaw,
    /// `s_k`, `k = 0..=K`: the delivery by run length alone (`k = 0`
    /// pooling the fresh classes, `K` the longer runs).
    pub by_run: Vec<f64>,
    /// `λ*`, the decay rate of long failure runs (`1 − lim s_k`).
    pub failure_run_rate: f64,
    /// The same law by the next lower closure (the others independent
    /// given the loop's state), at the same views: the model-error
    /// indicator.
    pub law_independent: DeliveryLaw,
    /// `s_k` by the lower closure.
    pub by_run_independent: Vec<f64>,
    /// `λ*` by the lower closure.
    pub failure_run_rate_independent: f64,
    /// `τ`, events per period.
    pub event_rate: f64,
    /// The mean delivery probability of an event, `π(I,0)/τ`.
    pub delivery: f64,
}

/// The coupled network's fixed point.
#[derive(Debug, Clone, PartialEq)]
pub struct CoupledNetwork {
    /// Per loop type.
    pub loops: Vec<CoupledLoop>,
    /// Iterations of the fixed point.
    pub iterations: usize,
    /// The last largest change of an `s_k`.
    pub residual: f64,
    /// Why it stopped.
    pub reason: StopReason,
}

/// Periods of the closure's chain per iteration of the fixed point.
const INNER_PERIODS: usize = 10;

/// A type's evolution under `law`, and its view.
fn view_of(
    lt: &LoopType,
    law: &DeliveryLaw,
    evo: &EvolutionParams,
    settings: &CoupledSettings,
    progress: &Progress,
) -> Result<(LoopView, LoopView, f64, f64), EtdeError> {
    let req = EvolutionRequest::new(lt.a, lt.noise_var, law.at(0, 0), lt.schedule.clone())
        .params(*evo)
        .keep(DensitySelection::None)
        .law(law.clone());
    let req = if lt.auto { req.horizon(Horizon::Auto { limit: None }) } else { req };
    let ev = evolve(&req, Par::Seq, progress)?;
    let table =
        ev.result.classes.clone().ok_or_else(|| EtdeError::Numerics("the class table is missing".into()))?;
    let view = LoopView::from_classes(&table.mass, &table.p_next, settings.fresh_cap, settings.run_cap)?;
    let others = LoopView::from_classes(
        &table.mass,
        &table.p_next,
        settings.others_fresh_cap,
        settings.others_run_cap,
    )?;
    let idle = idle_distribution_by_delay(&ev.result.p_event, &table.delivery);
    let tau = event_rate(&idle, &ev.result.p_event);
    Ok((view, others, tau, idle.pi_idle[0] / tau))
}

/// Solve the coupled network for loop types `types` on `csma`.
pub fn solve(
    types: &[LoopType],
    csma: &Csma,
    evo: &EvolutionParams,
    settings: &CoupledSettings,
    progress: &Progress,
) -> Result<CoupledNetwork, EtdeError> {
    let exact = Csma { model: NetworkModel::Exact, ..csma.clone() };
    let start = joint::solve(types, &exact, evo, &FixedPointParams::default(), progress)?;
    let evo = &evo.coarse();
    let mut laws: Vec<DeliveryLaw> = start
        .delivery
        .iter()
        .map(|&s| DeliveryLaw { fresh: vec![s; settings.fresh_cap], run: vec![s; settings.run_cap] })
        .collect();
    let mut iterations = 0;
    let mut residual;
    let mut warm = WarmStart::default();
    let reason = loop {
        let views = types
            .iter()
            .zip(&laws)
            .map(|(lt, law)| view_of(lt, law, evo, settings, progress))
            .collect::<Result<Vec<_>, _>>()?;
        let ctypes: Vec<CoupledType<'_>> = views
            .iter()
            .zip(types)
            .map(|((v, o, ..), lt)| CoupledType { view: v, others_view: o, count: lt.count })
            .collect();
        // A few periods of the chain per iteration: the chain and the laws
        // converge together (the chain starts where it stopped).
        let inner = CoupledParams { failure_run_rate: false, max_iters: INNER_PERIODS, ..settings.chain };
        let next = run_delivery_from(&csma.persistence, &ctypes, &inner, Closure::Counted, &mut warm)?;
        let new: Vec<DeliveryLaw> = next.iter().map(|n| fixed_shape(&n.law, settings)).collect();
        residual = crate::reduce::max_nan(
            new.iter().zip(&laws).flat_map(|(n, l)| n.values().zip(l.values()).map(|(a, b)| (a - b).abs())),
        );
        iterations += 1;
        tracing::debug!(iterations, residual, "coupled fixed point");
        laws = new;
        if !residual.is_finite() {
            break StopReason::Diverged;
        }
        if residual <= settings.tol && next.iter().all(|r| r.reason == StopReason::Converged) {
            break StopReason::Converged;
        }
        if iterations >= settings.max_iters {
            break StopReason::MaxIters;
        }
    };
    finish(types, csma, evo, settings, laws, (iterations, residual, reason), &mut warm, progress)
}

/// `law` with `fresh_cap` fresh and `run_cap` run values (the last
/// repeated): every iterate has one shape.
fn fixed_shape(law: &DeliveryLaw, settings: &CoupledSettings) -> DeliveryLaw {
    let pad = |v: &[f64], n: usize| -> Vec<f64> {
        let last = v.last().copied().unwrap_or(1.0);
        (0..n).map(|i| v.get(i).copied().unwrap_or(last)).collect()
    };
    DeliveryLaw { fresh: pad(&law.fresh, settings.fresh_cap), run: pad(&law.run, settings.run_cap) }
}

/// The converged laws' views once more: both closures' `λ*`, the lower
/// closure's law, the event rates.
fn finish(
    types: &[LoopType],
    csma: &Csma,
    evo: &EvolutionParams,
    settings: &CoupledSettings,
    laws: Vec<DeliveryLaw>,
    (iterations, residual, reason): (usize, f64, StopReason),
    warm: &mut WarmStart,
    progress: &Progress,
) -> Result<CoupledNetwork, EtdeError> {
    let views = types
        .iter()
        .zip(&laws)
        .map(|(lt, law)| view_of(lt, law, evo, settings, progress))
        .collect::<Result<Vec<_>, _>>()?;
    let ctypes: Vec<CoupledType<'_>> = views
        .iter()
        .zip(types)
        .map(|((v, o, ..), lt)| CoupledType { view: v, others_view: o, count: lt.count })
        .collect();
    let counted = run_delivery_from(&csma.persistence, &ctypes, &settings.chain, Closure::Counted, warm)?;
    let lower = run_delivery_from(
        &csma.persistence,
        &ctypes,
        &settings.chain,
        Closure::Independent,
        &mut warm.clone(),
    )?;
    let loops = laws
        .into_iter()
        .zip(&views)
        .zip(counted.iter().zip(&lower))
        .map(|((law, (_, _, tau, s)), (c, i))| CoupledLoop {
            law,
            by_run: c.by_run.clone(),
            failure_run_rate: c.failure_run_rate,
            law_independent: fixed_shape(&i.law, settings),
            by_run_independent: i.by_run.clone(),
            failure_run_rate_independent: i.failure_run_rate,
            event_rate: *tau,
            delivery: *s,
        })
        .collect();
    Ok(CoupledNetwork { loops, iterations, residual, reason })
}
