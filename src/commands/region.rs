//! `etde region`: the constant-policy design region over
//! (p_event, persistence).

use super::{figure_names, Context, DefaultJob, Job, JobCommand, Options, Plan, Spec};
use crate::config;
use crate::error::EtdeError;
use crate::model::region::{sweep, RegionProblem, RegionResult};
use crate::output::plot::Figure;
use crate::output::{figures, H5Writer};

/// `etde region`.
#[derive(Debug, Clone, Copy)]
pub struct Region;

/// What `etde region` returns: the problem and its maps.
#[derive(Debug)]
pub struct RegionRun {
    /// The validated problem (its axes label the maps).
    pub problem: RegionProblem,
    /// The maps.
    pub result: RegionResult,
}

static SPEC: Spec = Spec {
    name: "region",
    about:
        "Constant-policy design region over (p_event, persistence): reliability, loss, busy, Theorem-2 mask",
    default_job: DefaultJob {
        name: "region_example",
        text: config::REGION_EXAMPLE,
        what: "the paper's region example (M = 5, R = 10, A = 1.5 beside 1.25 and 2, noise_cov = 1)",
    },
    flags: &[],
    batch: true,
    datasets: &[],
};

impl JobCommand for Region {
    type Prepared = RegionProblem;
    type Output = RegionRun;

    fn spec(&self) -> &'static Spec {
        &SPEC
    }

    fn prepare(&self, job: &Job, _opts: &Options) -> Result<(Self::Prepared, Vec<String>), EtdeError> {
        let pb = config::region_job(&job.parsed)?;
        let notes = config::check_sections(&job.parsed, "region")?;
        Ok((pb, notes))
    }

    fn plan(&self, _prepared: &Self::Prepared, opts: &Options) -> Plan {
        Plan { figures: figure_names(opts.plot, "region", 1), ..Plan::default() }
    }

    fn run(&self, problem: Self::Prepared, ctx: Context<'_>) -> Result<Self::Output, EtdeError> {
        let result = sweep(&problem, ctx.par, ctx.progress)?;
        ctx.progress.check()?;
        Ok(RegionRun { problem, result })
    }

    fn write(&self, out: &Self::Output, w: &H5Writer) -> Result<(), EtdeError> {
        crate::output::write_region(w, &out.problem, &out.result)
    }

    fn figure(&self, out: &Self::Output, _k: usize) -> Result<Figure, EtdeError> {
        Ok(figures::region_figure(&out.problem, &out.result))
    }

    fn print(&self, out: &Self::Output, to: &mut dyn std::io::Write) -> std::io::Result<()> {
        crate::output::print_region(&out.problem, &out.result, to)
    }
}
