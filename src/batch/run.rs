//! `etde batch`: run a shard's points in parallel, writing their results
//! in atomic part files as they complete; resume from what a folder holds.

use super::point;
use super::shard::Shard;
use super::store::{self, PointResult, Status};
use super::sweep::{point_error, Point, Sweep};
use crate::error::EtdeError;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{mpsc, Arc};
use std::time::{Duration, Instant};

/// Exit code of a batch run in which some points failed.
pub const EXIT_SOME_FAILED: i32 = 3;
/// Exit code of a batch run stopped by SIGTERM, SIGUSR1, SIGINT or SIGHUP
/// before its points were done (`EX_TEMPFAIL`: rerun, or requeue, resumes).
pub const EXIT_STOPPED: i32 = 75;

/// The manifest: the sweep as run, self-contained.
pub const MANIFEST: &str = "sweep.toml";

/// Options of a batch run.
#[derive(Debug, Clone)]
pub struct BatchParams {
    /// Worker threads.
    pub threads: usize,
    /// Which points to run.
    pub shard: Shard,
    /// Rerun points recorded as failed.
    pub retry_failed: bool,
    /// No progress output.
    pub quiet: bool,
    /// Seconds between progress lines when stderr is not a terminal.
    pub progress_every: Duration,
}

impl Default for BatchParams {
    fn default() -> Self {
        Self {
            threads: 1,
            shard: Shard::ALL,
            retry_failed: false,
            quiet: true,
            progress_every: Duration::from_secs(10),
        }
    }
}

/// How a batch run ended.
#[derive(Debug, Clone, PartialEq, Eq)]
#[non_exhaustive]
pub enum BatchOutcome {
    /// Every point of the shard has a result (`failed` of them failed).
    Complete {
        /// Points run now.
        ran: usize,
        /// Points (run now or before) recorded as failed.
        failed: usize,
        /// Points skipped because the folder had them.
        skipped: usize,
    },
    /// Stopped by a signal; completed points are written, in-flight ones
    /// are lost and run again on resume.
    Stopped {
        /// The signal number.
        signal: i32,
        /// Points written before stopping.
        written: usize,
    },
}

impl BatchOutcome {
    /// The process exit code: 0, [`EXIT_SOME_FAILED`] or [`EXIT_STOPPED`].
    pub fn exit_code(&self) -> i32 {
        match self {
            BatchOutcome::Complete { failed: 0, .. } => 0,
            BatchOutcome::Complete { .. } => EXIT_SOME_FAILED,
            BatchOutcome::Stopped { .. } => EXIT_STOPPED,
        }
    }
}

/// Expand and validate every point; the first bad one (lowest index) is
/// an error naming its coordinates and the key.
pub fn validated_points(sweep: &Sweep, threads: usize) -> Result<Vec<Point>, EtdeError> {
    use rayon::prelude::*;
    let pool = pool(threads)?;
    let cmd = sweep.command();
    pool.install(|| {
        (0..sweep.len())
            .into_par_iter()
            .map(|i| {
                let p = sweep.point(i)?;
                point::validate(cmd, &p.text).map_err(|e| point_error(sweep, &p.coords, e))?;
                Ok(p)
            })
            .collect()
    })
}

fn pool(threads: usize) -> Result<rayon::ThreadPool, EtdeError> {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .thread_name(|i| format!("etde-batch-{i}"))
        .build()
        .map_err(|e| EtdeError::Numerics(format!("cannot start {threads} threads: {e}")))
}

/// Create (or check) the batch folder and store the manifest.
pub fn prepare_folder(sweep: &Sweep, dir: &Path) -> Result<(), EtdeError> {
    if dir.exists() && !dir.is_dir() {
        return Err(crate::error::invalid(
            "-o",
            dir.display(),
            "a folder for the batch results (this is a file)",
        ));
    }
    std::fs::create_dir_all(dir)
        .map_err(|e| EtdeError::Output { path: dir.display().to_string(), msg: e.to_string() })?;
    let text = sweep.self_contained_text();
    let path = dir.join(MANIFEST);
    match std::fs::read_to_string(&path) {
        Ok(old) if old == text => {}
        Ok(_) => {
            eprintln!(
                "batch: {} held another sweep; its {MANIFEST} is replaced (stored results of points that are \
                 still in the sweep are kept and skipped)",
                dir.display()
            );
            store::write_atomic(&path, &text)?;
        }
        Err(_) => store::write_atomic(&path, &text)?,
    }
    store::remove_stale_temps(dir);
    Ok(())
}

