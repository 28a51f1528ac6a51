//! The command registry: every job command (`evolve`, `thresholds`,
//! `majorize`, `region`, `design`, `simulate`) registered once, with its
//! validation, its run, its HDF5 writer, its printed table and its
//! figures. The CLI (`crate::cli`), the batch points (`crate::batch`) and
//! the library entry points (`evolve_from_text`, …) all dispatch through
//! [`REGISTRY`], so they cannot disagree.
//!
//! A command is a unit struct implementing [`JobCommand`] (typed: its
//! validated job and its output are ordinary Rust types); the registry
//! holds it type-erased as a [`Registered`] trait object. Adding a command
//! is one new file here plus one line in [`REGISTRY`] (see
//! `ARCHITECTURE.md`).

mod design;
mod evolve;
mod majorize;
mod order_n;
pub use order_n::Plant;
mod rate;
pub use rate::Rate;
mod region;
mod simulate;
mod thresholds;

pub use design::{Design, DesignRequest, DesignRun};
pub use evolve::{evolve_from_text, Evolve, EvolveRun};
pub use majorize::{majorize_from_text, Majorize, MajorizeRun};
pub use region::{Region, RegionRun};
pub use simulate::{simulate_from_text, Simulate};
pub use thresholds::{thresholds_from_text, Thresholds, ThresholdsRun};

use crate::config::{self, JobFile};
use crate::error::EtdeError;
use crate::output::plot::Figure;
use crate::output::schema::{self, Entry};
use crate::output::H5Writer;
use crate::par::Par;
use crate::progress::Progress;
use std::path::{Path, PathBuf};

/// Every job command, in the order the CLI's help lists them.
pub static REGISTRY: &[&dyn Registered] =
    &[&Evolve, &Thresholds, &Majorize, &Region, &Design, &Simulate, &Rate];

/// The registered command named `name`.
pub fn find(name: &str) -> Option<&'static dyn Registered> {
    REGISTRY.iter().copied().find(|c| c.spec().name == name)
}

/// Every dataset any registered command writes: the shared table and each
/// command's own ([`Spec::datasets`]).
pub fn schema_entries() -> Vec<Entry> {
    let own = REGISTRY.iter().flat_map(|c| c.spec().datasets.iter().copied());
    schema::ENTRIES.iter().copied().chain(own).collect()
}

/// The guide's HDF5 table (`docs/guide/src/hdf5.md`): the shared table,
/// then a section per command
/// with datasets of its own.
pub fn schema_markdown() -> String {
    let extra: Vec<(String, &[Entry])> = REGISTRY
        .iter()
        .map(|c| c.spec())
        .filter(|s| !s.datasets.is_empty())
        .map(|s| (format!("`{}`", s.name), s.datasets))
        .collect();
    schema::markdown_with(&extra)
}

/// What the registry knows of a command before any job is read.
#[derive(Debug)]
pub struct Spec {
    /// Its name on the command line and in sweep files.
    pub name: &'static str,
    /// One line for `etde --help`.
    pub about: &'static str,
    /// The job it runs without a job file.
    pub default_job: DefaultJob,
    /// Its own boolean options (`--verify`, …) beside `--plot`.
    pub flags: &'static [Flag],
    /// Whether a sweep file may name it (`command = "…"`).
    pub batch: bool,
    /// The datasets it writes beyond the shared layout of
    /// `crate::output::schema::ENTRIES` (empty for the built-in commands,
    /// whose datasets are all there).
    pub datasets: &'static [Entry],
}

/// A command's built-in default job (a copy of `data/<name>.toml`).
#[derive(Debug)]
pub struct DefaultJob {
    /// The data/ file's stem (also the default output's stem).
    pub name: &'static str,
    /// The job text.
    pub text: &'static str,
    /// What it is, in words (printed when it runs).
    pub what: &'static str,
}

/// A command's own boolean option.
#[derive(Debug)]
pub struct Flag {
    /// The long name (`verify` for `--verify`).
    pub name: &'static str,
    /// Its help line.
    pub help: &'static str,
}

/// How a command is asked to run, beside its job.
#[derive(Debug, Clone, Default)]
pub struct Options {
    /// Draw the figures too (`--plot`): checked at validation.
    pub plot: bool,
    /// The command's flags that are set (names from [`Spec::flags`]).
    pub flags: Vec<&'static str>,
}

impl Options {
    /// Whether flag `name` is set.
    pub fn flag(&self, name: &str) -> bool {
        self.flags.contains(&name)
    }
}

/// What a run gets besides its job: the threads and a progress sink.
#[derive(Clone, Copy)]
pub struct Context<'a> {
    /// Parallelism.
    pub par: Par,
    /// Where the run reports its progress.
    pub progress: &'a Progress,
}

static OFF: std::sync::LazyLock<Progress> = std::sync::LazyLock::new(Progress::off);

impl Context<'static> {
    /// Default threads, no progress.
    pub fn quiet() -> Self {
        Context { par: Par::default(), progress: &OFF }
    }
}

/// A job as read: its text, its path (if from a file) and its parsed form.
#[derive(Debug)]
pub struct Job {
    /// The TOML text (stored in every output file).
    pub text: String,
    /// The job file, if any (an input the outputs must not overwrite).
    pub path: Option<PathBuf>,
    /// The parsed job (every key checked against the known sections).
    pub parsed: JobFile,
}

impl Job {
    /// Parse a job text.
    pub fn parse(text: String, path: Option<&Path>) -> Result<Self, EtdeError> {
        let parsed = config::parse(&text)?;
        Ok(Job { text, path: path.map(Path::to_path_buf), parsed })
    }
}

