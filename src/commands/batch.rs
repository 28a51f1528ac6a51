//! `etde batch` and `etde merge` on the command line.

use crate::batch::{self, shard, slurm, BatchParams, Shard, Sweep};
use crate::cli::{BatchArgs, MergeArgs};
use crate::error::{invalid, EtdeError};
use std::io::Write;
use std::path::{Path, PathBuf};

fn absolute(p: &Path) -> PathBuf {
    std::path::absolute(p).unwrap_or_else(|_| p.to_path_buf())
}

fn stem(p: &Path) -> String {
    p.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "sweep".into())
}

/// `etde batch`: returns the exit code (0, 3: some points failed, 75:
/// stopped by a signal, resumable).
pub fn batch_cli(args: &BatchArgs, quiet: bool) -> Result<i32, EtdeError> {
    let text = crate::cli::read_job(&args.sweep)?;
    let origin = args.sweep.parent().map(|p| if p.as_os_str().is_empty() { Path::new(".") } else { p });
    let sweep = Sweep::parse(&text, origin)?;
    if !(args.progress_every.is_finite() && args.progress_every > 0.0) {
        return Err(invalid("--progress-every", args.progress_every, "seconds > 0"));
    }
    let threads = shard::thread_budget(args.threads)?;
    let points = batch::validated_points(&sweep, threads)?;
    if args.list {
        print_list(&sweep, &points)?;
        return Ok(0);
    }
    let dir = args.output.clone().unwrap_or_else(|| PathBuf::from(format!("{}_batch", stem(&args.sweep))));
    if args.slurm {
        return submit(args, &sweep, &dir, points.len(), quiet);
    }
    let shard = match &args.shard {
        Some(s) => Shard::parse(s)?,
        None => Shard::from_env()?.unwrap_or(Shard::ALL),
    };
    batch::run::prepare_folder(&sweep, &dir)?;
    let params = BatchParams {
        threads,
        shard,
        retry_failed: args.retry_failed,
        quiet,
        progress_every: std::time::Duration::from_secs_f64(args.progress_every),
    };
    let outcome = batch::run_batch(&sweep, points, &dir, &params)?;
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

fn print_list(sweep: &Sweep, points: &[batch::Point]) -> Result<(), EtdeError> {
    let out = std::io::stdout();
    let mut o = out.lock();
    let dims: Vec<String> =
        (0..sweep.dims().len()).map(|k| format!("{} ({})", sweep.dim_name(k), sweep.dims()[k].len)).collect();
    let shape = if dims.is_empty() { "no axes: the base job".to_string() } else { dims.join(" × ") };
    let werr = |e: std::io::Error| EtdeError::Output { path: "stdout".into(), msg: e.to_string() };
    writeln!(o, "# {} points of `etde {}`: {shape}", points.len(), sweep.command().name()).map_err(werr)?;
    writeln!(o, "# index  id                                coordinates").map_err(werr)?;
    for p in points {
        writeln!(o, "{:7}  {}  {}", p.index, p.id, sweep.describe(&p.coords)).map_err(werr)?;
    }
    writeln!(o, "{} points", points.len()).map_err(werr)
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
    batch::run::prepare_folder(sweep, &dir)?;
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
pub fn merge_cli(args: &MergeArgs, quiet: bool) -> Result<(), EtdeError> {
    // The folder before the output planned inside it (`merge FILE`).
    if !args.dir.is_dir() {
        let allowed = "a batch folder (written by `etde batch -o DIR`)";
        return Err(crate::error::invalid("DIR", args.dir.display(), allowed));
    }
    let out = args.output.clone().unwrap_or_else(|| args.dir.join("merged.h5"));
    let manifest = args.dir.join(batch::run::MANIFEST);
    let outs = crate::cli::plan_outputs(&[manifest.as_path()], &out, &[], &[])?;
    let report = batch::merge(&args.dir, &outs.h5, &outs.h5_dest())?;
    crate::cli::finish_run(outs, quiet, |to| print_report(&report, to))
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
