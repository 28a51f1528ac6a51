//! Validation of a job for `etde simulate`: builds the engine's
//! [`SimulateSpec`](crate::simulate::spec::SimulateSpec).

use super::evolve::{system_tables, thresholds as threshold_list, type_counts};
use super::job::{JobFile, ScalarOrList, ScalarOrMatrix, SimulateSpec as SimulateTable, SystemSpec};
use super::matrix::{matrix, order_of};
use super::network::{network, NetworkRules};
use super::numerics::max_memory;
use super::range::{int_in, int_or, probability, seed as seed_of, Unit};
use crate::error::{invalid, EtdeError};
use crate::simulate::spec::{SimLoop, SimTrigger, SimulateSpec, ThresholdSource};
use crate::tolerances::{SEMIDEFINITE_TOL, SYMMETRY_TOL};
use nalgebra::DMatrix;

fn sim_loop(spec: &SystemSpec, table: &str, count: usize) -> Result<SimLoop, EtdeError> {
    let a_spec = spec
        .a
        .as_ref()
        .ok_or_else(|| EtdeError::Missing { key: format!("{table}.A"), why: "the plant is needed".into() })?;
    let n = order_of(a_spec, &format!("{table}.A"))?;
    let a = matrix(Some(a_spec), &format!("{table}.A"), n, n, false)?.unwrap_or_else(|| DMatrix::zeros(n, n));
    let noise_cov =
        matrix(spec.noise_cov.as_ref(), &format!("{table}.noise_cov"), n, n, false)?.ok_or_else(|| {
            EtdeError::Missing {
                key: format!("{table}.noise_cov"),
                why: "the noise covariance is needed".into(),
            }
        })?;
    if (&noise_cov - noise_cov.transpose()).abs().max() > SYMMETRY_TOL * noise_cov.abs().max()
        || noise_cov.clone().cholesky().is_none()
    {
        return Err(invalid(
            &format!("{table}.noise_cov"),
            "not symmetric positive definite",
            "a covariance: symmetric, positive definite (a number > 0 in 1-D)",
        ));
    }
    let m_in = match &spec.b {
        Some(ScalarOrMatrix::Matrix(r)) => r.first().map(|row| row.len()).unwrap_or(0).max(1),
        _ => n,
    };
    let b = matrix(spec.b.as_ref(), &format!("{table}.B"), n, m_in, true)?
        .unwrap_or_else(|| DMatrix::identity(n, m_in));
    let q = matrix(spec.q_cost.as_ref(), &format!("{table}.Q"), n, n, true)?
        .unwrap_or_else(|| DMatrix::identity(n, n));
    let r = matrix(spec.r_cost.as_ref(), &format!("{table}.R"), m_in, m_in, true)?
        .unwrap_or_else(|| DMatrix::identity(m_in, m_in));
    let gain = matrix(spec.gain.as_ref(), &format!("{table}.L"), m_in, n, false)?;
    // LQ costs: Q symmetric positive semidefinite, R symmetric positive
    // definite (else the Riccati equation has no meaning).
    let symmetric =
        |m: &DMatrix<f64>| (m - m.transpose()).abs().max() <= SYMMETRY_TOL * m.abs().max().max(1.0);
    if !symmetric(&q)
        || q.clone().symmetric_eigenvalues().iter().any(|&e| e < -SEMIDEFINITE_TOL * q.abs().max().max(1.0))
    {
        return Err(invalid(
            &format!("{table}.Q"),
            "not symmetric positive semidefinite",
            "a state cost: symmetric with eigenvalues >= 0 (a number >= 0 in 1-D)",
        ));
    }
    if !symmetric(&r) || r.clone().cholesky().is_none() {
        return Err(invalid(
            &format!("{table}.R"),
            "not symmetric positive definite",
            "an input cost: symmetric positive definite (a number > 0 in 1-D)",
        ));
    }
    if gain.is_none()
        && b.iter().all(|&x| x == 0.0)
        && a.clone().complex_eigenvalues().iter().any(|e| e.norm() >= 1.0)
    {
        return Err(invalid(
            &format!("{table}.B"),
            "0",
            &format!(
                "an input matrix that can stabilise the plant (ρ(A) >= 1 needs control), or give {table}.L"
            ),
        ));
    }
    Ok(SimLoop { a, b, noise_cov, q, r, gain, count })
}

/// Validate a parsed job for `simulate`.
pub fn simulate_job(job: &JobFile) -> Result<SimulateSpec, EtdeError> {
    let (tables, heterogeneous) = system_tables(job, "simulate")?;
    let counts = type_counts(&tables, heterogeneous)?;
    let net =
        network(job.network.as_ref(), &NetworkRules::SIMULATE, heterogeneous.then(|| counts.iter().sum()))?;
    let fixed_delivery = net.check_delivery;
    let (csma, nodes) = net.into_csma()?;
    let counts = if heterogeneous { counts } else { vec![nodes] };
    let loops =
        tables.iter().zip(&counts).map(|((s, t), &c)| sim_loop(s, t, c)).collect::<Result<Vec<_>, _>>()?;
    let sim = job.simulate.as_ref().ok_or_else(|| EtdeError::Missing {
        key: "simulate".into(),
        why: "give [simulate] with periods, warmup, replications and seed".into(),
    })?;
    let run = run_settings(sim, nodes)?;
    check_sizes(job, &run, nodes)?;
    let trigger = trigger_of(job, sim)?;
    let thresholds = threshold_source(job, sim, &trigger, &tables, &loops)?;
    Ok(SimulateSpec {
        loops,
        heterogeneous,
        persistence: csma.persistence,
        periods: run.periods,
        warmup: run.warmup,
        replications: run.replications,
        seed: run.seed,
        traces: run.traces,
        trigger,
        thresholds,
        max_delay: run.max_delay,
        fixed_delivery,
        model: csma.model,
    })
}

