//! `etde simulate`: the Monte Carlo referee, with the analytic predictions
//! of both network models beside it.

use crate::config::{self, JobFile, SimTrigger, SimulateJob, ThresholdSource};
use crate::engine::scalar::{solve, DensitySelection, EvolutionParams, EvolutionRequest};
use crate::engine::{Horizon, Schedule};
use crate::error::EtdeError;
use crate::model::fixed_point::FixedPointParams;
use crate::model::joint::{self, LoopType};
use crate::model::network::{Csma, NetworkModel};
use crate::par::Par;
use crate::progress::Progress;
use crate::simulate::run::{simulate, SimResult};

/// Analytic predictions for one loop type (scalar plants only).
#[derive(Debug, Clone)]
pub struct Prediction {
    /// Reliability `π(I,0)` under Bianchi's decoupling.
    pub reliability_bianchi: f64,
    /// Reliability under the exact intra-period model.
    pub reliability_exact: f64,
    /// `p_γ,d` from the density evolution at the Bianchi delivery (threshold trigger).
    pub p_event_bianchi: Vec<f64>,
    /// `p_γ,d` at the exact model's delivery.
    pub p_event_exact: Vec<f64>,
    /// Expected predicted-error variance `Σ π(I,d) Var φ_d` over `d ≤ D` (Bianchi).
    pub variance_bianchi: Option<f64>,
    /// The same at the exact model's delivery probability.
    pub variance_exact: Option<f64>,
    /// The coupled network model's predictions (`None` when they could
    /// not be computed: a warning says why).
    pub coupled: Option<CoupledPrediction>,
}

/// The coupled network model beside the simulation, for one loop type.
#[derive(Debug, Clone)]
pub struct CoupledPrediction {
    /// `π(I,0)`.
    pub reliability: f64,
    /// `p_γ,d`.
    pub p_event: Vec<f64>,
    /// `Σ_d π(I,d) Var φ_d` (`None` when its tail diverges).
    pub variance: Option<f64>,
    /// The model error estimate of the variance (`crate::model::coupled::model_error`).
    pub variance_model_error: Option<f64>,
    /// `s_k`, `k = 0..=K`.
    pub by_run: Vec<f64>,
    /// `λ*`.
    pub failure_run_rate: f64,
}

impl Prediction {
    /// `(reliability, p_event, variance)` of `model` (the job's, for the
    /// printed columns).
    pub fn of(&self, model: NetworkModel) -> (f64, &[f64], Option<f64>) {
        match model {
            NetworkModel::Bianchi => (self.reliability_bianchi, &self.p_event_bianchi, self.variance_bianchi),
            NetworkModel::Exact => (self.reliability_exact, &self.p_event_exact, self.variance_exact),
            NetworkModel::Coupled => match &self.coupled {
                Some(c) => (c.reliability, &c.p_event, c.variance),
                None => (self.reliability_exact, &self.p_event_exact, self.variance_exact),
            },
        }
    }
}

/// Everything `etde simulate` produces.
#[derive(Debug, Clone)]
pub struct SimulateOutput {
    /// The validated job.
    pub job: SimulateJob,
    /// Thresholds per loop type (empty for the Bernoulli trigger).
    pub thresholds: Vec<Vec<f64>>,
    /// The simulation.
    pub result: SimResult,
    /// Predictions per loop type, when all plants are scalar.
    pub predictions: Option<Vec<Prediction>>,
    /// Seconds of simulation compute.
    pub seconds: f64,
    /// Threads the simulation ran on.
    pub threads: usize,
}

