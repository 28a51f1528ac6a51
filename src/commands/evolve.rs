//! `etde evolve`: density evolution for given thresholds Δ_d.

use super::order_n::{self, Plant};
use super::{figure_names, Context, DefaultJob, Job, JobCommand, Options, Plan, Spec};
use crate::config::{self, EvolveJob, VectorJob};
use crate::error::EtdeError;
use crate::output::plot::Figure;
use crate::output::{figures, H5Writer};
use crate::runs::{run_evolve, EvolveOutput, VectorOutput};

/// `etde evolve`.
#[derive(Debug, Clone, Copy)]
pub struct Evolve;

/// What `etde evolve` returns: a scalar or an order-n result.
pub type EvolveRun = Plant<EvolveOutput, VectorOutput>;

static SPEC: Spec = Spec {
    name: "evolve",
    about: "Density evolution for given thresholds Δ_d and a fixed delivery or busy probability",
    default_job: DefaultJob {
        name: "majorization_example",
        text: config::MAJORIZATION_EXAMPLE,
        what: "the paper's majorization example (A = 2, noise_cov = 1, Delta_d = 1, persistence 1, busy 0.6, D = 6)",
    },
    flags: &[],
    batch: true,
    datasets: &[],
};

impl JobCommand for Evolve {
    type Prepared = Plant<EvolveJob, VectorJob>;
    type Output = EvolveRun;

    fn spec(&self) -> &'static Spec {
        &SPEC
    }

    fn prepare(&self, job: &Job, opts: &Options) -> Result<(Self::Prepared, Vec<String>), EtdeError> {
        if let Some((vj, notes)) = order_n::prepare(job, "evolve", opts)? {
            return Ok((Plant::OrderN(vj), notes));
        }
        let ej = config::evolve_job(&job.parsed)?;
        let notes = config::check_sections(&job.parsed, "evolve")?;
        if opts.plot {
            for (lp, &auto) in ej.loops.iter().zip(&ej.auto) {
                config::plot_needs_densities(&ej.densities, (!auto).then_some(lp.thresholds.len()))?;
            }
        }
        Ok((Plant::Scalar(ej), notes))
    }

    fn plan(&self, prepared: &Self::Prepared, opts: &Options) -> Plan {
        match prepared {
            Plant::Scalar(j) => {
                Plan { figures: figure_names(opts.plot, "densities", j.loops.len()), ..Plan::default() }
            }
            Plant::OrderN(_) => order_n::plan(opts),
        }
    }

    fn run(&self, prepared: Self::Prepared, ctx: Context<'_>) -> Result<Self::Output, EtdeError> {
        match prepared {
            Plant::Scalar(j) => {
                let t0 = std::time::Instant::now();
                let out = run_evolve(j, ctx.par, ctx.progress)?;
                tracing::info!(elapsed_ms = t0.elapsed().as_secs_f64() * 1e3, "evolution done");
                Ok(Plant::Scalar(out))
            }
            Plant::OrderN(vj) => order_n::run(vj, ctx).map(Plant::OrderN),
        }
    }

    fn write(&self, out: &Self::Output, w: &H5Writer) -> Result<(), EtdeError> {
        match out {
            Plant::Scalar(o) => crate::output::write_evolve(w, o),
            Plant::OrderN(o) => order_n::write(o, w),
        }
    }

    fn figure(&self, out: &Self::Output, k: usize) -> Result<Figure, EtdeError> {
        match out {
            Plant::Scalar(o) => figures::evolve_figure(o, k),
            Plant::OrderN(o) => Ok(order_n::figure(o)),
        }
    }

    fn print(&self, out: &Self::Output, to: &mut dyn std::io::Write) -> std::io::Result<()> {
        match out {
            Plant::Scalar(o) => crate::output::print_evolve_table(o, to),
            Plant::OrderN(o) => order_n::print(o, to),
        }
    }
}

/// Validate and run an `evolve` job text with a scalar plant (default
/// threads, no progress).
pub fn evolve_from_text(text: &str) -> Result<EvolveOutput, EtdeError> {
    order_n::scalar(Evolve.run_text(text, &Options::default(), Context::quiet())?, "evolve_from_text")
}
