//! `etde design`: policies, persistence (and attempts) chosen together.

use super::{figure_names, Context, DefaultJob, Flag, Job, JobCommand, Options, Plan, Spec};
use crate::config;
use crate::design::{
    check_verify, design_threshold, run_design, DesignOutput, DesignProblem, ThresholdDesignOutput,
};
use crate::error::EtdeError;
use crate::output::plot::Figure;
use crate::output::{figures, H5Writer};

/// `etde design`.
#[derive(Debug, Clone, Copy)]
pub struct Design;

/// A validated design job: its text (the design edits it point by point)
/// and the two flags, or a design over one constant threshold.
#[derive(Debug)]
pub struct DesignRequest {
    text: String,
    verify: bool,
    calibrate: bool,
    threshold: Option<config::ThresholdDesign>,
}

/// What `etde design` returns: the joint design of policies and network,
/// or the remote-estimation design of one constant threshold
/// (`design.variables = { "thresholds.constant" = [lo, hi] }`).
#[derive(Debug, Clone)]
pub enum DesignRun {
    /// Policies and persistence (and attempts) chosen together.
    Joint(Box<DesignOutput>),
    /// One constant threshold.
    Threshold(Box<ThresholdDesignOutput>),
}

impl DesignRun {
    /// The joint design, if this is one.
    pub fn joint(&self) -> Option<&DesignOutput> {
        match self {
            DesignRun::Joint(o) => Some(o),
            DesignRun::Threshold(_) => None,
        }
    }

    /// The constant-threshold design, if this is one.
    pub fn threshold(&self) -> Option<&ThresholdDesignOutput> {
        match self {
            DesignRun::Threshold(o) => Some(o),
            DesignRun::Joint(_) => None,
        }
    }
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
    type Output = DesignRun;

    fn spec(&self) -> &'static Spec {
        &SPEC
    }

    fn prepare(&self, job: &Job, opts: &Options) -> Result<(Self::Prepared, Vec<String>), EtdeError> {
        if job.parsed.design.as_ref().is_some_and(config::is_threshold_design) {
            if opts.flag("verify") || opts.flag("calibrate") {
                return Err(crate::error::invalid(
                    "--verify/--calibrate",
                    crate::error::GIVEN,
                    "not with a \"thresholds.constant\" design (simulate its threshold with `etde simulate`)",
                ));
            }
            let threshold = config::threshold_design(&job.parsed)?;
            let notes = config::check_sections(&job.parsed, "design")?;
            let r = DesignRequest {
                text: job.text.clone(),
                verify: false,
                calibrate: false,
                threshold: Some(threshold),
            };
            return Ok((r, notes));
        }
        let table: toml::Table = job
            .text
            .parse()
            .map_err(|e| EtdeError::Internal(format!("a parsed job file read again: {e}")))?;
        let problem = DesignProblem::new(&table)?;
        let (verify, calibrate) = (opts.flag("verify"), opts.flag("calibrate"));
        if verify || calibrate {
            check_verify(&problem)?;
        }
        let notes = config::check_sections(&job.parsed, "design")?;
        Ok((DesignRequest { text: job.text.clone(), verify, calibrate, threshold: None }, notes))
    }

    fn plan(&self, _prepared: &Self::Prepared, opts: &Options) -> Plan {
        Plan { figures: figure_names(opts.plot, "landscape", 1), ..Plan::default() }
    }

    fn run(&self, r: Self::Prepared, ctx: Context<'_>) -> Result<Self::Output, EtdeError> {
        match r.threshold {
            Some(t) => design_threshold(t, ctx.par, ctx.progress).map(|o| DesignRun::Threshold(Box::new(o))),
            None => run_design(&r.text, r.verify, r.calibrate, ctx.par, ctx.progress)
                .map(|o| DesignRun::Joint(Box::new(o))),
        }
    }

    fn write(&self, out: &Self::Output, w: &H5Writer) -> Result<(), EtdeError> {
        match out {
            DesignRun::Joint(o) => crate::output::write_design(w, o),
            DesignRun::Threshold(o) => crate::output::write_threshold_design(w, o),
        }
    }

    fn figure(&self, out: &Self::Output, _k: usize) -> Result<Figure, EtdeError> {
        match out {
            DesignRun::Joint(o) => Ok(figures::design_figure(o)),
            DesignRun::Threshold(o) => Ok(crate::output::threshold_design_figure(o)),
        }
    }

    fn print(&self, out: &Self::Output, to: &mut dyn std::io::Write) -> std::io::Result<()> {
        match out {
            DesignRun::Joint(o) => crate::output::print_design(o, to),
            DesignRun::Threshold(o) => crate::output::print_threshold_design(o, to),
        }
    }
}