enum Msg {
    Done(Box<PointResult>),
    Finished,
    Stop(i32),
}

/// A unique part-file name for this process.
fn part_name(shard: Shard, seq: usize) -> String {
    let ms = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.as_millis());
    format!(
        "part-s{:05}of{:05}-{ms}-{}-{}-{seq:05}.h5",
        shard.index(),
        shard.count(),
        store::host(),
        std::process::id()
    )
}

/// Run one point, catching a panic as a failure.
pub fn run_point(sweep: &Sweep, p: &Point) -> PointResult {
    let t0 = Instant::now();
    let cmd = sweep.command();
    let res = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| point::run(cmd, &p.text)));
    let (status, error, items) = match res {
        Ok(Ok(items)) => (Status::Done, String::new(), items),
        Ok(Err(e)) => (Status::Failed, e.to_string(), Vec::new()),
        Err(panic) => {
            let what = panic
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| panic.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_else(|| "unknown".into());
            (Status::Failed, format!("internal error (panic): {what}"), Vec::new())
        }
    };
    PointResult {
        id: p.id.clone(),
        status,
        error,
        wall_s: t0.elapsed().as_secs_f64(),
        job: p.text.clone(),
        items,
    }
}

fn fmt_secs(s: f64) -> String {
    let s = s.max(0.0).round() as u64;
    match s {
        0..=59 => format!("{s}s"),
        60..=3599 => format!("{}m{:02}s", s / 60, s % 60),
        _ => format!("{}h{:02}m", s / 3600, (s % 3600) / 60),
    }
}