/// The `[simulate]` run settings.
struct RunSettings {
    periods: usize,
    warmup: usize,
    replications: usize,
    seed: u64,
    traces: usize,
    max_delay: usize,
}

fn run_settings(sim: &SimulateTable, nodes: usize) -> Result<RunSettings, EtdeError> {
    let periods = int_or(sim.periods, "simulate.periods", 1, 1 << 40, 20_000)?;
    let warmup = sim.warmup.unwrap_or(200);
    if warmup < 0 || warmup as usize >= periods {
        return Err(invalid(
            "simulate.warmup",
            warmup,
            &format!("an integer in 0..periods (periods = {periods})"),
        ));
    }
    Ok(RunSettings {
        periods,
        warmup: warmup as usize,
        replications: int_or(sim.replications, "simulate.replications", 1, 1 << 30, 40)?,
        seed: seed_of("simulate.seed", sim.seed.unwrap_or(7))?,
        traces: int_in("simulate.traces", sim.traces.unwrap_or(0), 0, nodes as i64)?,
        max_delay: int_or(sim.max_delay, "simulate.max_delay", 1, 100_000, 60)?,
    })
}

/// Sizes the input drives, checked before anything is allocated: traces
/// (traces × periods), per-replication statistics (replications × nodes ×
/// delay bins), and the work itself.
fn check_sizes(job: &JobFile, run: &RunSettings, nodes: usize) -> Result<(), EtdeError> {
    let limit = max_memory(job)?;
    let traces = 8.0 * run.traces as f64 * run.periods as f64;
    crate::limits::check_memory("simulate.traces", run.traces, traces, limit)?;
    let stats = 40.0 * run.replications as f64 * nodes as f64 * run.max_delay as f64;
    crate::limits::check_memory("simulate.replications", run.replications, stats, limit)?;
    crate::limits::check_node_periods(nodes, run.periods, run.replications)
}

/// `simulate.trigger`: the thresholds, or Bernoulli events with the
/// constant policy's `p_event`.
fn trigger_of(job: &JobFile, sim: &SimulateTable) -> Result<SimTrigger, EtdeError> {
    match sim.trigger.as_deref() {
        None | Some("threshold") => Ok(SimTrigger::Threshold),
        Some("bernoulli") => match job.policy.as_ref().map(|p| (p.kind.as_str(), &p.p_event)) {
            Some(("constant", Some(ScalarOrList::Scalar(p)))) => {
                Ok(SimTrigger::Bernoulli(probability("policy.p_event", *p, Unit::Open)?))
            }
            _ => Err(EtdeError::Missing {
                key: "policy.p_event".into(),
                why: "trigger = \"bernoulli\" needs [policy] kind = \"constant\" with p_event".into(),
            }),
        },
        Some(other) => {
            Err(invalid("simulate.trigger", format!("{other:?}"), "\"threshold\" or \"bernoulli\""))
        }
    }
}

/// Where the thresholds come from: a design file, the job's values, or its
/// `[policy]` (one source only).
fn threshold_source(
    job: &JobFile,
    sim: &SimulateTable,
    trigger: &SimTrigger,
    specs: &[(&SystemSpec, String)],
    loops: &[SimLoop],
) -> Result<ThresholdSource, EtdeError> {
    if *trigger != SimTrigger::Threshold {
        return Ok(ThresholdSource::None);
    }
    if let Some(f) = &sim.thresholds_file {
        let given = job.thresholds.as_ref().is_some_and(|t| t.values.is_some())
            || specs.iter().any(|(s, _)| s.thresholds.is_some() || s.policy.is_some());
        if job.policy.is_some() || given {
            return Err(invalid(
                "simulate.thresholds_file",
                f,
                "the only source of thresholds: remove [policy] / thresholds values, or the file",
            ));
        }
        return Ok(ThresholdSource::File(f.clone()));
    }
    let given: Vec<Option<Vec<f64>>> = specs
        .iter()
        .map(|(s, t)| match (&s.thresholds, &job.thresholds) {
            (Some(th), _) => threshold_list(th, &format!("{t}.thresholds")).map(|(v, _)| Some(v)),
            (None, Some(th)) if th.values.is_some() => threshold_list(th, "thresholds").map(|(v, _)| Some(v)),
            _ => Ok(None),
        })
        .collect::<Result<_, _>>()?;
    if given.iter().all(Option::is_some) {
        Ok(ThresholdSource::Given(given.into_iter().flatten().collect()))
    } else if job.policy.is_some() || specs.iter().all(|(s, _)| s.policy.is_some()) {
        if loops.iter().any(|l| l.a.nrows() > 1) {
            return Err(EtdeError::Unsupported(
                "designing thresholds from [policy] for plants of order n > 1; give thresholds values".into(),
            ));
        }
        Ok(ThresholdSource::Policy)
    } else {
        Err(EtdeError::Missing {
            key: "thresholds".into(),
            why: "give [thresholds] values, a [policy] to design them, or simulate.thresholds_file".into(),
        })
    }
}
