//! The command line's argument types: the job commands' shared
//! [`JobArgs`] and the clap-derived `batch`, `merge`, `completions` and
//! `manpage` subcommands.

use crate::commands;
use clap::{Args, Subcommand};
use std::path::PathBuf;

/// Job file, output path and options, shared by all job commands.
#[derive(Debug, Clone, Default)]
pub struct JobArgs {
    /// Job file (TOML). Without it the command runs its built-in default.
    pub job: Option<PathBuf>,
    /// Output HDF5 file [default: <job stem>.h5 in the current folder].
    pub output: Option<PathBuf>,
    /// `--plot` and the command's own flags.
    pub options: commands::Options,
    /// `--threads` as given (checked against `[1, 4096]` when the job runs).
    pub threads: Option<i64>,
    /// `--dpi`: the PNG figures' resolution.
    pub dpi: u32,
}

/// Batch and merge (clap-derived; the job commands come from the registry).
#[derive(Debug, Subcommand)]
pub enum Other {
    /// Parameter sweeps: run a sweep file's points (in parallel, in shards, resumable) into a folder.
    #[command(display_order = 100)]
    Batch(BatchArgs),
    /// Stack a batch folder's results along the sweep axes into one HDF5 file.
    #[command(display_order = 101)]
    Merge(MergeArgs),
    /// (internal) One point of a batch with `[batch] point_timeout`, in its own process.
    #[command(name = "batch-point", hide = true)]
    BatchPoint(BatchPointArgs),
    /// Print a shell completion script (bash, zsh, fish, elvish, powershell) to stdout.
    #[command(display_order = 110)]
    Completions(CompletionsArgs),
    /// Print the man page (roff) to stdout: `etde manpage > etde.1; man -l etde.1`.
    #[command(display_order = 111)]
    Manpage,
}

/// `etde completions` arguments.
#[derive(Debug, Args)]
pub struct CompletionsArgs {
    /// The shell.
    #[arg(value_enum)]
    pub shell: clap_complete::Shell,
}

/// `etde batch-point` arguments (internal: the resolved job comes on stdin).
#[derive(Debug, Args)]
pub struct BatchPointArgs {
    /// The point's command.
    #[arg(long)]
    pub command: String,
    /// The point's id.
    #[arg(long)]
    pub id: String,
    /// The one-point part file to write.
    #[arg(long)]
    pub out: PathBuf,
}

/// `etde batch` arguments.
#[derive(Debug, Args)]
pub struct BatchArgs {
    /// Sweep file (TOML: `command`, `base` or `[job]`, `[sweep]`, `[batch]`).
    pub sweep: PathBuf,
    /// Batch folder for the results [default: <sweep stem>_batch].
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    /// Print the points and their count; run nothing.
    #[arg(long)]
    pub list: bool,
    /// Worker threads [default: SLURM_CPUS_PER_TASK, else all cores].
    #[arg(long)]
    pub threads: Option<usize>,
    /// Run shard i of n (0-based) [default: from SLURM_ARRAY_TASK_ID / _COUNT / _MIN, else all].
    #[arg(long)]
    pub shard: Option<String>,
    /// Rerun the points recorded as failed.
    #[arg(long)]
    pub retry_failed: bool,
    /// Seconds between progress lines when stderr is not a terminal.
    #[arg(long, default_value_t = 10.0)]
    pub progress_every: f64,
    /// Submit to Slurm: an array of shards plus a dependent merge job.
    #[arg(long)]
    pub slurm: bool,
    /// With --slurm: print the scripts and sbatch commands, submit nothing.
    #[arg(long, requires = "slurm")]
    pub dry_run: bool,
    /// With --slurm: number of array tasks (shards) [default: one per 256 points].
    #[arg(long, requires = "slurm")]
    pub tasks: Option<usize>,
    /// With --slurm: at most T tasks running at once (`--array=…%T`).
    #[arg(long, requires = "slurm")]
    pub array_limit: Option<usize>,
    /// With --slurm: seconds before the time limit at which tasks are told to stop and requeue.
    #[arg(long, requires = "slurm", default_value_t = 120)]
    pub signal_margin: u64,
    /// With --slurm: an extra sbatch argument (repeatable), e.g. --sbatch-arg=--time=01:00:00.
    #[arg(long, requires = "slurm", allow_hyphen_values = true)]
    pub sbatch_arg: Vec<String>,
}

/// `etde merge` arguments.
#[derive(Debug, Args)]
pub struct MergeArgs {
    /// Batch folder (written by `etde batch -o DIR`).
    pub dir: PathBuf,
    /// Merged HDF5 file [default: DIR/merged.h5].
    #[arg(short, long)]
    pub output: Option<PathBuf>,
}