/// Run the shard's points of `sweep` into `dir` (already prepared).
pub fn run_batch(
    sweep: &Sweep,
    points: Vec<Point>,
    dir: &Path,
    params: &BatchParams,
) -> Result<BatchOutcome, EtdeError> {
    use std::io::IsTerminal;
    let shard = params.shard;
    // One process per shard and folder at a time.
    let lock_path = dir.join(format!(".lock-shard-{}of{}", shard.index(), shard.count()));
    let lock = std::fs::OpenOptions::new()
        .create(true)
        .truncate(false)
        .write(true)
        .open(&lock_path)
        .map_err(|e| EtdeError::Output { path: lock_path.display().to_string(), msg: e.to_string() })?;
    match lock.try_lock() {
        Ok(()) => {}
        Err(std::fs::TryLockError::WouldBlock) => {
            return Err(EtdeError::Output {
                path: dir.display().to_string(),
                msg: format!(
                    "shard {shard} is already running on this folder (another process holds {})",
                    lock_path.display()
                ),
            })
        }
        Err(std::fs::TryLockError::Error(e)) => {
            return Err(EtdeError::Output { path: lock_path.display().to_string(), msg: e.to_string() })
        }
    }
    let (held, unreadable) = store::read_folder(dir, false);
    for (p, why) in &unreadable {
        eprintln!("batch: ignoring unreadable result file {}: {why}", p.display());
    }
    let mine: Vec<Point> = points.into_iter().filter(|p| shard.owns(p.index)).collect();
    let total = mine.len();
    let mut skipped = 0;
    let mut failed_before = 0;
    let mut todo = Vec::new();
    for p in mine {
        match held.get(&p.id).map(|r| r.status) {
            Some(Status::Done) => skipped += 1,
            Some(Status::Failed) if !params.retry_failed => {
                skipped += 1;
                failed_before += 1;
            }
            _ => todo.push(p),
        }
    }
    if !params.quiet {
        let mut line = format!(
            "batch: shard {shard}: {total} points, {} to run on {} threads",
            todo.len(),
            params.threads
        );
        if skipped > 0 {
            line.push_str(&format!(", {skipped} already in {}", dir.display()));
        }
        if failed_before > 0 {
            line.push_str(&format!(" ({failed_before} failed earlier: --retry-failed reruns them)"));
        }
        eprintln!("{line}");
    }
    if todo.is_empty() {
        return Ok(BatchOutcome::Complete { ran: 0, failed: failed_before, skipped });
    }
    let n_todo = todo.len();
    let (tx, rx) = mpsc::channel::<Msg>();
    let stop = Arc::new(AtomicBool::new(false));
    install_stop(tx.clone(), stop.clone());
    let pool = pool(params.threads)?;
    let sweep_w = Arc::new(sweep.clone());
    let todo = Arc::new(todo);
    {
        let (tx, stop, sweep, todo) = (tx.clone(), stop.clone(), sweep_w.clone(), todo.clone());
        std::thread::Builder::new()
            .name("etde-batch-driver".into())
            .spawn(move || {
                use rayon::prelude::*;
                pool.install(|| {
                    todo.par_iter().with_max_len(1).for_each(|p| {
                        if stop.load(Ordering::Relaxed) {
                            return;
                        }
                        let r = run_point(&sweep, p);
                        let _ = tx.send(Msg::Done(Box::new(r)));
                    })
                });
                let _ = tx.send(Msg::Finished);
            })
            .map_err(|e| EtdeError::Numerics(format!("cannot start the batch driver: {e}")))?;
    }
    drop(tx);
    let bar = if !params.quiet && std::io::stderr().is_terminal() {
        let b = indicatif::ProgressBar::new(n_todo as u64);
        b.set_style(
            indicatif::ProgressStyle::with_template(
                "{bar:40} {pos}/{len} points, {msg} [{elapsed} / ETA {eta}]",
            )
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
        Some(b)
    } else {
        None
    };
    let t0 = Instant::now();
    let mut last_line = Instant::now();
    let mut pending: Vec<PointResult> = Vec::new();
    let (mut done, mut failed, mut written, mut seq) = (0usize, 0usize, 0usize, 0usize);
    let ppf = sweep.points_per_file();
    let mut flush = |pending: &mut Vec<PointResult>, written: &mut usize| -> Result<(), EtdeError> {
        if pending.is_empty() {
            return Ok(());
        }
        let path: PathBuf = dir.join(part_name(shard, seq));
        seq += 1;
        store::write_part(&path, pending)?;
        *written += pending.len();
        pending.clear();
        Ok(())
    };
    let outcome = loop {
        let msg = rx.recv_timeout(Duration::from_millis(250));
        match msg {
            Ok(Msg::Done(r)) => {
                done += 1;
                if r.status == Status::Failed {
                    failed += 1;
                    if !params.quiet {
                        let line = format!("batch: point {} failed: {}", r.id, r.error);
                        match &bar {
                            Some(b) => b.println(line),
                            None => eprintln!("{line}"),
                        }
                    }
                }
                pending.push(*r);
                if pending.len() >= ppf {
                    flush(&mut pending, &mut written)?;
                }
                if let Some(b) = &bar {
                    b.set_position(done as u64);
                    b.set_message(format!("failed {failed}"));
                }
            }
            Ok(Msg::Finished) | Err(mpsc::RecvTimeoutError::Disconnected) => {
                flush(&mut pending, &mut written)?;
                break BatchOutcome::Complete { ran: done, failed: failed + failed_before, skipped };
            }
            Ok(Msg::Stop(sig)) => {
                flush(&mut pending, &mut written)?;
                if let Some(b) = &bar {
                    b.abandon();
                }
                eprintln!(
                    "batch: stopped by signal {sig}: {written} points written this run, {} not run or in flight (rerun the same command to resume)",
                    n_todo - done
                );
                return Ok(BatchOutcome::Stopped { signal: sig, written });
            }
            Err(mpsc::RecvTimeoutError::Timeout) => {}
        }
        if bar.is_none() && !params.quiet && last_line.elapsed() >= params.progress_every {
            last_line = Instant::now();
            let el = t0.elapsed().as_secs_f64();
            let eta = if done > 0 { fmt_secs(el / done as f64 * (n_todo - done) as f64) } else { "?".into() };
            eprintln!("batch: {done}/{n_todo} done, failed {failed}, elapsed {}, ETA {eta}", fmt_secs(el));
        }
    };
    if let Some(b) = &bar {
        b.finish_and_clear();
    }
    if !params.quiet {
        eprintln!(
            "batch: shard {shard}: {done} points run in {} ({} failed), {written} written to {}",
            fmt_secs(t0.elapsed().as_secs_f64()),
            failed,
            dir.display()
        );
    }
    Ok(outcome)
}

/// SIGINT, SIGTERM, SIGHUP, SIGUSR1: stop starting points, write what is
/// complete, exit [`EXIT_STOPPED`].
fn install_stop(tx: mpsc::Sender<Msg>, stop: Arc<AtomicBool>) {
    use signal_hook::consts::{SIGHUP, SIGINT, SIGTERM, SIGUSR1};
    let Ok(mut signals) = signal_hook::iterator::Signals::new([SIGINT, SIGTERM, SIGHUP, SIGUSR1]) else {
        return;
    };
    let _ = std::thread::Builder::new().name("etde-batch-signals".into()).spawn(move || {
        if let Some(sig) = signals.forever().next() {
            stop.store(true, Ordering::Relaxed);
            let _ = tx.send(Msg::Stop(sig));
        }
    });
}
