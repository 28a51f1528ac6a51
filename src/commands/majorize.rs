//! `etde majorize`: CDF majorization of each density against its Gaussian
//! bound, with the stability report.

use super::order_n::{self, Plant};
use super::{figure_names, Context, DefaultJob, Job, JobCommand, Options, Plan, Spec};
use crate::config::{self, EvolveJob, VectorJob};
use crate::error::EtdeError;
use crate::model::majorization::MajorizeParams;
use crate::output::plot::Figure;
use crate::output::{figures, H5Writer};
use crate::runs::{majorize_params, run_majorize, MajorizeOutput, VectorOutput};

/// `etde majorize`.
#[derive(Debug, Clone, Copy)]
pub struct Majorize;

/// What `etde majorize` returns: a scalar or an order-n result.
pub type MajorizeRun = Plant<MajorizeOutput, VectorOutput>;

static SPEC: Spec = Spec {
    name: "majorize",
    about: "CDF majorization of each density against its Gaussian bound, with the stability report",
    default_job: DefaultJob {
        name: "majorize_example",
        text: config::MAJORIZE_EXAMPLE,
        what: "the paper's CDF majorization example (A = 2, noise_cov = 1, Delta = 1, persistence 1, busy 0.6, d = 1..5)",
    },
    flags: &[],
    batch: true,
    datasets: &[],
};

impl JobCommand for Majorize {
    type Prepared = Plant<(EvolveJob, MajorizeParams), VectorJob>;
    type Output = MajorizeRun;

    fn spec(&self) -> &'static Spec {
        &SPEC
    }

    fn prepare(&self, job: &Job, opts: &Options) -> Result<(Self::Prepared, Vec<String>), EtdeError> {
        if let Some((vj, notes)) = order_n::prepare(job, "majorize", opts)? {
            return Ok((Plant::OrderN(vj), notes));
        }
        let ej = config::evolve_job_for(&job.parsed, "majorize")?;
        let params = majorize_params(&job.parsed)?;
        let notes = config::check_sections(&job.parsed, "majorize")?;
        Ok((Plant::Scalar((ej, params)), notes))
    }

    fn plan(&self, prepared: &Self::Prepared, opts: &Options) -> Plan {
        match prepared {
            Plant::Scalar((j, _)) => {
                Plan { figures: figure_names(opts.plot, "cdf", j.loops.len()), ..Plan::default() }
            }
            Plant::OrderN(_) => order_n::plan(opts),
        }
    }

    fn run(&self, prepared: Self::Prepared, ctx: Context<'_>) -> Result<Self::Output, EtdeError> {
        match prepared {
            Plant::Scalar((j, params)) => run_majorize(j, params, ctx.par, ctx.progress).map(Plant::Scalar),
            Plant::OrderN(vj) => order_n::run(vj, ctx).map(Plant::OrderN),
        }
    }

    fn write(&self, out: &Self::Output, w: &H5Writer) -> Result<(), EtdeError> {
        match out {
            Plant::Scalar(o) => crate::output::write_majorize(w, o),
            Plant::OrderN(o) => order_n::write(o, w),
        }
    }

    fn figure(&self, out: &Self::Output, k: usize) -> Result<Figure, EtdeError> {
        match out {
            Plant::Scalar(o) => Ok(figures::majorize_figure(o, k)),
            Plant::OrderN(o) => Ok(order_n::figure(o)),
        }
    }

    fn print(&self, out: &Self::Output, to: &mut dyn std::io::Write) -> std::io::Result<()> {
        match out {
            Plant::Scalar(o) => crate::output::print_majorize_table(o, to),
            Plant::OrderN(o) => order_n::print(o, to),
        }
    }
}

/// Validate and run a `majorize` job text with a scalar plant (default
/// threads, no progress).
pub fn majorize_from_text(text: &str) -> Result<MajorizeOutput, EtdeError> {
    order_n::scalar(Majorize.run_text(text, &Options::default(), Context::quiet())?, "majorize_from_text")
}
