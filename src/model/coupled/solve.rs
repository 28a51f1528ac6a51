//! The coupled fixed point: iterate the loops' class-resolved evolutions
//! and the counted closure until the delivery laws stop moving.

use super::{CoupledLoop, CoupledNetwork, CoupledSettings};
use crate::engine::markov::{event_rate, idle_distribution_by_delay};
use crate::engine::scalar::{solve as evolve, DeliveryLaw, EvolutionParams};
use crate::error::EtdeError;
use crate::model::anderson::Anderson;
use crate::model::fixed_point::{FixedPointParams, StopReason};
use crate::model::joint::{self, LoopType};
use crate::model::network::coupled::{
    run_delivery_from, Closure, CoupledParams, CoupledType, LoopView, WarmStart,
};
use crate::model::network::{Csma, NetworkModel};
use crate::par::Par;
use crate::progress::Progress;

/// Refuse, before any evolution, loops whose class-resolved evolutions
/// would cost more than [`crate::tolerances::COUPLED_MAX_WORK`] each.
fn check_work(
    types: &[LoopType],
    evo: &EvolutionParams,
    settings: &CoupledSettings,
) -> Result<(), EtdeError> {
    for (k, lt) in types.iter().enumerate() {
        let (values, extra) = match &lt.schedule {
            crate::engine::Schedule::Thresholds(t) => (t.clone(), if lt.auto { 20 } else { 0 }),
            crate::engine::Schedule::Targets(t) => (vec![0.0; t.len()], 0),
        };
        if values.iter().all(|&v| v == 0.0) {
            continue;
        }
        let d = values.len() + extra;
        let problem = crate::engine::scalar::EvolutionProblem {
            a: lt.a,
            noise_var: lt.noise_var,
            thresholds: lt.schedule.values_to(d),
            delivery: 1.0,
        };
        let work = crate::engine::scalar::class_evolution_work(&problem, &evo.coarse(), settings.run_cap + 1);
        if work > crate::tolerances::COUPLED_MAX_WORK {
            return Err(EtdeError::Numerics(format!(
                "the coupled network model would need about {work:.1e} operations per evolution of loop type {} \
                 (thresholds up to {:.4e} on a plant with |A| = {}, {d} delays): more than {:.0e}; lower the \
                 largest threshold or the horizon, or measure the real network with etde simulate",
                k + 1,
                crate::reduce::max_nan(problem.thresholds.iter().copied()),
                lt.a.abs(),
                crate::tolerances::COUPLED_MAX_WORK
            )));
        }
    }
    Ok(())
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
    let ev = evolve(&lt.under_law(law, evo, None), Par::Seq, progress)?;
    let table = ev
        .result
        .classes
        .clone()
        .ok_or_else(|| EtdeError::Internal("the coupled evolution kept no class table".into()))?;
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

/// Solve the coupled network for loop types `types` on `csma`; `par` runs
/// the final counted and lower closures side by side (the results do not
/// depend on it).
pub fn solve(
    types: &[LoopType],
    csma: &Csma,
    evo: &EvolutionParams,
    settings: &CoupledSettings,
    par: Par,
    progress: &Progress,
) -> Result<CoupledNetwork, EtdeError> {
    check_work(types, evo, settings)?;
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
    let mut accel = Anderson::new(ANDERSON_MEMORY);
    let reason = loop {
        let views = views_of(types, &laws, evo, settings, progress)?;
        let ctypes = chain_types(&views, types);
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
        let x: Vec<f64> = laws.iter().flat_map(|l| l.values()).collect();
        let g: Vec<f64> = new.iter().flat_map(|l| l.values()).collect();
        let mut flat = accel.step(&x, &g).into_iter();
        laws = new
            .iter()
            .map(|l| DeliveryLaw {
                fresh: l.fresh.iter().map(|_| clamp_delivery(flat.next())).collect(),
                run: l.run.iter().map(|_| clamp_delivery(flat.next())).collect(),
            })
            .collect();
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
    let loops = finish(types, csma, evo, settings, laws, &mut warm, par, progress)?;
    Ok(CoupledNetwork { loops, iterations, residual, reason })
}

/// Iterates remembered by the Anderson acceleration of the laws.
const ANDERSON_MEMORY: usize = 3;

/// An accelerated delivery probability kept inside `(0, 1]`.
/// Each loop type's views ([`view_of`]) under its delivery law.
fn views_of(
    types: &[LoopType],
    laws: &[DeliveryLaw],
    evo: &EvolutionParams,
    settings: &CoupledSettings,
    progress: &Progress,
) -> Result<Vec<(LoopView, LoopView, f64, f64)>, EtdeError> {
    types.iter().zip(laws).map(|(lt, law)| view_of(lt, law, evo, settings, progress)).collect()
}

/// The chain's loop types over their views.
fn chain_types<'a>(views: &'a [(LoopView, LoopView, f64, f64)], types: &[LoopType]) -> Vec<CoupledType<'a>> {
    views
        .iter()
        .zip(types)
        .map(|((v, o, ..), lt)| CoupledType { view: v, others_view: o, count: lt.count })
        .collect()
}

fn clamp_delivery(s: Option<f64>) -> f64 {
    s.unwrap_or(1.0).clamp(crate::tolerances::COUPLED_DELIVERY_FLOOR, 1.0)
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
#[allow(clippy::too_many_arguments)]
fn finish(
    types: &[LoopType],
    csma: &Csma,
    evo: &EvolutionParams,
    settings: &CoupledSettings,
    laws: Vec<DeliveryLaw>,
    warm: &mut WarmStart,
    par: Par,
    progress: &Progress,
) -> Result<Vec<CoupledLoop>, EtdeError> {
    let views = views_of(types, &laws, evo, settings, progress)?;
    let ctypes = chain_types(&views, types);
    let mut lower_warm = warm.clone();
    let (counted, lower) = par.join(
        || run_delivery_from(&csma.persistence, &ctypes, &settings.chain, Closure::Counted, warm),
        || {
            run_delivery_from(
                &csma.persistence,
                &ctypes,
                &settings.chain,
                Closure::Independent,
                &mut lower_warm,
            )
        },
    );
    let (counted, lower) = (counted?, lower?);
    Ok(laws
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
        .collect())
}
