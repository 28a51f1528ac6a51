//! Command-line interface (`etde <command> [job.toml] [-o out.h5]`).

use crate::config;
use crate::error::EtdeError;
use crate::output::{
    print_evolve_table, print_thresholds_table, write_evolve, write_thresholds, write_thresholds_csv,
    H5Writer, OutputSet,
};
use clap::{Args, Parser, Subcommand};

mod batch;
pub(crate) mod progress;
use std::path::{Path, PathBuf};

/// etde: event-triggered density evolution over shared CSMA networks.
#[derive(Debug, Parser)]
#[command(name = "etde", version, about, long_about = None)]
pub struct Cli {
    /// Print only errors (no table, no notes).
    #[arg(short, long, global = true)]
    pub quiet: bool,
    /// The command.
    #[command(subcommand)]
    pub command: Command,
}

/// Job file and output path, shared by all commands.
#[derive(Debug, Args)]
pub struct JobArgs {
    /// Job file (TOML). Without it the command runs its built-in default.
    pub job: Option<PathBuf>,
    /// Output HDF5 file [default: <job stem>.h5 in the current folder].
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    /// Also draw the command's figures (PNG and SVG, beside the output).
    #[arg(long)]
    pub plot: bool,
}

/// `<out stem>_<what>` beside the output file.
fn plot_stem(out: &Path, what: &str) -> PathBuf {
    let stem = out.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "etde".into());
    out.with_file_name(format!("{stem}_{what}"))
}

/// The commands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Density evolution for given thresholds Δ_d and a fixed delivery or busy probability.
    Evolve(JobArgs),
    /// Threshold synthesis from target event probabilities (policies), with the network fixed point.
    Thresholds(JobArgs),
    /// CDF majorization of each density against its Gaussian bound, with the stability report.
    Majorize(JobArgs),
    /// Constant-policy design region over (p_event, persistence): reliability, loss, busy, Theorem-2 mask.
    Region(JobArgs),
    /// Choose policies, persistence (and attempts) together: scan, Nelder–Mead, sensitivity, --verify by simulation.
    Design(DesignArgs),
    /// Monte Carlo of the real networked control system (true collisions), with the analytic predictions.
    Simulate(JobArgs),
    /// Parameter sweeps: run a sweep file's points (in parallel, in shards, resumable) into a folder.
    Batch(BatchArgs),
    /// Stack a batch folder's results along the sweep axes into one HDF5 file.
    Merge(MergeArgs),
    /// (internal) One point of a batch with `[batch] point_timeout`, in its own process.
    #[command(name = "batch-point", hide = true)]
    BatchPoint(BatchPointArgs),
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

/// `etde design` arguments.
#[derive(Debug, Args)]
pub struct DesignArgs {
    /// Job file, output, plot.
    #[command(flatten)]
    pub job: JobArgs,
    /// Also simulate the designed and the reference design (the job's own values) by Monte Carlo.
    #[arg(long)]
    pub verify: bool,
    /// Correct the designed thresholds with the Monte Carlo (common random numbers) until the
    /// simulated event probability per delay meets its target within 2 SE.
    #[arg(long)]
    pub calibrate: bool,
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

/// Exit status for an error: 2 for bad input, 1 for anything else.
pub fn exit_code(e: &EtdeError) -> i32 {
    match e {
        EtdeError::ReadJob { .. }
        | EtdeError::Parse(_)
        | EtdeError::Invalid { .. }
        | EtdeError::Missing { .. }
        | EtdeError::Unsupported(_) => 2,
        _ => 1,
    }
}

fn load(
    args: &JobArgs,
    default_name: &str,
    default_text: &str,
    what: &str,
    quiet: bool,
) -> Result<(String, String), EtdeError> {
    match &args.job {
        Some(p) => {
            let text = read_job(p)?;
            let stem =
                p.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "etde".into());
            Ok((text, stem))
        }
        None => {
            if !quiet {
                eprintln!(
                    "no job file given: running the built-in default, {what} (data/{default_name}.toml)"
                );
            }
            Ok((default_text.to_string(), default_name.to_string()))
        }
    }
}

