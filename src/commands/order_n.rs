//! The order-n half shared by `evolve`, `thresholds` and `majorize`: a job
//! whose `system.A` is a matrix runs on the order-n engines
//! (`crate::engine::vector`), with one layout, table and figure.

use super::{figure_names, Context, Job, Options, Plan};
use crate::config::{self, VectorJob};
use crate::error::EtdeError;
use crate::output::plot::Figure;
use crate::output::{figures, H5Writer};
use crate::runs::{run_vector_evolve, VectorOutput};

/// A job or result for a scalar plant (`S`) or a plant of order n (`V`).
#[derive(Debug)]
pub enum Plant<S, V> {
    /// A scalar plant (`system.A` a number).
    Scalar(S),
    /// A plant of order n ≥ 2 (`system.A` a matrix).
    OrderN(V),
}

/// The order-n job, if the job is one, validated for `command` (sections
/// rule and what `--plot` needs included), with its notes.
pub(super) fn prepare(
    job: &Job,
    command: &str,
    opts: &Options,
) -> Result<Option<(VectorJob, Vec<String>)>, EtdeError> {
    let Some(vj) = config::vector_job(&job.parsed, command)? else {
        return Ok(None);
    };
    let notes = config::check_sections(&job.parsed, command)?;
    if opts.plot {
        let horizon = vj.targets.as_ref().map_or(vj.thresholds.len(), |t| t.len());
        config::plot_needs_densities(&vj.densities, Some(horizon))?;
    }
    Ok(Some((vj, notes)))
}

/// An order-n run's files: its densities figure.
pub(super) fn plan(opts: &Options) -> Plan {
    Plan { figures: figure_names(opts.plot, "densities", 1), ..Plan::default() }
}

/// Run an order-n job.
pub(super) fn run(job: VectorJob, ctx: Context<'_>) -> Result<VectorOutput, EtdeError> {
    run_vector_evolve(job, ctx.par, ctx.progress)
}

/// Write an order-n result.
pub(super) fn write(out: &VectorOutput, w: &H5Writer) -> Result<(), EtdeError> {
    crate::output::write_vector(w, out)
}

/// The order-n figure.
pub(super) fn figure(out: &VectorOutput) -> Figure {
    figures::vector_figure(out)
}

/// The order-n table.
pub(super) fn print(out: &VectorOutput, to: &mut dyn std::io::Write) -> std::io::Result<()> {
    crate::output::print_vector(out, to)
}

/// The scalar result of `plant`, or an error naming `what` for an order-n one.
pub(super) fn scalar<S, V>(plant: Plant<S, V>, what: &str) -> Result<S, EtdeError> {
    match plant {
        Plant::Scalar(s) => Ok(s),
        Plant::OrderN(_) => Err(EtdeError::Unsupported(format!(
            "{what} returns scalar results; this job's system.A is a matrix (use the command's \
             registry entry, crate::commands, for order-n jobs)"
        ))),
    }
}