/// The files a validated run will write besides its HDF5 file.
#[derive(Debug, Clone, Default)]
pub struct Plan {
    /// Extensions of extra files beside `-o` (`"csv"`).
    pub extras: Vec<&'static str>,
    /// The figures' names (`<out stem>_<name>.png` / `.svg`), with `--plot`.
    pub figures: Vec<String>,
    /// Input files the job reads besides itself (never overwritten).
    pub inputs: Vec<PathBuf>,
}

/// One command, typed: validate, run, write, print, draw.
pub trait JobCommand: Send + Sync + Clone + 'static {
    /// The validated job, ready to run.
    type Prepared: Send + 'static;
    /// The run's result.
    type Output: Send + 'static;

    /// Name, help, default job, flags.
    fn spec(&self) -> &'static Spec;
    /// Validate everything (every key and range, the sections rule, what
    /// the options need) before anything is created; returns the prepared
    /// run and notes for stderr (tolerated sections).
    fn prepare(&self, job: &Job, opts: &Options) -> Result<(Self::Prepared, Vec<String>), EtdeError>;
    /// The files the run will write besides its HDF5 file.
    fn plan(&self, prepared: &Self::Prepared, opts: &Options) -> Plan;
    /// Run.
    fn run(&self, prepared: Self::Prepared, ctx: Context<'_>) -> Result<Self::Output, EtdeError>;
    /// Write the output's datasets.
    fn write(&self, out: &Self::Output, w: &H5Writer) -> Result<(), EtdeError>;
    /// Write the extra files of [`Plan::extras`], in that order.
    fn write_extras(&self, _out: &Self::Output, _paths: &[PathBuf]) -> Result<(), EtdeError> {
        Ok(())
    }
    /// Figure `k` of [`Plan::figures`].
    fn figure(&self, out: &Self::Output, k: usize) -> Result<Figure, EtdeError>;
    /// Print the command's table.
    fn print(&self, out: &Self::Output, to: &mut dyn std::io::Write) -> std::io::Result<()>;

    /// Parse, validate (notes dropped) and run a job text with `opts`.
    fn run_text(&self, text: &str, opts: &Options, ctx: Context<'_>) -> Result<Self::Output, EtdeError> {
        let job = Job::parse(text.to_string(), None)?;
        let (prepared, _) = self.prepare(&job, opts)?;
        self.run(prepared, ctx)
    }
}

/// A registered command, type-erased (what [`REGISTRY`] holds).
pub trait Registered: Sync {
    /// Name, help, default job, flags.
    fn spec(&self) -> &'static Spec;
    /// Validate a job: a prepared run and its notes.
    fn prepare_dyn(
        &self,
        job: &Job,
        opts: &Options,
    ) -> Result<(Box<dyn PreparedRun>, Vec<String>), EtdeError>;
}

/// A validated run, type-erased.
pub trait PreparedRun: Send {
    /// The files it will write besides its HDF5 file.
    fn plan(&self) -> &Plan;
    /// Run it.
    fn run(self: Box<Self>, ctx: Context<'_>) -> Result<Box<dyn Finished>, EtdeError>;
}

/// A finished run, type-erased: everything its outputs need.
pub trait Finished: Send {
    /// Write the datasets.
    fn write(&self, w: &H5Writer) -> Result<(), EtdeError>;
    /// Write the extra files, in [`Plan::extras`] order.
    fn write_extras(&self, paths: &[PathBuf]) -> Result<(), EtdeError>;
    /// Figure `k` of [`Plan::figures`].
    fn figure(&self, k: usize) -> Result<Figure, EtdeError>;
    /// Print the table.
    fn print(&self, to: &mut dyn std::io::Write) -> std::io::Result<()>;
}

struct Pending<C: JobCommand> {
    cmd: C,
    prepared: C::Prepared,
    plan: Plan,
}

struct Done<C: JobCommand> {
    cmd: C,
    out: C::Output,
}

impl<C: JobCommand> Registered for C {
    fn spec(&self) -> &'static Spec {
        JobCommand::spec(self)
    }

    fn prepare_dyn(
        &self,
        job: &Job,
        opts: &Options,
    ) -> Result<(Box<dyn PreparedRun>, Vec<String>), EtdeError> {
        let (prepared, notes) = self.prepare(job, opts)?;
        let plan = self.plan(&prepared, opts);
        Ok((Box::new(Pending { cmd: self.clone(), prepared, plan }), notes))
    }
}

impl<C: JobCommand> PreparedRun for Pending<C> {
    fn plan(&self) -> &Plan {
        &self.plan
    }

    fn run(self: Box<Self>, ctx: Context<'_>) -> Result<Box<dyn Finished>, EtdeError> {
        let Pending { cmd, prepared, .. } = *self;
        let out = cmd.run(prepared, ctx)?;
        Ok(Box::new(Done { cmd, out }))
    }
}

impl<C: JobCommand> Finished for Done<C> {
    fn write(&self, w: &H5Writer) -> Result<(), EtdeError> {
        self.cmd.write(&self.out, w)
    }

    fn write_extras(&self, paths: &[PathBuf]) -> Result<(), EtdeError> {
        self.cmd.write_extras(&self.out, paths)
    }

    fn figure(&self, k: usize) -> Result<Figure, EtdeError> {
        self.cmd.figure(&self.out, k)
    }

    fn print(&self, to: &mut dyn std::io::Write) -> std::io::Result<()> {
        self.cmd.print(&self.out, to)
    }
}

/// `[what]` with `--plot`, nothing without; `[what_loop_1, …]` for several loops.
fn figure_names(plot: bool, what: &str, loops: usize) -> Vec<String> {
    if !plot {
        vec![]
    } else if loops > 1 {
        (1..=loops).map(|k| format!("{what}_loop_{k}")).collect()
    } else {
        vec![what.to_string()]
    }
}
