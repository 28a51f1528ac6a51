//! `etde.sweep`: a local batch over a sweep and the merge of its folder,
//! through the batch layer the CLI's `etde batch` and `etde merge` use.

use crate::errors::to_py;
use crate::run::{off_the_gil, progress_of};
use etde::batch::{self, BatchOutcome, BatchParams, Shard, Sweep};
use etde::output::OutputSet;
use etde::progress::Progress;
use etde::EtdeError;
use pyo3::prelude::*;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

fn run_sweep(
    text: &str,
    origin: &Path,
    dir: &Path,
    threads: usize,
    stop_flag: &AtomicBool,
    progress: &Progress,
) -> Result<(PathBuf, usize), EtdeError> {
    let sweep = Sweep::parse(text, Some(origin))?;
    let stop = batch::Stop::never();
    let finished = AtomicBool::new(false);
    std::thread::scope(|s| {
        // The caller's stop flag (Ctrl-C) reaches the batch as SIGINT would.
        s.spawn(|| {
            while !finished.load(Ordering::Relaxed) {
                if stop_flag.load(Ordering::Relaxed) {
                    stop.raise(SIGINT);
                    break;
                }
                std::thread::sleep(std::time::Duration::from_millis(20));
            }
        });
        let r = batch_and_merge(&sweep, dir, threads, &stop, progress);
        finished.store(true, Ordering::Relaxed);
        r
    })
}

/// SIGINT's number (what a stopped batch reports).
const SIGINT: i32 = 2;

fn batch_and_merge(
    sweep: &Sweep,
    dir: &Path,
    threads: usize,
    stop: &batch::Stop,
    progress: &Progress,
) -> Result<(PathBuf, usize), EtdeError> {
    if let batch::Checked::Stopped(_) = batch::validate_points(sweep, threads, stop, &|_, _| {})? {
        return Err(EtdeError::Interrupted);
    }
    batch::run::prepare_folder(sweep, dir, progress)?;
    let params = BatchParams { threads, shard: Shard::ALL, ..BatchParams::default() };
    let failed = match batch::run_batch(sweep, dir, &params, stop, progress)? {
        BatchOutcome::Complete { failed, .. } => failed,
        _ => return Err(EtdeError::Interrupted),
    };
    let mut set = OutputSet::new(&[]);
    let tmp = set.plan(&dir.join("merged.h5"), "out_dir/merged.h5")?;
    let dest = set.dest(0).to_path_buf();
    batch::merge(dir, &tmp, &dest)?;
    set.commit()?;
    Ok((dest, failed))
}

/// Run the sweep (its TOML `text`; `origin`: the folder its `base` is
/// relative to) into the batch folder `dir` and merge it into
/// `dir/merged.h5`; returns that path and the number of failed points.
#[pyfunction]
#[pyo3(signature = (text, origin, dir, threads=None, progress=None))]
pub(crate) fn sweep(
    py: Python<'_>,
    text: String,
    origin: PathBuf,
    dir: PathBuf,
    threads: Option<Bound<'_, PyAny>>,
    progress: Option<Py<PyAny>>,
) -> PyResult<(PathBuf, usize)> {
    let threads = match threads {
        Some(t) => crate::run::threads_arg(py, &t)?,
        None => 1,
    };
    let stop = Arc::new(AtomicBool::new(false));
    let cb = progress_of(progress, &stop);
    let (p, s) = (cb.progress.clone(), Arc::clone(&stop));
    let r = off_the_gil(py, &stop, move || run_sweep(&text, &origin, &dir, threads, &s, &p))?;
    if let Some(e) = cb.failed.lock().unwrap_or_else(|p| p.into_inner()).take() {
        return Err(e);
    }
    r.map_err(|e| to_py(py, e))
}
