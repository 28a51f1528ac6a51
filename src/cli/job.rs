//! A job command on the command line: its clap subcommand (built from the
//! registry's [`Spec`]), reading the job, planning and committing the
//! outputs.

use super::args::JobArgs;
use crate::commands::{Context, DefaultJob, Job, Options, Registered, Spec};
use crate::config::read_job;
use crate::error::EtdeError;
use crate::output::{H5Writer, OutputSet};
use clap::{value_parser, Arg, ArgAction, ArgMatches};
use std::path::{Path, PathBuf};

/// The clap subcommand of a registered command (`order`: its place in `--help`).
pub(super) fn subcommand(spec: &'static Spec, order: usize) -> clap::Command {
    let mut c = clap::Command::new(spec.name)
        .about(spec.about)
        .display_order(order)
        .arg(
            Arg::new("job")
                .value_name("JOB")
                .value_parser(value_parser!(PathBuf))
                .help("Job file (TOML). Without it the command runs its built-in default"),
        )
        .arg(
            Arg::new("output")
                .short('o')
                .long("output")
                .value_name("OUTPUT")
                .value_parser(value_parser!(PathBuf))
                .help("Output HDF5 file [default: <job stem>.h5 in the current folder]"),
        )
        .arg(
            Arg::new("plot")
                .long("plot")
                .action(ArgAction::SetTrue)
                .help("Also draw the command's figures (PNG and SVG, beside the output)"),
        )
        .arg(
            Arg::new("dpi")
                .long("dpi")
                .value_name("DPI")
                .value_parser(value_parser!(u32).range(48..=1200))
                .default_value("96")
                .help("Resolution of the --plot PNGs, 48 to 1200 pixels per inch (300 for print); SVG is vector"),
        )
        .arg(
            Arg::new("threads")
                .long("threads")
                .value_name("N")
                .value_parser(value_parser!(i64))
                .allow_negative_numbers(true)
                .help(
                    "Worker threads, 1 to 4096 [default: SLURM_CPUS_PER_TASK, else all cores]; results do not \
                     depend on it",
                ),
        );
    for f in spec.flags {
        c = c.arg(Arg::new(f.name).long(f.name).action(ArgAction::SetTrue).help(f.help));
    }
    c
}

/// The arguments of a registered command's subcommand.
pub(super) fn args(spec: &'static Spec, m: &ArgMatches) -> JobArgs {
    let flags = spec.flags.iter().filter(|f| m.get_flag(f.name)).map(|f| f.name).collect();
    JobArgs {
        job: m.get_one::<PathBuf>("job").cloned(),
        output: m.get_one::<PathBuf>("output").cloned(),
        options: Options { plot: m.get_flag("plot"), flags },
        threads: m.get_one::<i64>("threads").copied(),
        dpi: m.get_one::<u32>("dpi").copied().unwrap_or(crate::output::plot::BASE_DPI),
    }
}

/// The job text and the output stem: the job file's, or the default's.
fn load(args: &JobArgs, default: &DefaultJob, quiet: bool) -> Result<(String, String), EtdeError> {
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
                    "no job file given: running the built-in default, {} (data/{}.toml)",
                    default.what, default.name
                );
            }
            Ok((default.text.to_string(), default.name.to_string()))
        }
    }
}

/// `etde <command> [job.toml] [-o out.h5] [--plot] [flags]`: validate
/// everything, plan the outputs, run, write to temporary names, print the
/// table, commit.
pub(super) fn run(cmd: &dyn Registered, args: &JobArgs, quiet: bool) -> Result<(), EtdeError> {
    let spec = cmd.spec();
    let threads = match args.threads {
        Some(t) => crate::limits::check_threads("--threads", t)?,
        None => crate::par::thread_budget(None)?,
    };
    let (text, stem) = load(args, &spec.default_job, quiet)?;
    // Validate everything before touching the output.
    let job = Job::parse(text, args.job.as_deref())?;
    let (prepared, notes) = cmd.prepare_dyn(&job, &args.options)?;
    if !quiet {
        for n in notes {
            eprintln!("{n}");
        }
    }
    let plan = prepared.plan().clone();
    let mut inputs: Vec<&Path> = args.job.iter().map(|p| p.as_path()).collect();
    inputs.extend(plan.inputs.iter().map(|p| p.as_path()));
    let out_path = args.output.clone().unwrap_or_else(|| PathBuf::from(format!("{stem}.h5")));
    let outs = plan_outputs(&inputs, &out_path, &plan.extras, &plan.figures)?;
    let writer =
        H5Writer::create_at(&outs.h5, &outs.h5_dest(), spec.name, &job.text)?.with_entries(spec.datasets);
    writer.root_attr("threads", &threads.to_string())?;
    let progress = super::progress::for_cli(quiet);
    let done = crate::par::with_pool(threads, |par| prepared.run(Context { par, progress: &progress }))??;
    done.write(&writer)?;
    writer.close()?;
    done.write_extras(&outs.extras)?;
    for (k, (png, svg)) in outs.plots.iter().enumerate() {
        crate::output::plot::save_to(&done.figure(k)?, png, svg, args.dpi)?;
    }
    finish_run(outs, quiet, |to| done.print(to))
}

/// The planned outputs of one run: the HDF5 file, extra files (CSV) and
/// the figures' PNG + SVG pairs, all written to temporary names and renamed
/// together at the end (`OutputSet`).
pub(super) struct RunOutputs {
    set: OutputSet,
    pub(super) h5: PathBuf,
    extras: Vec<PathBuf>,
    plots: Vec<(PathBuf, PathBuf)>,
}

impl RunOutputs {
    /// The final HDF5 path (a symlink given as `-o` resolved).
    pub(super) fn h5_dest(&self) -> PathBuf {
        self.set.dest(0).to_path_buf()
    }
}

/// `<out stem>_<what>` beside the output file.
fn plot_stem(out: &Path, what: &str) -> PathBuf {
    let stem = out.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "etde".into());
    out.with_file_name(format!("{stem}_{what}"))
}

/// Plan the outputs: `-o` (checked: a regular file or none, not an input),
/// then `extra_ext` files beside it, then the figures `plot_whats`.
pub(super) fn plan_outputs(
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
pub(super) fn finish_run(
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
        let names: Vec<String> = paths.iter().map(|p| p.display().to_string()).collect();
        // The files are in place: a closed stdout no longer matters.
        let _ = writeln!(stdout.lock(), "wrote {}", names.join(", "));
    }
    Ok(())
}
