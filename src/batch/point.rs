//! One point of a sweep: validate its job, run its command and record
//! what the command would write, through the same functions as
//! `etde <command>` (so the values are the bits a lone run writes).

use super::sweep::BatchCommand;
use crate::config;
use crate::error::EtdeError;
use crate::io::{self, H5Writer, Item};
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
                crate::commands::majorize_params(&parsed).map(drop)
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
    match command {
        BatchCommand::Evolve => match config::vector_job(&parsed, "evolve")? {
            Some(vj) => io::write_vector(&w, &crate::commands::run_vector_evolve(vj, Par::default())?)?,
            None => io::write_evolve(&w, &crate::commands::run_evolve(config::evolve_job(&parsed)?)?)?,
        },
        BatchCommand::Thresholds => match config::vector_job(&parsed, "thresholds")? {
            Some(vj) => io::write_vector(&w, &crate::commands::run_vector_evolve(vj, Par::default())?)?,
            None => {
                io::write_thresholds(&w, &crate::commands::run_thresholds(config::thresholds_job(&parsed)?)?)?
            }
        },
        BatchCommand::Majorize => match config::vector_job(&parsed, "majorize")? {
            Some(vj) => io::write_vector(&w, &crate::commands::run_vector_evolve(vj, Par::default())?)?,
            None => {
                let job = config::evolve_job_for(&parsed, "majorize")?;
                let params = crate::commands::majorize_params(&parsed)?;
                io::write_majorize(&w, &crate::commands::run_majorize(job, params)?)?;
            }
        },
        BatchCommand::Region => {
            let pb = config::region_job(&parsed)?;
            let result = crate::region::sweep(&pb, Par::default(), &|_| {});
            io::write_region(&w, &pb, &result)?;
        }
        BatchCommand::Simulate => {
            let job = config::simulate_job(&parsed)?;
            let out = crate::commands::run_simulate(&parsed, job, Par::default(), &|_| {})?;
            io::write_simulate(&w, &out)?;
        }
    }
    Ok(w.into_items())
}