/// Resolve the thresholds (given, or from the policy), simulate and predict.
pub(crate) fn run_simulate(
    parsed: &JobFile,
    job: SimulateJob,
    par: Par,
    progress: &Progress,
) -> Result<SimulateOutput, EtdeError> {
    let thresholds = match &job.thresholds {
        ThresholdSource::Given(t) => t.clone(),
        ThresholdSource::File(p) => {
            return Err(EtdeError::Unsupported(format!(
                "simulate.thresholds_file = {p:?}: read the file first (commands::Simulate does, with \
                 output::read_thresholds_file) and pass the thresholds as given"
            )))
        }
        ThresholdSource::None => vec![],
        ThresholdSource::Policy => {
            let tj = config::thresholds_job(parsed)?;
            let out = super::run_thresholds(tj, par, progress)?;
            out.loops.iter().map(|l| l.result.thresholds.clone()).collect()
        }
    };
    let t0 = std::time::Instant::now();
    let result = simulate(&job, &thresholds, par, progress)?;
    let seconds = t0.elapsed().as_secs_f64();
    for (k, t) in result.types.iter().enumerate() {
        for (what, v) in [
            ("reliability", t.reliability.value),
            ("E|x|^2", t.state2.value),
            ("E|x - x_hat|^2", t.est2.value),
            ("E|x - x_hat_s|^2", t.pred2.value),
        ] {
            if !v.is_finite() {
                return Err(EtdeError::Numerics(format!(
                    "the simulated loop {} gives {what} = {v}: the closed loop diverges (check the controller \
                     gain L, Q and R, and the thresholds); nothing was written",
                    k + 1
                )));
            }
        }
    }
    crate::simulate::run::check_finite(&result)?;
    let scalar = job.loops.iter().all(|l| l.a.nrows() == 1 && l.b.ncols() == 1);
    // The analytic side-prediction must not throw the finished Monte Carlo
    // away: a failure there is a warning, and the file says it is absent.
    let predictions = if scalar && job.fixed_delivery.is_none() {
        match predict(&job, &thresholds, progress) {
            Ok(p) => Some(p),
            Err(e) => {
                tracing::warn!("the analytic prediction beside the simulation failed and is left out: {e}");
                None
            }
        }
    } else {
        None
    };
    Ok(SimulateOutput { job, thresholds, result, predictions, seconds, threads: par.threads() })
}

fn predict(
    job: &SimulateJob,
    thresholds: &[Vec<f64>],
    progress: &Progress,
) -> Result<Vec<Prediction>, EtdeError> {
    let evo = EvolutionParams::default();
    let fp = FixedPointParams::default();
    let types: Vec<(f64, f64)> = job.loops.iter().map(|l| (l.a[(0, 0)], l.noise_cov[(0, 0)])).collect();
    let per_model = |model: NetworkModel| -> Result<Vec<(f64, f64)>, EtdeError> {
        let csma = Csma { persistence: job.persistence.clone(), model };
        match job.trigger {
            SimTrigger::Bernoulli(p) => {
                let st = csma.state(&vec![p; job.nodes()]);
                let mut first = 0;
                Ok(job
                    .loops
                    .iter()
                    .map(|l| {
                        let s = st.delivery[first];
                        first += l.count;
                        (p * s, s)
                    })
                    .collect())
            }
            SimTrigger::Threshold => {
                let sol =
                    joint::solve(&simulated_types(job, thresholds, &types), &csma, &evo, &fp, progress)?;
                Ok(sol.delivery.iter().zip(&sol.event_rate).map(|(s, t)| (s * t, *s)).collect())
            }
        }
    };
    let bianchi = per_model(NetworkModel::Bianchi)?;
    let exact = per_model(NetworkModel::Exact)?;
    let variance_at = |k: usize, a: f64, q: f64, s: f64| -> Result<(Vec<f64>, f64), EtdeError> {
        let req = EvolutionRequest::new(a, q, s, Schedule::Thresholds(thresholds[k].clone()))
            .params(evo)
            .keep(DensitySelection::None)
            .horizon(Horizon::Auto { limit: None });
        let r = solve(&req, Par::Seq, progress)?.result;
        let idle = crate::engine::markov::idle_distribution(&r.p_event, s);
        let v: f64 = idle.pi_idle.iter().zip(&r.variance_predicted).map(|(p, v)| p * v).sum();
        Ok((r.p_event, v))
    };
    let coupled = match job.trigger {
        SimTrigger::Threshold => match coupled_predictions(job, thresholds, &types, &evo, progress) {
            Ok(c) => c.into_iter().map(Some).collect(),
            Err(e) => {
                tracing::warn!("the coupled network model beside the simulation is left out: {e}");
                vec![None; types.len()]
            }
        },
        SimTrigger::Bernoulli(_) => vec![None; types.len()],
    };
    let mut out = Vec::new();
    for (k, ((a, q), (rb, sb))) in types.iter().zip(&bianchi).enumerate() {
        let (p_event, p_event_exact, variance, variance_exact) = match job.trigger {
            SimTrigger::Threshold => {
                let (p, v) = variance_at(k, *a, *q, *sb)?;
                let (pe, ve) = variance_at(k, *a, *q, exact[k].1)?;
                (p, pe, Some(v), Some(ve))
            }
            SimTrigger::Bernoulli(p) => (vec![p; job.max_delay], vec![p; job.max_delay], None, None),
        };
        out.push(Prediction {
            reliability_bianchi: *rb,
            reliability_exact: exact[k].0,
            p_event_bianchi: p_event,
            p_event_exact,
            variance_bianchi: variance,
            variance_exact,
            coupled: coupled[k].clone(),
        });
    }
    Ok(out)
}

