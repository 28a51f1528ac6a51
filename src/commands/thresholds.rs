//! `etde thresholds`: threshold synthesis from target event probabilities,
//! with the network fixed point.

use super::order_n::{self, Plant};
use super::{figure_names, Context, DefaultJob, Job, JobCommand, Options, Plan, Spec};
use crate::config::{self, ThresholdsJob, VectorJob};
use crate::error::EtdeError;
use crate::output::plot::Figure;
use crate::output::{figures, H5Writer};
use crate::runs::{run_thresholds, ThresholdsOutput, VectorOutput};
use std::path::PathBuf;

/// `etde thresholds`.
#[derive(Debug, Clone, Copy)]
pub struct Thresholds;

/// What `etde thresholds` returns: a scalar or an order-n result.
pub type ThresholdsRun = Plant<ThresholdsOutput, VectorOutput>;

static SPEC: Spec = Spec {
    name: "thresholds",
    about: "Threshold synthesis from target event probabilities (policies), with the network fixed point",
    default_job: DefaultJob {
        name: "threshold_example",
        text: config::THRESHOLD_EXAMPLE,
        what: "the paper's threshold example (A = 1.5, noise_cov = 1, constant p_event = 0.8, M = 5, R = 10, persistence 0.4, D = 12)",
    },
    flags: &[],
    batch: true,
    datasets: &[],
};

impl JobCommand for Thresholds {
    type Prepared = Plant<ThresholdsJob, VectorJob>;
    type Output = ThresholdsRun;

    fn spec(&self) -> &'static Spec {
        &SPEC
    }

    fn prepare(&self, job: &Job, opts: &Options) -> Result<(Self::Prepared, Vec<String>), EtdeError> {
        if let Some((vj, notes)) = order_n::prepare(job, "thresholds", opts)? {
            return Ok((Plant::OrderN(vj), notes));
        }
        let tj = config::thresholds_job(&job.parsed)?;
        let notes = config::check_sections(&job.parsed, "thresholds")?;
        Ok((Plant::Scalar(tj), notes))
    }

    fn plan(&self, prepared: &Self::Prepared, opts: &Options) -> Plan {
        match prepared {
            Plant::Scalar(_) => Plan {
                extras: vec!["csv"],
                figures: figure_names(opts.plot, "thresholds", 1),
                ..Plan::default()
            },
            Plant::OrderN(_) => order_n::plan(opts),
        }
    }

    fn run(&self, prepared: Self::Prepared, ctx: Context<'_>) -> Result<Self::Output, EtdeError> {
        match prepared {
            Plant::Scalar(j) => run_thresholds(j, ctx.par, ctx.progress).map(Plant::Scalar),
            Plant::OrderN(vj) => order_n::run(vj, ctx).map(Plant::OrderN),
        }
    }

    fn write(&self, out: &Self::Output, w: &H5Writer) -> Result<(), EtdeError> {
        match out {
            Plant::Scalar(o) => crate::output::write_thresholds(w, o),
            Plant::OrderN(o) => order_n::write(o, w),
        }
    }

    fn write_extras(&self, out: &Self::Output, paths: &[PathBuf]) -> Result<(), EtdeError> {
        match (out, paths.first()) {
            (Plant::Scalar(o), Some(csv)) => crate::output::write_thresholds_csv(csv, o),
            _ => Ok(()),
        }
    }

    fn figure(&self, out: &Self::Output, _k: usize) -> Result<Figure, EtdeError> {
        match out {
            Plant::Scalar(o) => Ok(figures::thresholds_figure(o)),
            Plant::OrderN(o) => Ok(order_n::figure(o)),
        }
    }

    fn print(&self, out: &Self::Output, to: &mut dyn std::io::Write) -> std::io::Result<()> {
        match out {
            Plant::Scalar(o) => crate::output::print_thresholds_table(o, to),
            Plant::OrderN(o) => order_n::print(o, to),
        }
    }
}

/// Validate and run a `thresholds` job text with a scalar plant (default
/// threads, no progress).
pub fn thresholds_from_text(text: &str) -> Result<ThresholdsOutput, EtdeError> {
    order_n::scalar(Thresholds.run_text(text, &Options::default(), Context::quiet())?, "thresholds_from_text")
}
