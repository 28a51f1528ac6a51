//! Validation of a job for `etde simulate`.

use super::evolve::{int_in, thresholds as threshold_list};
use super::job::{JobFile, ScalarOrList, ScalarOrMatrix, SystemSpec};
use super::matrix::{matrix, order_of};
use crate::error::{invalid, EtdeError};
use nalgebra::DMatrix;

/// How events are triggered in the simulation.
#[derive(Debug, Clone, PartialEq)]
pub enum SimTrigger {
    /// `‖x − x̂^s‖ > Δ_d` (the real scheduler).
    Threshold,
    /// Independent Bernoulli(`p`) events every period (test mode).
    Bernoulli(f64),
}

/// Where the thresholds come from.
#[derive(Debug, Clone, PartialEq)]
pub enum ThresholdSource {
    /// Given in the job (per loop type).
    Given(Vec<Vec<f64>>),
    /// Designed from `[policy]` with the network model (like `etde thresholds`).
    Policy,
    /// Read from a `thresholds` output file.
    File(String),
    /// Not needed (Bernoulli trigger).
    None,
}

/// One loop type of a simulation.
#[derive(Debug, Clone, PartialEq)]
pub struct SimLoop {
    /// `A` (n × n).
    pub a: DMatrix<f64>,
    /// `B` (n × m).
    pub b: DMatrix<f64>,
    /// `Σw` (n × n).
    pub noise_cov: DMatrix<f64>,
    /// `Q` (n × n).
    pub q: DMatrix<f64>,
    /// `R` (m × m).
    pub r: DMatrix<f64>,
    /// `L` (m × n) when given.
    pub gain: Option<DMatrix<f64>>,
    /// Identical loops of this type.
    pub count: usize,
}

/// A validated `simulate` job.
#[derive(Debug, Clone, PartialEq)]
pub struct SimulateJob {
    /// Loop types in job-file order.
    pub loops: Vec<SimLoop>,
    /// Check mode (`network.delivery = s`): events delivered with
    /// probability `s` independently, no contention.
    pub fixed_delivery: Option<f64>,
    /// Whether `[[systems]]` was used.
    pub heterogeneous: bool,
    /// `pα,r`, `r = 1..=R`.
    pub persistence: Vec<f64>,
    /// Periods per replication.
    pub periods: usize,
    /// Periods discarded at the start.
    pub warmup: usize,
    /// Independent networks.
    pub replications: usize,
    /// Seed.
    pub seed: u64,
    /// State traces kept (first nodes of replication 0).
    pub traces: usize,
    /// Trigger.
    pub trigger: SimTrigger,
    /// Thresholds.
    pub thresholds: ThresholdSource,
    /// Largest delay with its own bin.
    pub max_delay: usize,
    /// `network.model`: the model of the analytic columns beside the
    /// simulation (both are computed and stored).
    pub model: crate::model::network::NetworkModel,
}

