//! `etde batch`: run a shard's points in parallel, writing their results
//! in atomic part files as they complete; resume from what a folder holds.

use super::point;
use super::shard::Shard;
use super::store::{self, PointResult, Status};
use super::sweep::{point_error, BatchCommand, Point, Sweep};
use crate::error::EtdeError;
use crate::progress::Progress;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicI32, AtomicUsize, Ordering};
use std::sync::{mpsc, Arc};
use std::time::{Duration, Instant};

/// Exit code of a batch run in which some points failed.
pub(crate) const EXIT_SOME_FAILED: i32 = 3;
/// Exit code of a batch run stopped by SIGTERM, SIGUSR1, SIGINT or SIGHUP
/// before its points were done (`EX_TEMPFAIL`: rerun, or requeue, resumes).
pub(crate) const EXIT_STOPPED: i32 = 75;

/// The manifest: the sweep as run, self-contained.
pub(crate) const MANIFEST: &str = "sweep.toml";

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
    pub(crate) fn exit_code(&self) -> i32 {
        match self {
            BatchOutcome::Complete { failed: 0, .. } => 0,
            BatchOutcome::Complete { .. } => EXIT_SOME_FAILED,
            BatchOutcome::Stopped { .. } => EXIT_STOPPED,
        }
    }
}

/// The signals that stop a batch cleanly (SIGINT, SIGTERM, SIGHUP,
/// SIGUSR1): installed once, at the start of `etde batch`, so a signal at
/// any moment (reading the sweep, validating its points, reading the
/// folder, running) ends the run with `EXIT_STOPPED`.
#[derive(Debug, Clone, Default)]
pub struct Stop(Arc<AtomicI32>);

impl Stop {
    /// A stop flag no signal sets (library use, tests).
    pub fn never() -> Self {
        Self::default()
    }

    /// Catch SIGINT, SIGTERM, SIGHUP and SIGUSR1 from now on: the first one
    /// sets the flag (the process no longer dies of them).
    pub fn install() -> Self {
        use signal_hook::consts::{SIGHUP, SIGINT, SIGTERM, SIGUSR1};
        let stop = Self::default();
        let Ok(mut signals) = signal_hook::iterator::Signals::new([SIGINT, SIGTERM, SIGHUP, SIGUSR1]) else {
            return stop;
        };
        let flag = stop.0.clone();
        let _ = std::thread::Builder::new().name("etde-batch-signals".into()).spawn(move || {
            for sig in signals.forever() {
                let _ = flag.compare_exchange(0, sig, Ordering::SeqCst, Ordering::SeqCst);
            }
        });
        stop
    }

    /// The signal that arrived, if any.
    pub fn signal(&self) -> Option<i32> {
        match self.0.load(Ordering::SeqCst) {
            0 => None,
            s => Some(s),
        }
    }

    /// Set the flag as if `sig` had arrived.
    pub fn raise(&self, sig: i32) {
        let _ = self.0.compare_exchange(0, sig, Ordering::SeqCst, Ordering::SeqCst);
    }
}

/// How a validation ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum Checked {
    /// Every point is valid; this many.
    Points(usize),
    /// A signal arrived first.
    Stopped(i32),
}

/// Points validated (or resolved) per step: memory is this many jobs at a
/// time, and a signal is seen within one step.
const CHUNK: usize = 2048;

/// Validate every point without keeping them (each resolved job is
/// checked and dropped: memory does not grow with the sweep); the first
/// bad one (lowest index) is an error naming its coordinates and the key.
/// `progress(k, n)` is called after each step (`k` of `n` points checked).
pub fn validate_points(
    sweep: &Sweep,
    threads: usize,
    stop: &Stop,
    progress: &dyn Fn(usize, usize),
) -> Result<Checked, EtdeError> {
    use rayon::prelude::*;
    let pool = pool(threads)?;
    let cmd = sweep.command();
    let n = sweep.len();
    let mut lo = 0;
    while lo < n {
        if let Some(sig) = stop.signal() {
            return Ok(Checked::Stopped(sig));
        }
        let hi = n.min(lo + CHUNK);
        let bad = pool.install(|| {
            (lo..hi)
                .into_par_iter()
                .map(|i| -> Result<(), EtdeError> {
                    if stop.signal().is_some() {
                        return Ok(());
                    }
                    let p = sweep.point(i)?;
                    point::validate(cmd, &p.text).map_err(|e| point_error(sweep, &p.coords, e))
                })
                .find_first(|r| r.is_err())
        });
        if let Some(sig) = stop.signal() {
            return Ok(Checked::Stopped(sig));
        }
        if let Some(Err(e)) = bad {
            return Err(e);
        }
        lo = hi;
        progress(lo, n);
    }
    Ok(Checked::Points(n))
}

