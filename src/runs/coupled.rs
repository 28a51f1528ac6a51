//! The coupled network model's figures beside a job's: for
//! `network.model = "coupled"` the model error of the job's own figures
//! (their change under the next lower closure, times
//! [`crate::tolerances::COUPLED_MODEL_ERROR_FACTOR`]); for Bianchi's and
//! the exact model the real network's figures at the job's thresholds,
//! which their model leaves out.

use crate::engine::scalar::{solve, DeliveryLaw, EvolutionParams};
use crate::engine::Schedule;
use crate::error::EtdeError;
use crate::model::coupled::{self, CoupledNetwork};
use crate::model::joint::LoopType;
use crate::par::Par;
use crate::progress::Progress;

/// One loop's figures under a delivery law.
#[derive(Debug, Clone, PartialEq)]
pub struct Figures {
    /// `Δ_d`.
    pub thresholds: Vec<f64>,
    /// `p_γ,d`.
    pub p_event: Vec<f64>,
    /// `π(I,0)`.
    pub reliability: f64,
    /// `Σ_d π(I,d) Var φ_d` (`None` when its tail diverges or is undecided).
    pub expected_variance: Option<f64>,
}

/// The coupled model's figures of one loop with their model error.
#[derive(Debug, Clone, PartialEq)]
pub struct CoupledFigures {
    /// Under the counted closure's law.
    pub figures: Figures,
    /// Model error estimates per figure (`crate::model::coupled::model_error`;
    /// thresholds and `p_γ,d` per delay, over the common delays).
    pub model_error: Figures,
    /// `s_k` of the counted closure, `k = 0..=K`.
    pub by_run: Vec<f64>,
    /// The law by class.
    pub law: DeliveryLaw,
    /// `λ*`.
    pub failure_run_rate: f64,
}

/// One loop's evolution under `law` along `schedule` (the horizon `auto`
/// when asked: the thresholds' last value repeats, the targets' list is the
/// longest horizon).
pub(crate) fn figures(
    lt: &LoopType,
    law: &DeliveryLaw,
    params: &EvolutionParams,
    limit: Option<f64>,
    progress: &Progress,
) -> Result<Figures, EtdeError> {
    let ev = solve(&lt.under_law(law, params, limit), Par::Seq, progress)?;
    let r = ev.result;
    let horizon = ev.horizon.unwrap_or_else(|| r.horizon_monitor(law.at(0, 0), limit).estimate());
    Ok(Figures {
        reliability: r.idle(law.at(0, 0)).pi_idle[0],
        expected_variance: horizon.expected_variance.map(|v| v.value),
        thresholds: r.thresholds,
        p_event: r.p_event,
    })
}

/// The model error estimates, figure by figure (`coupled::model_error`).
fn model_error(a: &Figures, b: &Figures) -> Figures {
    let each =
        |x: &[f64], y: &[f64], f: fn(f64, f64) -> f64| x.iter().zip(y).map(|(p, q)| f(*p, *q)).collect();
    Figures {
        thresholds: each(&a.thresholds, &b.thresholds, coupled::model_error),
        p_event: each(&a.p_event, &b.p_event, coupled::model_error_p),
        reliability: coupled::model_error(a.reliability, b.reliability),
        expected_variance: a
            .expected_variance
            .zip(b.expected_variance)
            .map(|(p, q)| coupled::model_error(p, q)),
    }
}

/// The coupled figures of every loop type of `net`, along `types`' schedules.
pub(crate) fn coupled_figures(
    types: &[LoopType],
    net: &CoupledNetwork,
    params: &EvolutionParams,
    limits: &[Option<f64>],
    progress: &Progress,
) -> Result<Vec<CoupledFigures>, EtdeError> {
    types
        .iter()
        .zip(&net.loops)
        .zip(limits)
        .map(|((lt, l), &limit)| {
            let figures = figures(lt, &l.law, params, limit, progress)?;
            let lower = figures_like(lt, &l.law_independent, params, limit, &figures, progress)?;
            let mut model_error = model_error(&figures, &lower);
            if !lt.schedule.is_targets() {
                // Given thresholds carry no model error.
                model_error.thresholds.iter_mut().for_each(|e| *e = 0.0);
            }
            Ok(CoupledFigures {
                model_error,
                figures,
                by_run: l.by_run.clone(),
                law: l.law.clone(),
                failure_run_rate: l.failure_run_rate,
            })
        })
        .collect()
}

/// The lower closure's figures over the same horizon as `base` (so that
/// their differences compare like with like).
fn figures_like(
    lt: &LoopType,
    law: &DeliveryLaw,
    params: &EvolutionParams,
    limit: Option<f64>,
    base: &Figures,
    progress: &Progress,
) -> Result<Figures, EtdeError> {
    let d = base.p_event.len();
    let values = lt.schedule.values_to(d);
    let schedule = match lt.schedule {
        Schedule::Thresholds(_) => Schedule::Thresholds(values),
        Schedule::Targets(_) => Schedule::Targets(values),
    };
    let fixed = LoopType { schedule, auto: false, ..lt.clone() };
    let mut f = figures(&fixed, law, params, limit, progress)?;
    if lt.auto {
        // The tail beyond D as the base's horizon monitor continued it.
        let auto = figures(lt, law, params, limit, progress)?;
        f.expected_variance = auto.expected_variance;
        f.reliability = auto.reliability;
    }
    Ok(f)
}