impl SimulateJob {
    /// Total number of nodes `M`.
    pub fn nodes(&self) -> usize {
        self.loops.iter().map(|l| l.count).sum()
    }
}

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
    if (&noise_cov - noise_cov.transpose()).abs().max() > 1e-12 * noise_cov.abs().max()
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
    let symmetric = |m: &DMatrix<f64>| (m - m.transpose()).abs().max() <= 1e-12 * m.abs().max().max(1.0);
    if !symmetric(&q)
        || q.clone().symmetric_eigenvalues().iter().any(|&e| e < -1e-12 * q.abs().max().max(1.0))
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
pub fn simulate_job(job: &JobFile) -> Result<SimulateJob, EtdeError> {
    let net = job.network.as_ref().ok_or_else(|| EtdeError::Missing {
        key: "network".into(),
        why: "`simulate` needs [network] with nodes, persistence and attempts".into(),
    })?;
    if net.busy.is_some() {
        return Err(invalid(
            "network.busy",
            "given",
            "not used by `simulate`, which simulates the real network; remove it (network.delivery = s is the check mode)",
        ));
    }
    // Check mode: each event delivered with probability s, independently
    // (the density evolution's assumption), instead of CSMA contention.
    let fixed_delivery = match net.delivery {
        None => None,
        Some(s) if s.is_finite() && s > 0.0 && s <= 1.0 => Some(s),
        Some(s) => return Err(invalid("network.delivery", s, "a probability in (0, 1]")),
    };
    let (loops, heterogeneous) = match (&job.system, &job.systems) {
        (Some(_), Some(_)) => {
            return Err(invalid(
                "systems",
                "given together with [system]",
                "either one [system] or [[systems]] tables",
            ))
        }
        (Some(s), None) => {
            let m = int_in(
                "network.nodes",
                net.nodes.ok_or_else(|| EtdeError::Missing {
                    key: "network.nodes".into(),
                    why: "M identical loops share the network".into(),
                })?,
                1,
                100_000,
            )?;
            (vec![sim_loop(s, "system", m)?], false)
        }
        (None, Some(v)) if !v.is_empty() => {
            let tables: Vec<(&SystemSpec, String)> =
                v.iter().enumerate().map(|(i, s)| (s, format!("systems[{i}]"))).collect();
            let counts = super::evolve::type_counts(&tables, true)?;
            let total: usize = counts.iter().sum();
            if let Some(m) = net.nodes {
                if m < 1 || m as usize != total {
                    return Err(invalid(
                        "network.nodes",
                        m,
                        &format!(
                            "the number of loops in [[systems]] ({total}, counts included), or leave it out"
                        ),
                    ));
                }
            }
            (
                tables
                    .iter()
                    .zip(&counts)
                    .map(|((s, t), &c)| sim_loop(s, t, c))
                    .collect::<Result<Vec<_>, _>>()?,
                true,
            )
        }
        _ => {
            return Err(EtdeError::Missing {
                key: "system".into(),
                why: "give [system] or [[systems]]".into(),
            })
        }
    };
    let attempts = net.attempts.map(|r| int_in("network.attempts", r, 1, 10_000)).transpose()?;
    let persistence = match (&net.persistence, attempts) {
        (None, _) if fixed_delivery.is_some() => vec![1.0],
        (None, _) => {
            return Err(EtdeError::Missing {
                key: "network.persistence".into(),
                why: "the CSMA persistence is needed".into(),
            })
        }
        (Some(ScalarOrList::Scalar(p)), r) => vec![*p; r.unwrap_or(1)],
        (Some(ScalarOrList::List(l)), r) => {
            if r.is_some_and(|r| r != l.len()) {
                return Err(invalid(
                    "network.persistence",
                    format!("{} values", l.len()),
                    "one value per attempt",
                ));
            }
            l.clone()
        }
    };
    for (i, &p) in persistence.iter().enumerate() {
        if !(p.is_finite() && p > 0.0 && p <= 1.0) {
            return Err(invalid(&format!("network.persistence[{i}]"), p, "a probability in (0, 1]"));
        }
    }
    let model: crate::model::network::NetworkModel = match &net.model {
        Some(m) => m.parse()?,
        None => Default::default(),
    };
    let sim = job.simulate.clone().ok_or_else(|| EtdeError::Missing {
        key: "simulate".into(),
        why: "give [simulate] with periods, warmup, replications and seed".into(),
    })?;
    let periods = int_in("simulate.periods", sim.periods.unwrap_or(20_000), 1, 1 << 40)?;
    let warmup = sim.warmup.unwrap_or(200);
    if warmup < 0 || warmup as usize >= periods {
        return Err(invalid(
            "simulate.warmup",
            warmup,
            &format!("an integer in 0..periods (periods = {periods})"),
        ));
    }
    let replications = int_in("simulate.replications", sim.replications.unwrap_or(40), 1, 1 << 30)?;
    let seed = sim.seed.unwrap_or(7);
    if seed < 0 {
        return Err(invalid("simulate.seed", seed, "an integer ≥ 0"));
    }
    let m_total: usize = loops.iter().map(|l| l.count).sum();
    let traces = int_in("simulate.traces", sim.traces.unwrap_or(0), 0, m_total as i64)?;
    let max_delay = int_in("simulate.max_delay", sim.max_delay.unwrap_or(60), 1, 100_000)?;
    // Sizes the input drives, checked before anything is allocated: traces
    // (traces × periods), per-replication statistics (replications × nodes ×
    // delay bins), and the work itself.
    let limit = crate::limits::max_memory(job);
    crate::limits::check_memory("simulate.traces", traces, 8.0 * traces as f64 * periods as f64, limit)?;
    let stats = 40.0 * replications as f64 * m_total as f64 * max_delay as f64;
    crate::limits::check_memory("simulate.replications", replications, stats, limit)?;
    crate::limits::check_node_periods(m_total, periods, replications)?;
    let trigger = match sim.trigger.as_deref() {
        None | Some("threshold") => SimTrigger::Threshold,
        Some("bernoulli") => {
            let p = match job.policy.as_ref().map(|p| (p.kind.as_str(), &p.p_event)) {
                Some(("constant", Some(ScalarOrList::Scalar(p)))) => *p,
                _ => {
                    return Err(EtdeError::Missing {
                        key: "policy.p_event".into(),
                        why: "trigger = \"bernoulli\" needs [policy] kind = \"constant\" with p_event".into(),
                    })
                }
            };
            if !(p.is_finite() && p > 0.0 && p < 1.0) {
                return Err(invalid("policy.p_event", p, "a probability in (0, 1)"));
            }
            SimTrigger::Bernoulli(p)
        }
        Some(other) => {
            return Err(invalid("simulate.trigger", format!("{other:?}"), "\"threshold\" or \"bernoulli\""))
        }
    };
    let thresholds = if trigger != SimTrigger::Threshold {
        ThresholdSource::None
    } else if let Some(f) = &sim.thresholds_file {
        // One source of thresholds: a design file excludes the others.
        let given = job.thresholds.as_ref().is_some_and(|t| t.values.is_some())
            || job.systems.iter().flatten().any(|s| s.thresholds.is_some() || s.policy.is_some())
            || job.system.as_ref().is_some_and(|s| s.thresholds.is_some() || s.policy.is_some());
        if job.policy.is_some() || given {
            return Err(invalid(
                "simulate.thresholds_file",
                f,
                "the only source of thresholds: remove [policy] / thresholds values, or the file",
            ));
        }
        ThresholdSource::File(f.clone())
    } else {
        let specs: Vec<(&SystemSpec, String)> = match (&job.system, &job.systems) {
            (Some(s), _) => vec![(s, "system".into())],
            (_, Some(v)) => v.iter().enumerate().map(|(i, s)| (s, format!("systems[{i}]"))).collect(),
            _ => vec![],
        };
        let given: Vec<Option<Vec<f64>>> = specs
            .iter()
            .map(|(s, t)| match (&s.thresholds, &job.thresholds) {
                (Some(th), _) => threshold_list(th, &format!("{t}.thresholds")).map(|(v, _)| Some(v)),
                (None, Some(th)) if th.values.is_some() => {
                    threshold_list(th, "thresholds").map(|(v, _)| Some(v))
                }
                _ => Ok(None),
            })
            .collect::<Result<_, _>>()?;
        if given.iter().all(Option::is_some) {
            ThresholdSource::Given(given.into_iter().flatten().collect())
        } else if job.policy.is_some() || specs.iter().all(|(s, _)| s.policy.is_some()) {
            if loops.iter().any(|l| l.a.nrows() > 1) {
                return Err(EtdeError::Unsupported(
                    "designing thresholds from [policy] for plants of order n > 1; give thresholds values"
                        .into(),
                ));
            }
            ThresholdSource::Policy
        } else {
            return Err(EtdeError::Missing {
                key: "thresholds".into(),
                why: "give [thresholds] values, a [policy] to design them, or simulate.thresholds_file"
                    .into(),
            });
        }
    };
    Ok(SimulateJob {
        loops,
        heterogeneous,
        persistence,
        periods,
        warmup: warmup as usize,
        replications,
        seed: seed as u64,
        traces,
        trigger,
        thresholds,
        max_delay,
        fixed_delivery,
        model,
    })
}
