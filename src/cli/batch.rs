//! `etde batch` and `etde merge` on the command line.

use super::args::{BatchArgs, MergeArgs};
use crate::batch::{self, slurm, BatchParams, Shard, Sweep};
use crate::error::{invalid, EtdeError};
use std::io::Write;
use std::path::{Path, PathBuf};

fn absolute(p: &Path) -> PathBuf {
    std::path::absolute(p).unwrap_or_else(|_| p.to_path_buf())
}

fn stem(p: &Path) -> String {
    p.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "sweep".into())
}

/// Largest `--progress-every`, seconds (a day).
const MAX_PROGRESS_EVERY_S: f64 = 86_400.0;

fn stopped_early(sig: i32, when: &str) -> i32 {
    eprintln!("batch: stopped by signal {sig} {when}; nothing was run (rerun the same command to start)");
    batch::EXIT_STOPPED
}

/// `etde batch`: returns the exit code (0, 3: some points failed, 75:
/// stopped by a signal, resumable).
pub(crate) fn batch_cli(args: &BatchArgs, quiet: bool) -> Result<i32, EtdeError> {
    // From here on SIGINT, SIGTERM, SIGHUP and SIGUSR1 end the run with 75
    // (Slurm requeues), whatever it is doing.
    let stop = batch::Stop::install();
    let pe = args.progress_every;
    if !(pe.is_finite() && pe > 0.0 && pe <= MAX_PROGRESS_EVERY_S) {
        return Err(invalid(
            "--progress-every",
            pe,
            &format!("seconds in (0, {MAX_PROGRESS_EVERY_S}] (a day)"),
        ));
    }
    let text = crate::config::read_job(&args.sweep)?;
    let origin = args.sweep.parent().map(|p| if p.as_os_str().is_empty() { Path::new(".") } else { p });
    let sweep = Sweep::parse(&text, origin)?;
    let threads = crate::par::thread_budget(args.threads)?;
    if let Some(sig) = stop.signal() {
        return Ok(stopped_early(sig, "while reading the sweep"));
    }
    // A long validation (millions of points) says how far it is.
    let t0 = std::time::Instant::now();
    let last = std::cell::Cell::new(0.0f64);
    let progress = |k: usize, n: usize| {
        let el = t0.elapsed().as_secs_f64();
        if !quiet && k < n && el - last.get() >= pe.max(2.0) {
            last.set(el);
            eprintln!("batch: validating the sweep: {k}/{n} points checked, elapsed {el:.0}s");
        }
    };
    let n = match batch::validate_points(&sweep, threads, &stop, &progress)? {
        batch::Checked::Points(n) => n,
        batch::Checked::Stopped(sig) => return Ok(stopped_early(sig, "while validating the sweep's points")),
    };
    if args.list {
        return print_list(&sweep, &stop);
    }
    let dir = args.output.clone().unwrap_or_else(|| PathBuf::from(format!("{}_batch", stem(&args.sweep))));
    if args.slurm {
        return submit(args, &sweep, &dir, n, quiet);
    }
    let shard = match &args.shard {
        Some(s) => Shard::parse(s)?,
        None => Shard::from_env()?.unwrap_or(Shard::ALL),
    };
    if let Some(sig) = stop.signal() {
        return Ok(stopped_early(sig, "before the folder was prepared"));
    }
    let progress = crate::cli::progress::for_cli(quiet);
    batch::run::prepare_folder(&sweep, &dir, &progress)?;
    let params = BatchParams {
        threads,
        shard,
        retry_failed: args.retry_failed,
        quiet,
        progress_every: std::time::Duration::from_secs_f64(pe),
    };
    let outcome = batch::run_batch(&sweep, &dir, &params, &stop, &progress)?;
    if let batch::BatchOutcome::Complete { failed, .. } = outcome {
        if failed > 0 && !quiet {
            eprintln!(
                "batch: {failed} points failed (their errors are stored; `etde merge` lists them, --retry-failed reruns them); exit {}",
                batch::EXIT_SOME_FAILED
            );
        }
    }
    Ok(outcome.exit_code())
}