/// The simulated loop types at their thresholds, for the models'
/// predictions: the simulation repeats the last threshold for ever, so
/// does the prediction (horizon by `horizon_tol`).
fn simulated_types(job: &SimulateJob, thresholds: &[Vec<f64>], types: &[(f64, f64)]) -> Vec<LoopType> {
    types
        .iter()
        .zip(&job.loops)
        .zip(thresholds)
        .map(|(((a, q), l), th)| LoopType {
            auto: true,
            a: *a,
            noise_var: *q,
            schedule: Schedule::Thresholds(th.clone()),
            count: l.count,
        })
        .collect()
}

/// The coupled model at the simulated thresholds (the last repeating), for
/// every loop type: its laws, then each type's evolution under its law and
/// under the lower closure's (the model-error indicator).
fn coupled_predictions(
    job: &SimulateJob,
    thresholds: &[Vec<f64>],
    types: &[(f64, f64)],
    evo: &EvolutionParams,
    progress: &Progress,
) -> Result<Vec<CoupledPrediction>, EtdeError> {
    let lt = simulated_types(job, thresholds, types);
    let csma = Csma { persistence: job.persistence.clone(), model: NetworkModel::Coupled };
    let net = crate::model::coupled::solve(&lt, &csma, evo, &Default::default(), Par::Seq, progress)?;
    let under = |k: usize,
                 law: &crate::engine::scalar::DeliveryLaw|
     -> Result<(f64, Vec<f64>, Option<f64>), EtdeError> {
        let req = EvolutionRequest::new(
            types[k].0,
            types[k].1,
            law.at(0, 0),
            Schedule::Thresholds(thresholds[k].clone()),
        )
        .params(*evo)
        .keep(DensitySelection::None)
        .horizon(Horizon::Auto { limit: None })
        .law(law.clone());
        let ev = solve(&req, Par::Seq, progress)?;
        let r = ev.result;
        let idle = r.idle(law.at(0, 0));
        let v = ev.horizon.and_then(|h| h.expected_variance).map(|v| v.value);
        Ok((idle.pi_idle[0], r.p_event, v))
    };
    net.loops
        .iter()
        .enumerate()
        .map(|(k, l)| {
            let (reliability, p_event, variance) = under(k, &l.law)?;
            let (_, _, lower) = under(k, &l.law_independent)?;
            Ok(CoupledPrediction {
                reliability,
                p_event,
                variance,
                variance_model_error: variance
                    .zip(lower)
                    .map(|(a, b)| crate::model::coupled::model_error(a, b)),
                by_run: l.by_run.clone(),
                failure_run_rate: l.failure_run_rate,
            })
        })
        .collect()
}
