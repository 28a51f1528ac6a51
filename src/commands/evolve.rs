//! `etde evolve`.

use crate::config::{self, EvolveJob};
use crate::error::EtdeError;
use crate::evolution::evolve_with_estimate;
use crate::io::EvolveOutput;
use crate::markov::idle_distribution;
use crate::par::Par;

/// Parse, validate and run an `evolve` job given as TOML text.
pub fn evolve_from_text(text: &str) -> Result<EvolveOutput, EtdeError> {
    let job = config::evolve_job(&config::parse(text)?)?;
    run_evolve(job)
}

/// Run a validated `evolve` job.
pub fn run_evolve(job: EvolveJob) -> Result<EvolveOutput, EtdeError> {
    let (result, estimate) = evolve_with_estimate(&job.problem, &job.params, Par::default())?;
    let idle = idle_distribution(&result.p_event, job.problem.delivery);
    Ok(EvolveOutput {
        job,
        result,
        estimate,
        idle,
    })
}