/// The hidden `etde batch-point` (a point of a sweep with
/// `[batch] point_timeout`, run in its own process).
pub(crate) fn batch_point_cli(args: &crate::cli::BatchPointArgs) -> Result<(), EtdeError> {
    batch::run::point_child(&args.command, &args.id, &args.out)
}

fn print_list(sweep: &Sweep, stop: &batch::Stop) -> Result<i32, EtdeError> {
    let out = std::io::stdout();
    let mut o = std::io::BufWriter::new(out.lock());
    let n = sweep.len();
    let dims: Vec<String> =
        (0..sweep.dims().len()).map(|k| format!("{} ({})", sweep.dim_name(k), sweep.dims()[k].len)).collect();
    let shape = if dims.is_empty() { "no axes: the base job".to_string() } else { dims.join(" × ") };
    let werr = |e: std::io::Error| EtdeError::Output { path: "stdout".into(), msg: e.to_string() };
    writeln!(o, "# {n} points of `etde {}`: {shape}", sweep.command().name()).map_err(werr)?;
    writeln!(o, "# index  id                                coordinates").map_err(werr)?;
    for i in 0..n {
        if let Some(sig) = stop.signal() {
            let _ = o.flush();
            eprintln!("batch: stopped by signal {sig} while listing the points");
            return Ok(batch::EXIT_STOPPED);
        }
        let p = sweep.point(i)?;
        writeln!(o, "{:7}  {}  {}", p.index, p.id, sweep.describe(&p.coords)).map_err(werr)?;
    }
    writeln!(o, "{n} points").map_err(werr)?;
    o.flush().map_err(werr)?;
    Ok(0)
}

fn submit(args: &BatchArgs, sweep: &Sweep, dir: &Path, n: usize, quiet: bool) -> Result<i32, EtdeError> {
    let dir = absolute(dir);
    let tasks = args.tasks.unwrap_or_else(|| n.div_ceil(slurm::DEFAULT_POINTS_PER_TASK).max(1));
    let plan = slurm::SlurmPlan {
        etde: std::env::current_exe()
            .map_err(|e| EtdeError::Output { path: "etde".into(), msg: e.to_string() })?,
        merged: dir.join("merged.h5"),
        dir: dir.clone(),
        tasks,
        max_array_size: if args.dry_run {
            slurm::max_array_size().unwrap_or(slurm::DEFAULT_MAX_ARRAY_SIZE)
        } else {
            slurm::max_array_size().ok_or_else(|| {
                EtdeError::Unsupported("`scontrol show config` gave no MaxArraySize: is Slurm reachable from here? (--dry-run prints the scripts)".into())
            })?
        },
        array_limit: args.array_limit,
        signal_margin_s: args.signal_margin,
        sbatch_args: args.sbatch_arg.clone(),
        name: format!("etde-{}", stem(&args.sweep)),
        threads: args.threads,
    };
    plan.check(n)?;
    let arrays = slurm::arrays(plan.tasks, plan.max_array_size);
    if args.dry_run {
        let out = std::io::stdout();
        let mut o = out.lock();
        let werr = |e: std::io::Error| EtdeError::Output { path: "stdout".into(), msg: e.to_string() };
        writeln!(
            o,
            "# dry run: {n} points in {} tasks ({} array job(s)); nothing written or submitted",
            plan.tasks,
            arrays.len()
        )
        .map_err(werr)?;
        let extra: String = plan.sbatch_args.iter().map(|a| format!(" {}", slurm::quote(a))).collect();
        for (name, text) in plan.sbatch_lines() {
            let dep = if name == "merge.sh" { " --dependency=afterany:<array job ids>" } else { "" };
            writeln!(o, "\n# sbatch --parsable{extra}{dep} {}", dir.join("slurm").join(&name).display())
                .map_err(werr)?;
            write!(o, "{text}").map_err(werr)?;
        }
        return Ok(0);
    }
    batch::run::prepare_folder(sweep, &dir, &crate::cli::progress::for_cli(quiet))?;
    let (ids, mid) = slurm::submit(&plan)?;
    if !quiet {
        println!(
            "submitted {n} points as {} array task(s): job(s) {}; merge job {mid} (afterany)",
            plan.tasks,
            ids.join(", ")
        );
        println!("watch:  squeue -j {},{mid}    logs: {}", ids.join(","), dir.join("slurm/logs").display());
        println!(
            "result: {} (or run `etde merge {}` on a partial folder)",
            plan.merged.display(),
            dir.display()
        );
    } else {
        println!("{} {mid}", ids.join(" "));
    }
    Ok(0)
}