/// Largest job file read (a job is a few kilobytes; this keeps `/dev/zero`
/// or a wrong file from being read into memory).
pub const MAX_JOB_BYTES: u64 = 16 << 20;

/// Read a job file: a regular file of at most [`MAX_JOB_BYTES`].
pub(crate) fn read_job(p: &Path) -> Result<String, EtdeError> {
    use std::io::Read;
    let err = |source| EtdeError::ReadJob { path: p.display().to_string(), source };
    let meta = std::fs::metadata(p).map_err(err)?;
    if !meta.is_file() {
        return Err(crate::error::invalid(
            "job file",
            p.display(),
            "a regular file (not a folder, device or fifo)",
        ));
    }
    let mut text = String::new();
    std::fs::File::open(p).map_err(err)?.take(MAX_JOB_BYTES + 1).read_to_string(&mut text).map_err(err)?;
    if text.len() as u64 > MAX_JOB_BYTES {
        return Err(crate::error::invalid(
            "job file",
            format!("{} (over {} bytes)", p.display(), MAX_JOB_BYTES),
            "a job file of at most 16 MiB",
        ));
    }
    Ok(text)
}

fn output_path(args: &JobArgs, stem: &str) -> PathBuf {
    args.output.clone().unwrap_or_else(|| PathBuf::from(format!("{stem}.h5")))
}

/// Run the CLI; returns the process exit code (0, or a batch's
/// [`crate::batch::EXIT_SOME_FAILED`] / [`crate::batch::EXIT_STOPPED`]).
pub fn run(cli: Cli) -> Result<i32, EtdeError> {
    // A batch handles its own signals (stop cleanly, keep what is done).
    if !matches!(cli.command, Command::Batch(_)) {
        crate::output::install_signal_cleanup(progress::for_cli(cli.quiet));
    }
    let done = |r: Result<(), EtdeError>| r.map(|_| 0);
    match cli.command {
        Command::Evolve(args) => done(evolve(&args, cli.quiet)),
        Command::Thresholds(args) => done(thresholds(&args, cli.quiet)),
        Command::Majorize(args) => done(majorize(&args, cli.quiet)),
        Command::Region(args) => done(region(&args, cli.quiet)),
        Command::Design(args) => done(design(&args, cli.quiet)),
        Command::Simulate(args) => done(simulate(&args, cli.quiet)),
        Command::Batch(args) => batch::batch_cli(&args, cli.quiet),
        Command::Merge(args) => batch::merge_cli(&args, cli.quiet).map(|_| 0),
        Command::BatchPoint(args) => batch::batch_point_cli(&args).map(|_| 0),
    }
}

/// The planned outputs of one run: the HDF5 file, extra files (CSV) and
/// the figures' PNG + SVG pairs, all written to temporary names and renamed
/// together at the end (`OutputSet`).
pub(crate) struct RunOutputs {
    pub(crate) set: OutputSet,
    pub(crate) h5: PathBuf,
    extras: Vec<PathBuf>,
    plots: Vec<(PathBuf, PathBuf)>,
}

impl RunOutputs {
    /// The final HDF5 path (a symlink given as `-o` resolved).
    pub(crate) fn h5_dest(&self) -> PathBuf {
        self.set.dest(0).to_path_buf()
    }
}

/// Plan the outputs: `-o` (checked: a regular file or none, not an input),
/// then `extra_ext` files beside it, then the figures `plot_whats`.
pub(crate) fn plan_outputs(
    inputs: &[&Path],
    out_path: &Path,
    extra_ext: &[&str],
    plot_whats: &[String],
) -> Result<RunOutputs, EtdeError> {
    let mut set = OutputSet::new(inputs);
    let h5 = set.plan(out_path, "-o")?;
    let dest = set.dest(0).to_path_buf();
    let mut extras = Vec::new();
    for ext in extra_ext {
        extras.push(set.plan(&dest.with_extension(ext), &format!("the .{ext} file beside -o"))?);
    }
    let mut plots = Vec::new();
    for w in plot_whats {
        let stem = plot_stem(&dest, w);
        let png = set.plan(&stem.with_extension("png"), "--plot (PNG)")?;
        let svg = set.plan(&stem.with_extension("svg"), "--plot (SVG)")?;
        plots.push((png, svg));
    }
    Ok(RunOutputs { set, h5, extras, plots })
}

