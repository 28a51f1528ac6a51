//! `etde evolve`.

use crate::config::{self, EvolveJob, NetworkChoice};
use crate::error::EtdeError;
use crate::evolution::evolve_with_estimate;
use crate::fixed_point::{FixedPointParams, StopReason};
use crate::io::EvolveOutput;
use crate::joint::{self, JointSolution, LoopType, Trigger};
use crate::markov::idle_distribution;
use crate::par::Par;

/// Parse, validate and run an `evolve` job given as TOML text.
pub fn evolve_from_text(text: &str) -> Result<EvolveOutput, EtdeError> {
    let job = config::evolve_job(&config::parse(text)?)?;
    run_evolve(job)
}

/// Run a validated `evolve` job: with a CSMA network, first the joint
/// fixed point of the density evolution and the network.
pub fn run_evolve(mut job: EvolveJob) -> Result<EvolveOutput, EtdeError> {
    let joint = match &job.network {
        NetworkChoice::Fixed { .. } => None,
        NetworkChoice::Csma { csma, nodes } => {
            let lt = LoopType {
                a: job.problem.a,
                noise_var: job.problem.noise_var,
                trigger: Trigger::Thresholds(job.problem.thresholds.clone()),
                count: *nodes,
            };
            let sol = joint::solve(&[lt], csma, &job.params, &FixedPointParams::default())?;
            check_network(&sol)?;
            job.problem.delivery = sol.delivery[0];
            Some(sol)
        }
    };
    let (result, estimate) = evolve_with_estimate(&job.problem, &job.params, Par::default())?;
    let idle = idle_distribution(&result.p_event, job.problem.delivery);
    Ok(EvolveOutput {
        job,
        result,
        estimate,
        idle,
        joint,
    })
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
