//! Command-line interface (`etde <command> [job.toml] [-o out.h5]`).

use crate::config;
use crate::error::EtdeError;
use crate::io::{
    print_evolve_table, print_thresholds_table, write_evolve, write_thresholds, write_thresholds_csv,
    H5Writer,
};
use clap::{Args, Parser, Subcommand};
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

fn report_plots(paths: &[PathBuf], quiet: bool) {
    if !quiet {
        for p in paths {
            println!("wrote {}", p.display());
        }
    }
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
    /// Monte Carlo of the real networked control system (true collisions), with the analytic predictions.
    Simulate(JobArgs),
    /// Parameter sweeps (planned).
    Batch(JobArgs),
    /// Merge sweep shards (planned).
    Merge(JobArgs),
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
            let text = std::fs::read_to_string(p)
                .map_err(|source| EtdeError::ReadJob { path: p.display().to_string(), source })?;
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

fn output_path(args: &JobArgs, stem: &str) -> PathBuf {
    args.output.clone().unwrap_or_else(|| PathBuf::from(format!("{stem}.h5")))
}

/// Run the CLI; returns the process exit code.
pub fn run(cli: Cli) -> Result<(), EtdeError> {
    match cli.command {
        Command::Evolve(args) => evolve(&args, cli.quiet),
        Command::Thresholds(args) => thresholds(&args, cli.quiet),
        Command::Majorize(args) => majorize(&args, cli.quiet),
        Command::Region(args) => region(&args, cli.quiet),
        Command::Simulate(args) => simulate(&args, cli.quiet),
        Command::Batch(_) => Err(planned("batch")),
        Command::Merge(_) => Err(planned("merge")),
    }
}

fn planned(cmd: &str) -> EtdeError {
    EtdeError::Unsupported(format!("`etde {cmd}` is planned but not built yet; `etde evolve` works"))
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
    let job = config::evolve_job(&config::parse(&text)?)?;
    let out_path = output_path(args, &stem);
    let writer = H5Writer::create(&out_path, "evolve", &text)?;
    let t0 = std::time::Instant::now();
    let out = crate::commands::run_evolve(job)?;
    tracing::info!(elapsed_ms = t0.elapsed().as_secs_f64() * 1e3, "evolution done");
    write_evolve(&writer, &out)?;
    let path = writer.finish()?;
    if args.plot {
        for k in 0..out.loops.len() {
            let what =
                if out.loops.len() > 1 { format!("densities_loop_{}", k + 1) } else { "densities".into() };
            let fig = crate::figures::evolve_figure(&out, k)?;
            report_plots(&crate::plot::save(&fig, &plot_stem(&path, &what))?, quiet);
        }
    }
    if !quiet {
        let stdout = std::io::stdout();
        print_evolve_table(&out, stdout.lock())
            .map_err(|e| EtdeError::Output { path: "stdout".into(), msg: e.to_string() })?;
        println!("wrote {}", display(&path));
    }
    Ok(())
}

fn thresholds(args: &JobArgs, quiet: bool) -> Result<(), EtdeError> {
    let (text, stem) = load(
        args,
        "threshold_example",
        config::THRESHOLD_EXAMPLE,
        "the paper's threshold example (A = 1.5, noise_cov = 1, constant p_event = 0.8, M = 5, R = 10, persistence 0.4, D = 12)",
        quiet,
    )?;
    let job = config::thresholds_job(&config::parse(&text)?)?;
    let out_path = output_path(args, &stem);
    let csv_path = out_path.with_extension("csv");
    let writer = H5Writer::create(&out_path, "thresholds", &text)?;
    let out = crate::commands::run_thresholds(job)?;
    write_thresholds(&writer, &out)?;
    write_thresholds_csv(&csv_path, &out)?;
    let path = match writer.finish() {
        Ok(p) => p,
        Err(e) => {
            let _ = std::fs::remove_file(&csv_path);
            return Err(e);
        }
    };
    if args.plot {
        let fig = crate::figures::thresholds_figure(&out);
        report_plots(&crate::plot::save(&fig, &plot_stem(&path, "thresholds"))?, quiet);
    }
    if !quiet {
        let stdout = std::io::stdout();
        print_thresholds_table(&out, stdout.lock())
            .map_err(|e| EtdeError::Output { path: "stdout".into(), msg: e.to_string() })?;
        println!("wrote {} and {}", display(&path), display(&csv_path));
    }
    Ok(())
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
    let job = config::evolve_job(&parsed)?;
    let params = crate::commands::majorize_params(&parsed)?;
    let out_path = output_path(args, &stem);
    let writer = H5Writer::create(&out_path, "majorize", &text)?;
    let out = crate::commands::run_majorize(job, params)?;
    crate::io::write_majorize(&writer, &out)?;
    let path = writer.finish()?;
    if args.plot {
        for k in 0..out.rows.len() {
            let what = if out.rows.len() > 1 { format!("cdf_loop_{}", k + 1) } else { "cdf".into() };
            let fig = crate::figures::majorize_figure(&out, k);
            report_plots(&crate::plot::save(&fig, &plot_stem(&path, &what))?, quiet);
        }
    }
    if !quiet {
        let stdout = std::io::stdout();
        crate::io::print_majorize_table(&out, stdout.lock())
            .map_err(|e| EtdeError::Output { path: "stdout".into(), msg: e.to_string() })?;
        println!("wrote {}", display(&path));
    }
    Ok(())
}

fn region(args: &JobArgs, quiet: bool) -> Result<(), EtdeError> {
    use std::io::IsTerminal;
    let (text, stem) = load(
        args,
        "region_example",
        config::REGION_EXAMPLE,
        "the paper's region example (M = 5, R = 10, A = 1.5 beside 1.25 and 2, noise_cov = 1)",
        quiet,
    )?;
    let pb = config::region_job(&config::parse(&text)?)?;
    let out_path = output_path(args, &stem);
    let writer = H5Writer::create(&out_path, "region", &text)?;
    let rows = pb.p_event.len() as u64;
    let bar = if !quiet && std::io::stderr().is_terminal() {
        let b = indicatif::ProgressBar::new(rows);
        b.set_message("region rows");
        Some(b)
    } else {
        None
    };
    let step = (rows / 10).max(1);
    let progress = |done: usize| {
        if let Some(b) = &bar {
            b.set_position(done as u64);
        } else if !quiet && (done as u64 % step == 0 || done as u64 == rows) {
            tracing::info!(done, rows, "region progress");
            eprintln!("region: {done}/{rows} rows");
        }
    };
    let result = crate::region::sweep(&pb, crate::par::Par::default(), &progress);
    if let Some(b) = &bar {
        b.finish_and_clear();
    }
    crate::io::write_region(&writer, &pb, &result)?;
    let path = writer.finish()?;
    if args.plot {
        let fig = crate::figures::region_figure(&pb, &result);
        report_plots(&crate::plot::save(&fig, &plot_stem(&path, "region"))?, quiet);
    }
    if !quiet {
        let stdout = std::io::stdout();
        crate::io::print_region(&pb, &result, stdout.lock())
            .map_err(|e| EtdeError::Output { path: "stdout".into(), msg: e.to_string() })?;
        println!("wrote {}", display(&path));
    }
    Ok(())
}

fn simulate(args: &JobArgs, quiet: bool) -> Result<(), EtdeError> {
    use std::io::IsTerminal;
    let (text, stem) = load(
        args,
        "simulate_example",
        config::SIMULATE_EXAMPLE,
        "the paper's constant-policy design (A = 1.5, p_event 0.8, M = 5, R = 10, persistence 0.4) on the real network",
        quiet,
    )?;
    let parsed = config::parse(&text)?;
    let job = config::simulate_job(&parsed)?;
    let out_path = output_path(args, &stem);
    let writer = H5Writer::create(&out_path, "simulate", &text)?;
    let reps = job.replications as u64;
    let bar = if !quiet && std::io::stderr().is_terminal() {
        Some(indicatif::ProgressBar::new(reps))
    } else {
        None
    };
    let step = (reps / 10).max(1);
    let progress = |done: usize| {
        if let Some(b) = &bar {
            b.set_position(done as u64);
        } else if !quiet && (done as u64 % step == 0 || done as u64 == reps) {
            eprintln!("simulate: {done}/{reps} replications");
        }
    };
    let out = crate::commands::run_simulate(&parsed, job, crate::par::Par::default(), &progress)?;
    if let Some(b) = &bar {
        b.finish_and_clear();
    }
    crate::io::write_simulate(&writer, &out)?;
    let path = writer.finish()?;
    if args.plot {
        let fig = crate::figures::simulate_figure(&out);
        report_plots(&crate::plot::save(&fig, &plot_stem(&path, "simulation"))?, quiet);
    }
    if !quiet {
        let stdout = std::io::stdout();
        crate::io::print_simulate(&out, stdout.lock())
            .map_err(|e| EtdeError::Output { path: "stdout".into(), msg: e.to_string() })?;
        println!("wrote {}", display(&path));
    }
    Ok(())
}

fn display(p: &Path) -> String {
    p.display().to_string()
}