/// Print the table (an error, e.g. a closed pipe, aborts before any output
/// is committed), commit the outputs, then say what was written.
pub(crate) fn finish_run(
    outs: RunOutputs,
    quiet: bool,
    table: impl FnOnce(&mut dyn std::io::Write) -> std::io::Result<()>,
) -> Result<(), EtdeError> {
    use std::io::Write;
    let stdout = std::io::stdout();
    if !quiet {
        let mut lock = stdout.lock();
        table(&mut lock).and_then(|_| lock.flush()).map_err(|e| EtdeError::Output {
            path: "stdout".into(),
            msg: format!("{e}; nothing was written"),
        })?;
    }
    let paths = outs.set.commit()?;
    if !quiet {
        let names: Vec<String> = paths.iter().map(|p| display(p)).collect();
        // The files are in place: a closed stdout no longer matters.
        let _ = writeln!(stdout.lock(), "wrote {}", names.join(", "));
    }
    Ok(())
}

fn job_inputs(args: &JobArgs) -> Vec<&Path> {
    args.job.iter().map(|p| p.as_path()).collect()
}

/// The job's sections against `command`'s rule (`config::SECTIONS`): an
/// error for a section it neither reads nor tolerates, a note on stderr for
/// each tolerated one (none with `-q`).
fn check_sections(parsed: &config::JobFile, command: &str, quiet: bool) -> Result<(), EtdeError> {
    let notes = config::check_sections(parsed, command)?;
    if !quiet {
        for n in notes {
            eprintln!("{n}");
        }
    }
    Ok(())
}

fn evolve(args: &JobArgs, quiet: bool) -> Result<(), EtdeError> {
    let (text, stem) = load(
        args,
        "majorization_example",
        config::MAJORIZATION_EXAMPLE,
        "the paper's majorization example (A = 2, noise_cov = 1, Delta_d = 1, persistence 1, busy 0.6, D = 6)",
        quiet,
    )?;
    // Validate everything before touching the output.
    let parsed = config::parse(&text)?;
    if let Some(vj) = config::vector_job(&parsed, "evolve")? {
        check_sections(&parsed, "evolve", quiet)?;
        return evolve_vector(args, quiet, &text, &stem, vj, "evolve");
    }
    let job = config::evolve_job(&parsed)?;
    check_sections(&parsed, "evolve", quiet)?;
    if args.plot {
        for (lp, &auto) in job.loops.iter().zip(&job.auto) {
            config::plot_needs_densities(&job.densities, (!auto).then_some(lp.thresholds.len()))?;
        }
    }
    let n = job.loops.len();
    let whats: Vec<String> = if !args.plot {
        vec![]
    } else if n > 1 {
        (1..=n).map(|k| format!("densities_loop_{k}")).collect()
    } else {
        vec!["densities".into()]
    };
    let outs = plan_outputs(&job_inputs(args), &output_path(args, &stem), &[], &whats)?;
    let writer = H5Writer::create_at(&outs.h5, &outs.h5_dest(), "evolve", &text)?;
    let t0 = std::time::Instant::now();
    let out = crate::runs::run_evolve(job, &progress::for_cli(quiet))?;
    tracing::info!(elapsed_ms = t0.elapsed().as_secs_f64() * 1e3, "evolution done");
    write_evolve(&writer, &out)?;
    writer.close()?;
    for (k, (png, svg)) in outs.plots.iter().enumerate() {
        crate::output::plot::save_to(&crate::output::figures::evolve_figure(&out, k)?, png, svg)?;
    }
    finish_run(outs, quiet, |to| print_evolve_table(&out, to))
}