fn pool(threads: usize) -> Result<rayon::ThreadPool, EtdeError> {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .thread_name(|i| format!("etde-batch-{i}"))
        .build()
        .map_err(|e| EtdeError::Numerics(format!("cannot start {threads} threads: {e}")))
}

/// Create (or check) the batch folder and store the manifest.
pub fn prepare_folder(sweep: &Sweep, dir: &Path, progress: &Progress) -> Result<(), EtdeError> {
    if dir.exists() && !dir.is_dir() {
        return Err(crate::error::invalid(
            "-o",
            dir.display(),
            "a folder for the batch results (this is a file)",
        ));
    }
    std::fs::create_dir_all(dir)
        .map_err(|e| EtdeError::Output { path: dir.display().to_string(), msg: e.to_string() })?;
    let text = sweep.self_contained_text()?;
    let path = dir.join(MANIFEST);
    match std::fs::read_to_string(&path) {
        Ok(old) if old == text => {}
        Ok(_) => {
            progress.note(&format!(
                "batch: {} held another sweep; its {MANIFEST} is replaced (stored results of points that are \
                 still in the sweep are kept and skipped)",
                dir.display()
            ));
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

fn panic_text(panic: &(dyn std::any::Any + Send)) -> String {
    panic
        .downcast_ref::<String>()
        .cloned()
        .or_else(|| panic.downcast_ref::<&str>().map(|s| s.to_string()))
        .unwrap_or_else(|| "unknown".into())
}

/// Run one point in this process, catching a panic as a failure.
pub(crate) fn run_point(cmd: BatchCommand, p: &Point) -> PointResult {
    let t0 = Instant::now();
    let res = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| point::run(cmd, &p.text)));
    let (status, error, items) = match res {
        Ok(Ok(items)) => (Status::Done, String::new(), items),
        Ok(Err(e)) => (Status::Failed, e.to_string(), Vec::new()),
        Err(panic) => {
            (Status::Failed, format!("internal error (panic): {}", panic_text(&*panic)), Vec::new())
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

/// The hidden `etde batch-point` child of a sweep with
/// `[batch] point_timeout`: read the resolved job on stdin, run it as
/// [`run_point`] does, write the one-point part file `out`. The child ends
/// itself when its parent is gone.
pub(crate) fn point_child(command: &str, id: &str, out: &Path) -> Result<(), EtdeError> {
    use std::io::Read;
    let parent = std::os::unix::process::parent_id();
    let _ = std::thread::Builder::new().name("etde-point-parent".into()).spawn(move || loop {
        std::thread::sleep(Duration::from_millis(200));
        if std::os::unix::process::parent_id() != parent {
            std::process::exit(EXIT_STOPPED);
        }
    });
    let cmd = BatchCommand::parse(command)?;
    let mut text = String::new();
    std::io::stdin()
        .take(crate::config::MAX_JOB_BYTES + 1)
        .read_to_string(&mut text)
        .map_err(|e| EtdeError::ReadJob { path: "stdin".into(), source: e })?;
    let p = Point { index: 0, coords: Vec::new(), text, id: id.to_string() };
    store::write_part_transient(out, &[run_point(cmd, &p)])
}

fn failed(p: &Point, wall_s: f64, error: String) -> PointResult {
    PointResult {
        id: p.id.clone(),
        status: Status::Failed,
        error,
        wall_s,
        job: p.text.clone(),
        items: Vec::new(),
    }
}

/// Run one point in a child process (`etde batch-point`), killed when it
/// runs past `timeout_s` (recorded as failed: "timed out after … s") or
/// when the batch stops (`None`: abandoned, it reruns on resume).
fn run_point_child(
    cmd: BatchCommand,
    p: &Point,
    dir: &Path,
    timeout_s: f64,
    stop: &Stop,
) -> Option<PointResult> {
    static SEQ: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
    let t0 = Instant::now();
    let seq = SEQ.fetch_add(1, Ordering::Relaxed);
    let out = dir.join(format!(".point-{}-{seq}.h5{}", p.id, store::tmp_suffix()));
    let mut child = match spawn_point(cmd, p, &out) {
        Ok(c) => c,
        Err(why) => return Some(failed(p, 0.0, why)),
    };
    let tail = stderr_tail(&mut child);
    let status = match wait_point(&mut child, t0, Duration::from_secs_f64(timeout_s), stop) {
        Waited::Exited(st) => st,
        Waited::Stopped => {
            let _ = std::fs::remove_file(&out);
            return None;
        }
        Waited::TimedOut => {
            let _ = std::fs::remove_file(&out);
            return Some(failed(
                p,
                t0.elapsed().as_secs_f64(),
                format!("timed out after {timeout_s} s (batch.point_timeout); the point was stopped"),
            ));
        }
    };
    let tail = tail.and_then(|t| t.join().ok()).unwrap_or_default();
    let wall = t0.elapsed().as_secs_f64();
    let read = store::read_part(&out, true);
    let _ = std::fs::remove_file(&out);
    if read.is_err() && ended_by_signal(&status) {
        // A child ended by SIGINT/SIGTERM/SIGHUP (its own handler exits
        // 128 + signal): give this process's signal thread a moment to see
        // the same signal, so the point counts as abandoned, not failed.
        std::thread::sleep(Duration::from_millis(200));
    }
    match (status, read) {
        (_, Ok(mut v)) if v.len() == 1 && v[0].id == p.id => v.pop(),
        // Ended by the same signal that stops the batch (Ctrl-C reaches the
        // whole process group): abandoned, not failed.
        _ if stop.signal().is_some() => None,
        (Ok(st), _) => {
            let tail = if tail.is_empty() { String::new() } else { format!(": {tail}") };
            Some(failed(p, wall, format!("the point's process {} without a result{tail}", how_it_ended(st))))
        }
        (Err(e), _) => Some(failed(p, wall, format!("cannot wait for the point's process: {e}"))),
    }
}

/// Start `etde batch-point` for `p`, writing `out`, its job on stdin.
fn spawn_point(cmd: BatchCommand, p: &Point, out: &Path) -> Result<std::process::Child, String> {
    use std::io::Write;
    use std::process::{Command, Stdio};
    let exe =
        std::env::current_exe().map_err(|e| format!("cannot find the etde binary to run the point: {e}"))?;
    let mut child = Command::new(exe)
        .args(["-q", "batch-point", "--command", cmd.name(), "--id", &p.id, "--out"])
        .arg(out)
        .env("RAYON_NUM_THREADS", "1")
        .stdin(Stdio::piped())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .map_err(|e| format!("cannot start the point's process: {e}"))?;
    if let Some(mut stdin) = child.stdin.take() {
        let _ = stdin.write_all(p.text.as_bytes());
    }
    Ok(child)
}

/// The last few kilobytes of the child's stderr, read on a thread (for an
/// abnormal end).
fn stderr_tail(child: &mut std::process::Child) -> Option<std::thread::JoinHandle<String>> {
    use std::io::Read;
    child.stderr.take().map(|mut e| {
        std::thread::spawn(move || {
            let mut all = Vec::new();
            let _ = e.read_to_end(&mut all);
            let from = all.len().saturating_sub(2000);
            String::from_utf8_lossy(&all[from..]).trim().to_string()
        })
    })
}

/// How waiting for a point's process ended.
enum Waited {
    /// It exited (or waiting failed, in words).
    Exited(Result<std::process::ExitStatus, String>),
    /// The batch was told to stop; the child was killed.
    Stopped,
    /// It ran past the limit; the child was killed.
    TimedOut,
}

/// Wait for the child, polling (1 ms, doubling to 5 ms) for a stop signal
/// and the time limit.
fn wait_point(child: &mut std::process::Child, t0: Instant, limit: Duration, stop: &Stop) -> Waited {
    let mut nap = Duration::from_millis(1);
    loop {
        match child.try_wait() {
            Ok(Some(st)) => return Waited::Exited(Ok(st)),
            Ok(None) => {}
            Err(e) => return Waited::Exited(Err(e.to_string())),
        }
        let stopped = stop.signal().is_some();
        if stopped || t0.elapsed() >= limit {
            let _ = child.kill();
            let _ = child.wait();
            return if stopped { Waited::Stopped } else { Waited::TimedOut };
        }
        std::thread::sleep(nap);
        nap = (nap * 2).min(Duration::from_millis(5));
    }
}

/// Whether the child ended by SIGHUP, SIGINT or SIGTERM (directly, or by
/// its handler's exit code 128 + signal).
fn ended_by_signal(status: &Result<std::process::ExitStatus, String>) -> bool {
    use std::os::unix::process::ExitStatusExt;
    matches!(status, Ok(st) if matches!(st.code(), Some(129 | 130 | 143)) || matches!(st.signal(), Some(1 | 2 | 15)))
}

/// "exited with code 3", "was killed by signal 9".
fn how_it_ended(st: std::process::ExitStatus) -> String {
    use std::os::unix::process::ExitStatusExt;
    match (st.code(), st.signal()) {
        (_, Some(sig)) => format!("was killed by signal {sig}"),
        (Some(c), _) => format!("exited with code {c}"),
        _ => "ended".to_string(),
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

/// Whether shards `a` and `b` share a point among the first `n`.
fn overlap(a: Shard, b: Shard, n: usize) -> bool {
    let (big, small) = if a.count() >= b.count() { (a, b) } else { (b, a) };
    // A common point, if any, is among the first `small.count()` of `big`'s.
    (big.index()..n).step_by(big.count()).take(small.count()).any(|k| small.owns(k))
}

const LOCK_PREFIX: &str = ".lock-shard-";

fn lock_name(shard: Shard) -> String {
    format!("{LOCK_PREFIX}{}of{}", shard.index(), shard.count())
}

/// A shard's lock, held while the shard runs: its file is removed when the
/// run ends (while the lock is still held), so a finished folder keeps no
/// lock file; a process killed outright leaves it, empty and unlocked.
pub(crate) struct ShardLock {
    file: std::fs::File,
    path: std::path::PathBuf,
}

impl Drop for ShardLock {
    fn drop(&mut self) {
        // Unlink first, unlock after (when `file` closes): a process that
        // opened the old file finds it unlinked once it holds the lock and
        // opens the path again (see `claim`).
        let _ = std::fs::remove_file(&self.path);
        let _ = &self.file;
    }
}

/// Whether `file` is still the file at `path` (not unlinked by a run that
/// ended while this process waited to open it).
fn still_at(file: &std::fs::File, path: &Path) -> bool {
    use std::os::unix::fs::MetadataExt;
    match (file.metadata(), std::fs::metadata(path)) {
        (Ok(a), Ok(b)) => a.dev() == b.dev() && a.ino() == b.ino(),
        _ => false,
    }
}

/// The error for a shard lock another process holds (or that cannot be taken).
fn lock_refused(e: std::fs::TryLockError, dir: &Path, shard: Shard, lock_path: &Path) -> EtdeError {
    match e {
        std::fs::TryLockError::WouldBlock => EtdeError::Output {
            path: dir.display().to_string(),
            msg: format!(
                "shard {shard} is already running on this folder (another process holds {})",
                lock_path.display()
            ),
        },
        std::fs::TryLockError::Error(e) => {
            EtdeError::Output { path: lock_path.display().to_string(), msg: e.to_string() }
        }
    }
}

/// Take this shard's lock in `dir` (one process per shard and folder), then
/// refuse to run beside a process holding the lock of an overlapping shard
/// (a whole run and `--shard 0/2` at once would compute points twice).
/// Both take their own lock before looking at the others', so of two
/// overlapping runs started together at least one sees the other.
fn claim(dir: &Path, shard: Shard, n: usize) -> Result<ShardLock, EtdeError> {
    let open = |p: &Path| {
        std::fs::OpenOptions::new()
            .create(true)
            .truncate(false)
            .write(true)
            .open(p)
            .map_err(|e| EtdeError::Output { path: p.display().to_string(), msg: e.to_string() })
    };
    let lock_path = dir.join(lock_name(shard));
    let mut lock = open(&lock_path)?;
    let mut tries = 0;
    loop {
        match lock.try_lock() {
            // Locked the file at the path: ours.
            Ok(()) if still_at(&lock, &lock_path) => break,
            // Locked a file a finished run had unlinked: open the path again.
            Ok(()) if tries < 8 => {
                tries += 1;
                lock = open(&lock_path)?;
                continue;
            }
            // Never run holding a lock on a file that is not at the path
            // (another process could lock the path's file beside us).
            Ok(()) => {
                return Err(EtdeError::Output {
                    path: lock_path.display().to_string(),
                    msg: format!(
                        "could not take the lock of shard {shard}: the lock file kept being replaced by \
                         runs ending on this folder; run again"
                    ),
                })
            }
            Err(e) => return Err(lock_refused(e, dir, shard, &lock_path)),
        }
    }
    let lock = ShardLock { file: lock, path: lock_path };
    let Ok(entries) = std::fs::read_dir(dir) else { return Ok(lock) };
    for e in entries.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        let Some(rest) = name.strip_prefix(LOCK_PREFIX) else { continue };
        let Some((i, c)) = rest.split_once("of") else { continue };
        let (Ok(i), Ok(c)) = (i.parse::<usize>(), c.parse::<usize>()) else { continue };
        let Ok(other) = Shard::new(i, c) else { continue };
        if other == shard || !overlap(shard, other, n) {
            continue;
        }
        let Ok(f) = std::fs::File::open(e.path()) else { continue };
        if let Err(std::fs::TryLockError::WouldBlock) = f.try_lock_shared() {
            return Err(crate::error::invalid(
                "--shard",
                shard,
                &format!(
                    "a shard that shares no point with shard {other}, which another process is running on {} \
                     now (it holds {}): run the same shards as that run (e.g. --shard i/{c}), or wait for it",
                    dir.display(),
                    e.path().display()
                ),
            ));
        }
    }
    Ok(lock)
}

/// The shard's points to run (indices), its number of points, how many
/// the folder holds, and how many of those failed earlier.
type Todo = (Vec<usize>, usize, usize, usize);

/// The shard's points that the folder does not hold yet (indices, in
/// order), resolved a chunk at a time; `None` when a signal came first.
fn todo_of(
    sweep: &Sweep,
    shard: Shard,
    held: &std::collections::HashMap<String, PointResult>,
    retry_failed: bool,
    threads: usize,
    stop: &Stop,
) -> Result<Option<Todo>, EtdeError> {
    use rayon::prelude::*;
    let pool = pool(threads)?;
    let n = sweep.len();
    let owned: usize = if shard.index() < n { (n - shard.index()).div_ceil(shard.count()) } else { 0 };
    let (mut todo, mut skipped, mut failed_before) = (Vec::new(), 0usize, 0usize);
    let mut lo = 0;
    while lo < owned {
        if stop.signal().is_some() {
            return Ok(None);
        }
        let hi = owned.min(lo + CHUNK);
        let states: Vec<(usize, Option<Status>)> = pool.install(|| {
            (lo..hi)
                .into_par_iter()
                .map(|k| {
                    let i = shard.index() + k * shard.count();
                    let st = sweep.point(i).ok().and_then(|p| held.get(&p.id).map(|r| r.status));
                    (i, st)
                })
                .collect()
        });
        for (i, st) in states {
            match st {
                Some(Status::Done) => skipped += 1,
                Some(Status::Failed) if !retry_failed => {
                    skipped += 1;
                    failed_before += 1;
                }
                _ => todo.push(i),
            }
        }
        lo = hi;
    }
    Ok(Some((todo, owned, skipped, failed_before)))
}

/// Run the shard's points of `sweep` into `dir` (already prepared);
/// `stop` is the flag of [`Stop::install`].
pub fn run_batch(
    sweep: &Sweep,
    dir: &Path,
    params: &BatchParams,
    stop: &Stop,
    progress: &Progress,
) -> Result<BatchOutcome, EtdeError> {
    let shard = params.shard;
    let stopped = |signal: i32, written: usize| {
        progress.note(&format!(
            "batch: stopped by signal {signal}: {written} points written this run (rerun the same command to resume)"
        ));
        Ok(BatchOutcome::Stopped { signal, written })
    };
    let _lock = claim(dir, shard, sweep.len())?;
    let Some((held, unreadable)) = store::read_folder(dir, false, &|| stop.signal().is_some())? else {
        return stopped(stop.signal().unwrap_or(0), 0);
    };
    for (p, why) in &unreadable {
        progress.note(&format!("batch: ignoring unreadable result file {}: {why}", p.display()));
    }
    let Some((todo, total, skipped, failed_before)) =
        todo_of(sweep, shard, &held, params.retry_failed, params.threads, stop)?
    else {
        return stopped(stop.signal().unwrap_or(0), 0);
    };
    drop(held);
    if !params.quiet {
        progress.note(&start_line(shard, total, todo.len(), params.threads, skipped, failed_before, dir));
    }
    if todo.is_empty() {
        return Ok(BatchOutcome::Complete { ran: 0, failed: failed_before, skipped });
    }
    let n_todo = todo.len();
    let (tx, rx) = mpsc::channel::<Msg>();
    // Points in flight in child processes (killed before this returns).
    let live = Arc::new(AtomicUsize::new(0));
    spawn_driver(sweep, todo, dir, pool(params.threads)?, tx, stop, &live)?;
    // A bar where the sink shows one; status lines every
    // `--progress-every` elsewhere.
    progress.bar("failed 0", "points", 0, n_todo);
    let mut c = Collector {
        dir,
        shard,
        ppf: sweep.points_per_file(),
        n_todo,
        pending: Vec::new(),
        done: 0,
        failed: 0,
        written: 0,
        seq: 0,
    };
    let t0 = Instant::now();
    let mut last_line = Instant::now();
    let outcome = loop {
        if let Some(sig) = stop.signal() {
            return c.stop(sig, &rx, &live, progress);
        }
        match rx.recv_timeout(Duration::from_millis(100)) {
            Ok(Msg::Done(r)) => c.take(*r, params.quiet, progress)?,
            Ok(Msg::Finished) | Err(mpsc::RecvTimeoutError::Disconnected) => {
                if stop.signal().is_some() {
                    continue;
                }
                c.flush()?;
                break BatchOutcome::Complete { ran: c.done, failed: c.failed + failed_before, skipped };
            }
            Err(mpsc::RecvTimeoutError::Timeout) => {}
        }
        if !params.quiet && last_line.elapsed() >= params.progress_every {
            last_line = Instant::now();
            progress.status(&c.status_line(t0.elapsed().as_secs_f64()));
        }
    };
    if !params.quiet {
        progress.note(&format!(
            "batch: shard {shard}: {} points run in {} ({} failed), {} written to {}",
            c.done,
            fmt_secs(t0.elapsed().as_secs_f64()),
            c.failed,
            c.written,
            dir.display()
        ));
    }
    Ok(outcome)
}

/// "batch: shard 0/1: 45 points, 45 to run on 2 threads, …".
fn start_line(
    shard: Shard,
    total: usize,
    todo: usize,
    threads: usize,
    skipped: usize,
    failed_before: usize,
    dir: &Path,
) -> String {
    let mut line = format!("batch: shard {shard}: {total} points, {todo} to run on {threads} threads");
    if skipped > 0 {
        line.push_str(&format!(", {skipped} already in {}", dir.display()));
    }
    if failed_before > 0 {
        line.push_str(&format!(" ({failed_before} failed earlier: --retry-failed reruns them)"));
    }
    line
}

/// Run the points `todo` on `pool` from a driver thread, each result sent
/// on `tx` (in child processes with `[batch] point_timeout`, counted in
/// `live`); [`Msg::Finished`] at the end.
fn spawn_driver(
    sweep: &Sweep,
    todo: Vec<usize>,
    dir: &Path,
    pool: rayon::ThreadPool,
    tx: mpsc::Sender<Msg>,
    stop: &Stop,
    live: &Arc<AtomicUsize>,
) -> Result<(), EtdeError> {
    let (stop, sweep, live) = (stop.clone(), Arc::new(sweep.clone()), live.clone());
    let dir = dir.to_path_buf();
    std::thread::Builder::new()
        .name("etde-batch-driver".into())
        .spawn(move || {
            use rayon::prelude::*;
            pool.install(|| {
                todo.par_iter().with_max_len(1).for_each(|&i| {
                    if stop.signal().is_none() {
                        if let Some(r) = drive_point(&sweep, i, &dir, &stop, &live) {
                            let _ = tx.send(Msg::Done(Box::new(r)));
                        }
                    }
                })
            });
            let _ = tx.send(Msg::Finished);
        })
        .map(drop)
        .map_err(|e| EtdeError::Numerics(format!("cannot start the batch driver: {e}")))
}

/// Point `i`'s result (`None`: abandoned when the batch stopped).
fn drive_point(sweep: &Sweep, i: usize, dir: &Path, stop: &Stop, live: &AtomicUsize) -> Option<PointResult> {
    let cmd = sweep.command();
    let p = match sweep.point(i) {
        Ok(p) => p,
        Err(e) => {
            let p = Point { index: i, coords: Vec::new(), text: String::new(), id: String::new() };
            return Some(failed(&p, 0.0, e.to_string()));
        }
    };
    match sweep.point_timeout_s() {
        None => Some(run_point(cmd, &p)),
        Some(t) => {
            live.fetch_add(1, Ordering::SeqCst);
            let r = run_point_child(cmd, &p, dir, t, stop);
            live.fetch_sub(1, Ordering::SeqCst);
            r
        }
    }
}

/// The results as they arrive: counted, and written `ppf` per part file.
struct Collector<'a> {
    dir: &'a Path,
    shard: Shard,
    ppf: usize,
    n_todo: usize,
    pending: Vec<PointResult>,
    done: usize,
    failed: usize,
    written: usize,
    seq: usize,
}

impl Collector<'_> {
    /// Write the pending results to the next part file.
    fn flush(&mut self) -> Result<(), EtdeError> {
        if self.pending.is_empty() {
            return Ok(());
        }
        let path: PathBuf = self.dir.join(part_name(self.shard, self.seq));
        self.seq += 1;
        store::write_part(&path, &self.pending)?;
        self.written += self.pending.len();
        self.pending.clear();
        Ok(())
    }

    /// One result: counted, noted if it failed, written when a file is full.
    fn take(&mut self, r: PointResult, quiet: bool, progress: &Progress) -> Result<(), EtdeError> {
        self.done += 1;
        if r.status == Status::Failed {
            self.failed += 1;
            if !quiet {
                progress.note(&format!("batch: point {} failed: {}", r.id, r.error));
            }
        }
        self.pending.push(r);
        if self.pending.len() >= self.ppf {
            self.flush()?;
        }
        progress.bar(&format!("failed {}", self.failed), "points", self.done, self.n_todo);
        Ok(())
    }

    /// Stopped by `sig`: take what arrived, write it, then let the
    /// children end (at most 5 s).
    fn stop(
        &mut self,
        sig: i32,
        rx: &mpsc::Receiver<Msg>,
        live: &AtomicUsize,
        progress: &Progress,
    ) -> Result<BatchOutcome, EtdeError> {
        while let Ok(Msg::Done(r)) = rx.try_recv() {
            self.done += 1;
            self.pending.push(*r);
        }
        self.flush()?;
        let t = Instant::now();
        while live.load(Ordering::SeqCst) > 0 && t.elapsed() < Duration::from_secs(5) {
            std::thread::sleep(Duration::from_millis(5));
        }
        progress.note(&format!(
            "batch: stopped by signal {sig}: {} points written this run, {} not run or in flight (rerun the same command to resume)",
            self.written,
            self.n_todo - self.done
        ));
        Ok(BatchOutcome::Stopped { signal: sig, written: self.written })
    }

    /// "batch: 10/45 done, failed 0, elapsed 3s, ETA 10s".
    fn status_line(&self, elapsed_s: f64) -> String {
        let eta = if self.done > 0 {
            fmt_secs(elapsed_s / self.done as f64 * (self.n_todo - self.done) as f64)
        } else {
            "?".into()
        };
        format!(
            "batch: {}/{} done, failed {}, elapsed {}, ETA {eta}",
            self.done,
            self.n_todo,
            self.failed,
            fmt_secs(elapsed_s)
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_overlap_when_they_share_a_point() {
        let s = |i, n| Shard::new(i, n).unwrap();
        assert!(overlap(Shard::ALL, s(1, 4), 100));
        assert!(!overlap(s(0, 2), s(1, 4), 100));
        assert!(overlap(s(0, 2), s(2, 4), 100));
        assert!(overlap(s(1, 3), s(1, 2), 100), "point 1");
        assert!(overlap(s(2, 3), s(1, 2), 100), "point 5");
        assert!(!overlap(s(2, 3), s(1, 2), 5), "point 5 is not in a 5-point sweep");
        assert!(!overlap(s(3, 4), s(0, 1), 3), "shard 3/4 of 3 points is empty");
    }
}
