//! `etde design`: policies, persistence (and attempts) chosen together.

use super::{figure_names, Context, DefaultJob, Flag, Job, JobCommand, Options, Plan, Spec};
use crate::config;
use crate::design::{check_verify, run_design, DesignOutput, DesignProblem};
use crate::error::EtdeError;
use crate::output::plot::Figure;
use crate::output::{figures, H5Writer};

/// `etde design`.
#[derive(Debug, Clone, Copy)]
pub struct Design;

/// A validated design job: its text (the design edits it point by point)
/// and the two flags.
#[derive(Debug)]
pub struct DesignRequest {
    text: String,
    verify: bool,
    calibrate: bool,
}

static SPEC: Spec = Spec {
    name: "design",
    about: "Choose policies, persistence (and attempts) together: scan, Nelder–Mead, sensitivity, --verify by simulation",
    default_job: DefaultJob {
        name: "design_example",
        text: config::DESIGN_EXAMPLE,
        what: "the paper's network (M = 5, A = 1.5, R = 10) with p_event and persistence chosen together, exact model",
    },
    flags: &[
        Flag {
            name: "verify",
            help: "Also simulate the designed and the reference design (the job's own values) by Monte Carlo",
        },
        Flag {
            name: "calibrate",
            help: "Correct the designed thresholds with the Monte Carlo (common random numbers) until the \
                   simulated event probability per delay meets its target within 2 SE",
        },
    ],
    batch: false,
    datasets: &[],
};

impl JobCommand for Design {
    type Prepared = DesignRequest;
    type Output = DesignOutput;

    fn spec(&self) -> &'static Spec {
        &SPEC
    }

    fn prepare(&self, job: &Job, opts: &Options) -> Result<(Self::Prepared, Vec<String>), EtdeError> {
        let table: toml::Table =
            job.text.parse().map_err(|e| EtdeError::Numerics(format!("job file: {e}")))?;
        let problem = DesignProblem::new(&table)?;
        let (verify, calibrate) = (opts.flag("verify"), opts.flag("calibrate"));
        if verify || calibrate {
            check_verify(&problem)?;
        }
        let notes = config::check_sections(&job.parsed, "design")?;
        Ok((DesignRequest { text: job.text.clone(), verify, calibrate }, notes))
    }

    fn plan(&self, _prepared: &Self::Prepared, opts: &Options) -> Plan {
        Plan { figures: figure_names(opts.plot, "landscape", 1), ..Plan::default() }
    }

    fn run(&self, r: Self::Prepared, ctx: Context<'_>) -> Result<Self::Output, EtdeError> {
        run_design(&r.text, r.verify, r.calibrate, ctx.par, ctx.progress)
    }

    fn write(&self, out: &Self::Output, w: &H5Writer) -> Result<(), EtdeError> {
        crate::output::write_design(w, out)
    }

    fn figure(&self, out: &Self::Output, _k: usize) -> Result<Figure, EtdeError> {
        Ok(figures::design_figure(out))
    }

    fn print(&self, out: &Self::Output, to: &mut dyn std::io::Write) -> std::io::Result<()> {
        crate::output::print_design(out, to)
    }
}