fn evolve_vector(
    args: &JobArgs,
    quiet: bool,
    text: &str,
    stem: &str,
    job: config::VectorJob,
    command: &str,
) -> Result<(), EtdeError> {
    if args.plot {
        let horizon = job.targets.as_ref().map_or(job.thresholds.len(), |t| t.len());
        config::plot_needs_densities(&job.densities, Some(horizon))?;
    }
    let whats: Vec<String> = if args.plot { vec!["densities".into()] } else { vec![] };
    let outs = plan_outputs(&job_inputs(args), &output_path(args, stem), &[], &whats)?;
    let writer = H5Writer::create_at(&outs.h5, &outs.h5_dest(), command, text)?;
    let out = crate::runs::run_vector_evolve(job, crate::par::Par::default(), &progress::for_cli(quiet))?;
    crate::output::write_vector(&writer, &out)?;
    writer.close()?;
    if let Some((png, svg)) = outs.plots.first() {
        crate::output::plot::save_to(&crate::output::figures::vector_figure(&out), png, svg)?;
    }
    finish_run(outs, quiet, |to| crate::output::print_vector(&out, to))
}

fn thresholds(args: &JobArgs, quiet: bool) -> Result<(), EtdeError> {
    let (text, stem) = load(
        args,
        "threshold_example",
        config::THRESHOLD_EXAMPLE,
        "the paper's threshold example (A = 1.5, noise_cov = 1, constant p_event = 0.8, M = 5, R = 10, persistence 0.4, D = 12)",
        quiet,
    )?;
    let parsed = config::parse(&text)?;
    if let Some(vj) = config::vector_job(&parsed, "thresholds")? {
        check_sections(&parsed, "thresholds", quiet)?;
        return evolve_vector(args, quiet, &text, &stem, vj, "thresholds");
    }
    let job = config::thresholds_job(&parsed)?;
    check_sections(&parsed, "thresholds", quiet)?;
    let whats: Vec<String> = if args.plot { vec!["thresholds".into()] } else { vec![] };
    let outs = plan_outputs(&job_inputs(args), &output_path(args, &stem), &["csv"], &whats)?;
    let writer = H5Writer::create_at(&outs.h5, &outs.h5_dest(), "thresholds", &text)?;
    let out = crate::runs::run_thresholds(job, &progress::for_cli(quiet))?;
    write_thresholds(&writer, &out)?;
    writer.close()?;
    write_thresholds_csv(&outs.extras[0], &out)?;
    if let Some((png, svg)) = outs.plots.first() {
        crate::output::plot::save_to(&crate::output::figures::thresholds_figure(&out), png, svg)?;
    }
    finish_run(outs, quiet, |to| print_thresholds_table(&out, to))
}

fn majorize(args: &JobArgs, quiet: bool) -> Result<(), EtdeError> {
    let (text, stem) = load(
        args,
        "majorize_example",
        config::MAJORIZE_EXAMPLE,
        "the paper's CDF majorization example (A = 2, noise_cov = 1, Delta = 1, persistence 1, busy 0.6, d = 1..5)",
        quiet,
    )?;
    let parsed = config::parse(&text)?;
    if let Some(vj) = config::vector_job(&parsed, "majorize")? {
        check_sections(&parsed, "majorize", quiet)?;
        return evolve_vector(args, quiet, &text, &stem, vj, "majorize");
    }
    let job = config::evolve_job_for(&parsed, "majorize")?;
    let params = crate::runs::majorize_params(&parsed)?;
    check_sections(&parsed, "majorize", quiet)?;
    let n = job.loops.len();
    let whats: Vec<String> = if !args.plot {
        vec![]
    } else if n > 1 {
        (1..=n).map(|k| format!("cdf_loop_{k}")).collect()
    } else {
        vec!["cdf".into()]
    };
    let outs = plan_outputs(&job_inputs(args), &output_path(args, &stem), &[], &whats)?;
    let writer = H5Writer::create_at(&outs.h5, &outs.h5_dest(), "majorize", &text)?;
    let out = crate::runs::run_majorize(job, params, &progress::for_cli(quiet))?;
    crate::output::write_majorize(&writer, &out)?;
    writer.close()?;
    for (k, (png, svg)) in outs.plots.iter().enumerate() {
        crate::output::plot::save_to(&crate::output::figures::majorize_figure(&out, k), png, svg)?;
    }
    finish_run(outs, quiet, |to| crate::output::print_majorize_table(&out, to))
}