/// `etde merge`.
pub(crate) fn merge_cli(args: &MergeArgs, quiet: bool) -> Result<(), EtdeError> {
    // The folder before the output planned inside it (`merge FILE`).
    if !args.dir.is_dir() {
        let allowed = "a batch folder (written by `etde batch -o DIR`)";
        return Err(crate::error::invalid("DIR", args.dir.display(), allowed));
    }
    let out = args.output.clone().unwrap_or_else(|| args.dir.join("merged.h5"));
    let manifest = args.dir.join(batch::run::MANIFEST);
    // Every file the merge reads is an input the output must not replace.
    let parts = batch::store::part_files(&args.dir);
    let mut inputs: Vec<&Path> = vec![manifest.as_path()];
    inputs.extend(parts.iter().map(|p| p.as_path()));
    refuse_part_name(&args.dir, &out)?;
    let outs = super::job::plan_outputs(&inputs, &out, &[], &[])?;
    let report = batch::merge(&args.dir, &outs.h5, &outs.h5_dest())?;
    super::job::finish_run(outs, quiet, |to| print_report(&report, to))
}

/// A merged file named like a part file inside the folder would be read as
/// one by the next merge or resume.
fn refuse_part_name(dir: &Path, out: &Path) -> Result<(), EtdeError> {
    let name = out.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    if !(name.starts_with("part-") && name.ends_with(".h5")) {
        return Ok(());
    }
    let parent = match out.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let same = match (parent.canonicalize(), dir.canonicalize()) {
        (Ok(a), Ok(b)) => a == b,
        _ => false,
    };
    if same {
        return Err(invalid(
            "-o",
            out.display(),
            "a file that is not a part file of the folder being merged (part-*.h5 inside it are the merge's inputs)",
        ));
    }
    Ok(())
}

fn print_report(r: &batch::MergeReport, to: &mut dyn Write) -> std::io::Result<()> {
    writeln!(
        to,
        "merged {} points: {} done, {} failed, {} missing",
        r.total,
        r.done,
        r.failed.len(),
        r.missing.len()
    )?;
    const SHOWN: usize = 20;
    for (i, c, e) in r.failed.iter().take(SHOWN) {
        writeln!(to, "  failed  {i:7}  {c}: {e}")?;
    }
    if r.failed.len() > SHOWN {
        writeln!(
            to,
            "  … and {} more failed (all in /points/status and /points/error)",
            r.failed.len() - SHOWN
        )?;
    }
    for (i, c) in r.missing.iter().take(SHOWN) {
        writeln!(to, "  missing {i:7}  {c}")?;
    }
    if r.missing.len() > SHOWN {
        writeln!(to, "  … and {} more missing (all in /points/status)", r.missing.len() - SHOWN)?;
    }
    if r.extra > 0 {
        writeln!(
            to,
            "  {} stored results belong to no point of the current sweep.toml (not merged)",
            r.extra
        )?;
    }
    for (p, why) in &r.unreadable {
        writeln!(to, "  unreadable part file {}: {why}", p.display())?;
    }
    Ok(())
}
