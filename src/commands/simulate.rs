//! `etde simulate`: the Monte Carlo of the real network, with the analytic
//! predictions.

use super::{figure_names, Context, DefaultJob, Job, JobCommand, Options, Plan, Spec};
use crate::config::{self, JobFile, SimulateJob, ThresholdSource};
use crate::error::EtdeError;
use crate::output::plot::Figure;
use crate::output::{figures, H5Writer};
use crate::par::Par;
use crate::runs::{run_simulate, SimulateOutput};
use std::path::PathBuf;

/// `etde simulate`.
#[derive(Debug, Clone, Copy)]
pub struct Simulate;

static SPEC: Spec = Spec {
    name: "simulate",
    about: "Monte Carlo of the real networked control system (true collisions), with the analytic predictions",
    default_job: DefaultJob {
        name: "simulate_example",
        text: config::SIMULATE_EXAMPLE,
        what: "the paper's constant-policy design (A = 1.5, p_event 0.8, M = 5, R = 10, persistence 0.4) on the real network",
    },
    flags: &[],
    batch: true,
    datasets: &[],
};

impl JobCommand for Simulate {
    type Prepared = (JobFile, SimulateJob);
    type Output = SimulateOutput;

    fn spec(&self) -> &'static Spec {
        &SPEC
    }

    fn prepare(&self, job: &Job, _opts: &Options) -> Result<(Self::Prepared, Vec<String>), EtdeError> {
        let mut sj = config::simulate_job(&job.parsed)?;
        let notes = config::check_sections(&job.parsed, "simulate")?;
        if let ThresholdSource::File(p) = &sj.thresholds {
            sj.thresholds = ThresholdSource::Given(crate::output::read_thresholds_file(p, sj.loops.len())?);
        }
        Ok(((job.parsed.clone(), sj), notes))
    }

    fn plan(&self, (parsed, _): &Self::Prepared, opts: &Options) -> Plan {
        let inputs = parsed.simulate.as_ref().and_then(|s| s.thresholds_file.as_ref()).map(PathBuf::from);
        Plan {
            figures: figure_names(opts.plot, "simulation", 1),
            inputs: inputs.into_iter().collect(),
            ..Plan::default()
        }
    }

    fn run(&self, (parsed, job): Self::Prepared, ctx: Context<'_>) -> Result<Self::Output, EtdeError> {
        run_simulate(&parsed, job, ctx.par, ctx.progress)
    }

    fn write(&self, out: &Self::Output, w: &H5Writer) -> Result<(), EtdeError> {
        crate::output::write_simulate(w, out)
    }

    fn figure(&self, out: &Self::Output, _k: usize) -> Result<Figure, EtdeError> {
        Ok(figures::simulate_figure(out))
    }

    fn print(&self, out: &Self::Output, to: &mut dyn std::io::Write) -> std::io::Result<()> {
        crate::output::print_simulate(out, to)
    }
}

/// Validate and run a `simulate` job text on `par` threads (no progress).
pub fn simulate_from_text(text: &str, par: Par) -> Result<SimulateOutput, EtdeError> {
    Simulate.run_text(text, &Options::default(), Context { par, progress: &crate::progress::Progress::off() })
}
