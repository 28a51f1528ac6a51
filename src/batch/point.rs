//! One point of a sweep: validate its job, run its command and record
//! what the command would write, through the command registry (the same
//! validation, run and writer as `etde <command>`, so the values are the
//! bits a lone run writes).

use super::sweep::BatchCommand;
use crate::commands::{Context, Job, Options};
use crate::error::EtdeError;
use crate::output::{H5Writer, Item};

/// Check a point's job as its command would before running (every key,
/// every range, and the command's sections rule; tolerated sections pass
/// without their notes).
pub fn validate(command: BatchCommand, text: &str) -> Result<(), EtdeError> {
    let job = Job::parse(text.to_string(), None)?;
    command.registered().prepare_dyn(&job, &Options::default()).map(drop)
}

/// Run a point's job and record its output datasets.
pub fn run(command: BatchCommand, text: &str) -> Result<Vec<Item>, EtdeError> {
    let job = Job::parse(text.to_string(), None)?;
    let (prepared, _) = command.registered().prepare_dyn(&job, &Options::default())?;
    let done = prepared.run(Context::quiet())?;
    let w = H5Writer::memory();
    done.write(&w)?;
    Ok(w.into_items())
}
