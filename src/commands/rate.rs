//! `etde rate`: the remote-estimation table — for every rate `α` of
//! `[rates]`, the constant threshold `k(α)` of `[policy] kind = "rate"`,
//! the event and delivery rates and the distortion before and after the
//! update there, with error estimates; and, for each communication cost
//! `λ` listed, the threshold minimising `distortion + λ·rate` (the optimal
//! Lagrangian point). The table is computed in `runs::rate`, its points in
//! `design::lagrangian`, written and printed by `output::rate_out`.

use super::{figure_names, Context, DefaultJob, Job, JobCommand, Options, Plan, Spec};
use crate::config::{self, RateJob};
use crate::design::{run_rate_table, RateTable};
use crate::error::EtdeError;
use crate::output::plot::Figure;
use crate::output::H5Writer;
use std::path::PathBuf;

/// `etde rate`.
#[derive(Debug, Clone, Copy)]
pub struct Rate;

static SPEC: Spec = Spec {
    name: "rate",
    about:
        "Remote estimation: the constant threshold for each transmission rate, with rates and distortions \
            (a table), and the optimal Lagrangian points",
    default_job: DefaultJob {
        name: "rate_example",
        text: config::RATE_EXAMPLE,
        what:
            "the ideal channel (A = 1, noise_cov = 1, delivery 1), 99 rates 0.01..0.99, lambda = 0.5, 2, 10",
    },
    flags: &[],
    batch: true,
    datasets: &[],
};

impl JobCommand for Rate {
    type Prepared = RateJob;
    type Output = RateTable;

    fn spec(&self) -> &'static Spec {
        &SPEC
    }

    fn prepare(&self, job: &Job, _: &Options) -> Result<(Self::Prepared, Vec<String>), EtdeError> {
        let rj = config::rate_job(&job.parsed)?;
        let notes = config::check_sections(&job.parsed, "rate")?;
        Ok((rj, notes))
    }

    fn plan(&self, _: &Self::Prepared, opts: &Options) -> Plan {
        Plan {
            extras: vec!["csv"],
            figures: figure_names(opts.plot, "distortion_rate", 1),
            ..Plan::default()
        }
    }

    fn run(&self, job: Self::Prepared, ctx: Context<'_>) -> Result<Self::Output, EtdeError> {
        run_rate_table(job, ctx.par, ctx.progress)
    }

    fn write(&self, out: &Self::Output, w: &H5Writer) -> Result<(), EtdeError> {
        crate::output::write_rate(w, out)
    }

    fn write_extras(&self, out: &Self::Output, paths: &[PathBuf]) -> Result<(), EtdeError> {
        match paths.first() {
            Some(p) => crate::output::write_rate_csv(p, out),
            None => Ok(()),
        }
    }

    fn figure(&self, out: &Self::Output, _k: usize) -> Result<Figure, EtdeError> {
        Ok(crate::output::rate_figure(out))
    }

    fn print(&self, out: &Self::Output, to: &mut dyn std::io::Write) -> std::io::Result<()> {
        crate::output::print_rate(out, to)
    }
}
