//! One point of a sweep: validate its job, run its command and record
//! what the command would write, through the same functions as
//! `etde <command>` (so the values are the bits a lone run writes).

use super::sweep::BatchCommand;
use crate::config;
use crate::error::EtdeError;
use crate::output::{self, H5Writer, Item};
use crate::par::Par;

/// Check a point's job as its command would before running (every key,
/// every range, and the command's sections rule; tolerated sections pass
/// without their notes).
pub fn validate(command: BatchCommand, text: &str) -> Result<(), EtdeError> {
    let parsed = config::parse(text)?;
    config::check_sections(&parsed, command.name())?;
    match command {
        BatchCommand::Evolve => match config::vector_job(&parsed, "evolve")? {
            Some(_) => Ok(()),
            None => config::evolve_job(&parsed).map(drop),
        },
        BatchCommand::Thresholds => match config::vector_job(&parsed, "thresholds")? {
            Some(_) => Ok(()),
            None => config::thresholds_job(&parsed).map(drop),
        },
        BatchCommand::Majorize => match config::vector_job(&parsed, "majorize")? {
            Some(_) => Ok(()),
            None => {
                config::evolve_job_for(&parsed, "majorize")?;
                crate::runs::majorize_params(&parsed).map(drop)
            }
        },
        BatchCommand::Region => config::region_job(&parsed).map(drop),
        BatchCommand::Simulate => config::simulate_job(&parsed).map(drop),
    }
}

/// Run a point's job and record its output datasets.
pub fn run(command: BatchCommand, text: &str) -> Result<Vec<Item>, EtdeError> {
    let w = H5Writer::memory();
    let parsed = config::parse(text)?;
    // A point reports nothing (the batch counts points).
    let off = crate::progress::Progress::off();
    match command {
        BatchCommand::Evolve => match config::vector_job(&parsed, "evolve")? {
            Some(vj) => output::write_vector(&w, &crate::runs::run_vector_evolve(vj, Par::default(), &off)?)?,
            None => output::write_evolve(&w, &crate::runs::run_evolve(config::evolve_job(&parsed)?, &off)?)?,
        },
        BatchCommand::Thresholds => match config::vector_job(&parsed, "thresholds")? {
            Some(vj) => output::write_vector(&w, &crate::runs::run_vector_evolve(vj, Par::default(), &off)?)?,
            None => output::write_thresholds(
                &w,
                &crate::runs::run_thresholds(config::thresholds_job(&parsed)?, &off)?,
            )?,
        },
        BatchCommand::Majorize => match config::vector_job(&parsed, "majorize")? {
            Some(vj) => output::write_vector(&w, &crate::runs::run_vector_evolve(vj, Par::default(), &off)?)?,
            None => {
                let job = config::evolve_job_for(&parsed, "majorize")?;
                let params = crate::runs::majorize_params(&parsed)?;
                output::write_majorize(&w, &crate::runs::run_majorize(job, params, &off)?)?;
            }
        },
        BatchCommand::Region => {
            let pb = config::region_job(&parsed)?;
            let result = crate::model::region::sweep(&pb, Par::default(), &off);
            output::write_region(&w, &pb, &result)?;
        }
        BatchCommand::Simulate => {
            let job = config::simulate_job(&parsed)?;
            let out = crate::runs::run_simulate(&parsed, job, Par::default(), &off)?;
            output::write_simulate(&w, &out)?;
        }
    }
    Ok(w.into_items())
}
