//! `etde evolve`.

use crate::config::{self, EvolveJob, NetworkChoice};
use crate::error::EtdeError;
use crate::evolution::{evolve_with_estimate, ErrorEstimate, EvolutionProblem, EvolutionResult};
use crate::fixed_point::{FixedPointParams, StopReason};
use crate::joint::{self, JointSolution, LoopType, Trigger};
use crate::markov::{idle_distribution, IdleDistribution};
use crate::par::Par;

/// One loop type's evolution.
#[derive(Debug, Clone)]
pub struct LoopEvolution {
    /// The problem, with the delivery probability that was used.
    pub problem: EvolutionProblem,
    /// The evolution.
    pub result: EvolutionResult,
    /// Its error estimate.
    pub estimate: ErrorEstimate,
    /// `π(I, d)`.
    pub idle: IdleDistribution,
}

/// Everything `etde evolve` produces.
#[derive(Debug, Clone)]
pub struct EvolveOutput {
    /// The validated job.
    pub job: EvolveJob,
    /// Per loop type, in job-file order.
    pub loops: Vec<LoopEvolution>,
    /// The network fixed point, when the job gave a CSMA network.
    pub joint: Option<JointSolution>,
}

/// Parse, validate and run an `evolve` job given as TOML text.
pub fn evolve_from_text(text: &str) -> Result<EvolveOutput, EtdeError> {
    let job = config::evolve_job(&config::parse(text)?)?;
    run_evolve(job)
}

/// Run a validated `evolve` job: with a CSMA network, first the joint
/// fixed point of the density evolutions and the network.
pub fn run_evolve(job: EvolveJob) -> Result<EvolveOutput, EtdeError> {
    let mut problems = job.loops.clone();
    let joint = match &job.network {
        NetworkChoice::Fixed { .. } => None,
        NetworkChoice::Csma { csma, nodes } => {
            let types: Vec<LoopType> = problems
                .iter()
                .map(|p| LoopType {
                    a: p.a,
                    noise_var: p.noise_var,
                    trigger: Trigger::Thresholds(p.thresholds.clone()),
                    count: if job.heterogeneous { 1 } else { *nodes },
                })
                .collect();
            let sol = joint::solve(&types, csma, &job.params, &FixedPointParams::default())?;
            check_network(&sol)?;
            for (p, &s) in problems.iter_mut().zip(&sol.delivery) {
                p.delivery = s;
            }
            Some(sol)
        }
    };
    let mut loops = Vec::with_capacity(problems.len());
    for problem in problems {
        let (result, estimate) = evolve_with_estimate(&problem, &job.params, Par::default())?;
        let idle = idle_distribution(&result.p_event, problem.delivery);
        loops.push(LoopEvolution {
            problem,
            result,
            estimate,
            idle,
        });
    }
    Ok(EvolveOutput { job, loops, joint })
}

/// Turn a failed network fixed point into an error that says why.
pub(crate) fn check_network(sol: &JointSolution) -> Result<(), EtdeError> {
    match sol.report.reason {
        StopReason::Converged => Ok(()),
        StopReason::MaxIters => {
            tracing::warn!(
                iterations = sol.report.iterations,
                residual = sol.report.residual,
                "network fixed point stopped at max iterations; results carry that residual"
            );
            Ok(())
        }
        StopReason::Saturated => Err(EtdeError::Numerics(format!(
            "the network has no steady state: delivery probabilities fell to {:.1e} (busy -> 1, nothing gets through)",
            sol.delivery.iter().copied().fold(0.0, f64::max)
        ))),
        StopReason::Diverged => Err(EtdeError::Numerics(format!(
            "the network fixed point diverged after {} iterations (residual {:e})",
            sol.report.iterations, sol.report.residual
        ))),
    }
}