fn design(args: &DesignArgs, quiet: bool) -> Result<(), EtdeError> {
    let (text, stem) = load(
        &args.job,
        "design_example",
        config::DESIGN_EXAMPLE,
        "the paper's network (M = 5, A = 1.5, R = 10) with p_event and persistence chosen together, exact model",
        quiet,
    )?;
    // Validate before creating anything.
    let parsed = config::parse(&text)?;
    let table: toml::Table = text.parse().map_err(|e| EtdeError::Numerics(format!("job file: {e}")))?;
    let problem = crate::design::DesignProblem::new(&table)?;
    if args.verify || args.calibrate {
        crate::design::check_verify(&problem)?;
    }
    check_sections(&parsed, "design", quiet)?;
    let whats: Vec<String> = if args.job.plot { vec!["landscape".into()] } else { vec![] };
    let outs = plan_outputs(&job_inputs(&args.job), &output_path(&args.job, &stem), &[], &whats)?;
    let writer = H5Writer::create_at(&outs.h5, &outs.h5_dest(), "design", &text)?;
    let progress = progress::for_cli(quiet);
    let out =
        crate::design::run_design(&text, args.verify, args.calibrate, crate::par::Par::default(), &progress)?;
    crate::output::write_design(&writer, &out)?;
    writer.close()?;
    if let Some((png, svg)) = outs.plots.first() {
        crate::output::plot::save_to(&crate::output::figures::design_figure(&out), png, svg)?;
    }
    finish_run(outs, quiet, |to| crate::output::print_design(&out, to))
}

fn region(args: &JobArgs, quiet: bool) -> Result<(), EtdeError> {
    let (text, stem) = load(
        args,
        "region_example",
        config::REGION_EXAMPLE,
        "the paper's region example (M = 5, R = 10, A = 1.5 beside 1.25 and 2, noise_cov = 1)",
        quiet,
    )?;
    let parsed = config::parse(&text)?;
    let pb = config::region_job(&parsed)?;
    check_sections(&parsed, "region", quiet)?;
    let whats: Vec<String> = if args.plot { vec!["region".into()] } else { vec![] };
    let outs = plan_outputs(&job_inputs(args), &output_path(args, &stem), &[], &whats)?;
    let writer = H5Writer::create_at(&outs.h5, &outs.h5_dest(), "region", &text)?;
    let result = crate::model::region::sweep(&pb, crate::par::Par::default(), &progress::for_cli(quiet));
    crate::output::write_region(&writer, &pb, &result)?;
    writer.close()?;
    if let Some((png, svg)) = outs.plots.first() {
        crate::output::plot::save_to(&crate::output::figures::region_figure(&pb, &result), png, svg)?;
    }
    finish_run(outs, quiet, |to| crate::output::print_region(&pb, &result, to))
}

fn simulate(args: &JobArgs, quiet: bool) -> Result<(), EtdeError> {
    let (text, stem) = load(
        args,
        "simulate_example",
        config::SIMULATE_EXAMPLE,
        "the paper's constant-policy design (A = 1.5, p_event 0.8, M = 5, R = 10, persistence 0.4) on the real network",
        quiet,
    )?;
    let parsed = config::parse(&text)?;
    let job = config::simulate_job(&parsed)?;
    check_sections(&parsed, "simulate", quiet)?;
    let whats: Vec<String> = if args.plot { vec!["simulation".into()] } else { vec![] };
    let design = parsed.simulate.as_ref().and_then(|s| s.thresholds_file.as_ref()).map(PathBuf::from);
    let mut inputs = job_inputs(args);
    if let Some(d) = &design {
        inputs.push(d.as_path());
    }
    let outs = plan_outputs(&inputs, &output_path(args, &stem), &[], &whats)?;
    let writer = H5Writer::create_at(&outs.h5, &outs.h5_dest(), "simulate", &text)?;
    let out = crate::runs::run_simulate(&parsed, job, crate::par::Par::default(), &progress::for_cli(quiet))?;
    crate::output::write_simulate(&writer, &out)?;
    writer.close()?;
    if let Some((png, svg)) = outs.plots.first() {
        crate::output::plot::save_to(&crate::output::figures::simulate_figure(&out), png, svg)?;
    }
    finish_run(outs, quiet, |to| crate::output::print_simulate(&out, to))
}

fn display(p: &Path) -> String {
    p.display().to_string()
}
