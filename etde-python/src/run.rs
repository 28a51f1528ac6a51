//! Running a job: validation, the run on a worker thread with the GIL
//! released (Ctrl-C stops it within the 50 ms poll plus the engine's next
//! check), the result written by the command's own writer into the tree an
//! HDF5 reader would see in its file ([`etde::output::Tree`], no file
//! round trip), and the finished run
//! kept for `save`, `figure` and the printed table.

use crate::convert::{node_data, tree_index, tree_to_py};
use crate::errors::{panicked, to_py};
use etde::commands::{self, Context, Finished, Job, Options};
use etde::output::{H5Writer, OutputSet, Tree};
use etde::par::Par;
use etde::progress::{Event, Kind, Progress};
use etde::EtdeError;
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, LazyLock, Mutex};
use std::time::Duration;

/// How often the calling thread looks for signals while a run goes on.
const SIGNAL_POLL: Duration = Duration::from_millis(50);

/// A finished run: its tree, its table, its figures.
#[pyclass(frozen, module = "etde._etde")]
pub(crate) struct Run {
    done: Mutex<Box<dyn Finished>>,
    tree: Tree,
    command: String,
    job_text: String,
    figures: Vec<String>,
    figure_error: Option<String>,
    notes: Vec<String>,
    extras: Vec<&'static str>,
    /// The job file and the files it reads: `save` refuses to overwrite
    /// them, as the CLI's `-o` does.
    inputs: Vec<PathBuf>,
    /// The threads the run had (the root attribute `threads`, as the CLI
    /// records it).
    threads: usize,
}

/// One rayon pool per thread count asked for (built once).
static POOLS: LazyLock<Mutex<HashMap<usize, Arc<rayon::ThreadPool>>>> = LazyLock::new(Default::default);

fn pool(n: usize) -> Result<Arc<rayon::ThreadPool>, EtdeError> {
    let mut pools = POOLS.lock().unwrap_or_else(|p| p.into_inner());
    if let Some(p) = pools.get(&n) {
        return Ok(Arc::clone(p));
    }
    let p = rayon::ThreadPoolBuilder::new()
        .num_threads(n)
        .thread_name(|i| format!("etde-py-{i}"))
        .build()
        .map_err(|e| EtdeError::Numerics(format!("cannot start {n} threads: {e}")))?;
    let p = Arc::new(p);
    pools.insert(n, Arc::clone(&p));
    Ok(p)
}

/// Run `work` with `threads` (`None`: rayon's global pool; n: a pool of n,
/// with `Par::Seq` for one, so that whatever the work runs on rayon stays
/// on that one thread).
pub(crate) fn with_threads<T: Send>(
    threads: Option<usize>,
    work: impl FnOnce(Par) -> T + Send,
) -> Result<T, EtdeError> {
    match threads {
        None => Ok(work(Par::Rayon)),
        Some(1) => Ok(pool(1)?.install(|| work(Par::Seq))),
        Some(n) => Ok(pool(n)?.install(|| work(Par::Rayon))),
    }
}

/// A Python callable as a progress sink: each event as a dict
/// (`what`, `done`, `total`, `kind`, `unit`). An exception in the callable
/// stops the run and is raised in its place.
pub(crate) struct Callback {
    pub(crate) progress: Progress,
    pub(crate) failed: Arc<Mutex<Option<PyErr>>>,
}

pub(crate) fn progress_of(cb: Option<Py<PyAny>>, stop: &Arc<AtomicBool>) -> Callback {
    let failed: Arc<Mutex<Option<PyErr>>> = Arc::default();
    let Some(cb) = cb else {
        return Callback { progress: Progress::off().with_stop(Arc::clone(stop)), failed };
    };
    let (f, s) = (Arc::clone(&failed), Arc::clone(stop));
    let progress = Progress::new(move |e: &Event<'_>| {
        Python::attach(|py| {
            let r = event_dict(py, e).and_then(|d| cb.call1(py, (d,)));
            if let Err(err) = r {
                let mut slot = f.lock().unwrap_or_else(|p| p.into_inner());
                slot.get_or_insert(err);
                s.store(true, Ordering::Relaxed);
            }
        })
    })
    .with_stop(Arc::clone(stop));
    Callback { progress, failed }
}

fn event_dict<'py>(py: Python<'py>, e: &Event<'_>) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("what", e.what)?;
    d.set_item("done", e.done)?;
    d.set_item("total", e.total)?;
    let (kind, unit) = match e.kind {
        Kind::Step => ("step", None),
        Kind::Item { unit } => ("item", Some(unit)),
        Kind::Bar { unit } => ("bar", Some(unit)),
        Kind::Status => ("status", None),
        Kind::Note => ("note", None),
    };
    d.set_item("kind", kind)?;
    d.set_item("unit", unit)?;
    Ok(d)
}

/// A task for a worker thread.
type Task = Box<dyn FnOnce() + Send>;

/// Idle worker threads, each waiting on its channel. Runs go to a warm
/// worker (its allocator arena already holds the pages a run needs: a
/// fresh thread per call costs about 2 ms of page faults on the default
/// evolve job); at most this many are kept idle.
static IDLE: LazyLock<Mutex<Vec<std::sync::mpsc::Sender<Task>>>> = LazyLock::new(Default::default);
const MAX_IDLE: usize = 8;

fn spawn_worker() -> std::sync::mpsc::Sender<Task> {
    let (tx, rx) = std::sync::mpsc::channel::<Task>();
    let me = tx.clone();
    let _ = std::thread::Builder::new().name("etde-py-run".into()).spawn(move || {
        for task in rx {
            task();
            let mut idle = IDLE.lock().unwrap_or_else(|p| p.into_inner());
            if idle.len() >= MAX_IDLE {
                return;
            }
            idle.push(me.clone());
        }
    });
    tx
}

fn submit(mut task: Task) {
    loop {
        let worker = IDLE.lock().unwrap_or_else(|p| p.into_inner()).pop().unwrap_or_else(spawn_worker);
        match worker.send(task) {
            Ok(()) => return,
            // A worker that has ended: try another.
            Err(std::sync::mpsc::SendError(t)) => task = t,
        }
    }
}

/// Run `work` on a worker thread with the GIL released, looking for
/// signals every [`SIGNAL_POLL`]: on one (Ctrl-C) set `stop`, wait for the
/// run to end (it checks `stop`) and raise the signal's exception. A panic
/// becomes a `RuntimeError`.
pub(crate) fn off_the_gil<T: Send + 'static>(
    py: Python<'_>,
    stop: &AtomicBool,
    work: impl FnOnce() -> T + Send + 'static,
) -> PyResult<T> {
    use std::sync::mpsc::RecvTimeoutError;
    let (tx, rx) = std::sync::mpsc::channel();
    submit(Box::new(move || {
        let _ = tx.send(std::panic::catch_unwind(std::panic::AssertUnwindSafe(work)));
    }));
    let rx = Mutex::new(rx);
    let wait = |timeout: Option<Duration>| {
        let rx = rx.lock().unwrap_or_else(|p| p.into_inner());
        match timeout {
            Some(t) => rx.recv_timeout(t),
            None => rx.recv().map_err(|_| RecvTimeoutError::Disconnected),
        }
    };
    let mut signal: Option<PyErr> = None;
    let outcome = loop {
        let timeout = if signal.is_some() { None } else { Some(SIGNAL_POLL) };
        match py.detach(|| wait(timeout)) {
            Ok(r) => break r,
            Err(RecvTimeoutError::Timeout) => {
                if let Err(e) = py.check_signals() {
                    stop.store(true, Ordering::Relaxed);
                    signal = Some(e);
                }
            }
            Err(RecvTimeoutError::Disconnected) => {
                break Err(
                    Box::new("the worker thread ended without a result") as Box<dyn std::any::Any + Send>
                )
            }
        }
    };
    if let Some(e) = signal {
        return Err(e);
    }
    outcome.map_err(panicked)
}

/// Validate (with the figures planned when they can be), run, write into
/// memory and read back.
fn execute(
    command: &str,
    text: String,
    path: Option<PathBuf>,
    flags: Vec<&'static str>,
    threads: Option<usize>,
    progress: &Progress,
) -> Result<Run, EtdeError> {
    let cmd =
        commands::find(command).ok_or_else(|| EtdeError::Unsupported(format!("no command `{command}`")))?;
    let job = Job::parse(text, path.as_deref())?;
    let opts = Options { plot: true, flags };
    let (prepared, notes, figure_error) = match cmd.prepare_dyn(&job, &opts) {
        Ok((p, n)) => (p, n, None),
        Err(plot_err) => {
            let (p, n) = cmd.prepare_dyn(&job, &Options { plot: false, ..opts })?;
            (p, n, Some(plot_err.to_string()))
        }
    };
    let figures = prepared.plan().figures.clone();
    let extras = prepared.plan().extras.clone();
    // Absolute now: a later os.chdir must not move what save() protects.
    let inputs: Vec<PathBuf> = path
        .iter()
        .cloned()
        .chain(prepared.plan().inputs.iter().cloned())
        .map(|p| std::path::absolute(&p).unwrap_or(p))
        .collect();
    let done = with_threads(threads, |par| prepared.run(Context { par, progress }))??;
    let used = threads.unwrap_or_else(rayon::current_num_threads);
    let w = H5Writer::tree(cmd.spec().name, &job.text)?.with_entries(cmd.spec().datasets);
    w.root_attr("threads", &used.to_string())?;
    done.write(&w)?;
    let tree = w.into_tree()?;
    Ok(Run {
        done: Mutex::new(done),
        tree,
        command: cmd.spec().name.to_string(),
        job_text: job.text,
        figures,
        figure_error,
        notes,
        extras,
        inputs,
        threads: used,
    })
}

fn flag_names(command: &str, flags: &[String]) -> PyResult<Vec<&'static str>> {
    let cmd =
        commands::find(command).ok_or_else(|| PyValueError::new_err(format!("no command `{command}`")))?;
    flags
        .iter()
        .map(|f| {
            cmd.spec().flags.iter().find(|g| g.name == f).map(|g| g.name).ok_or_else(|| {
                let known: Vec<&str> = cmd.spec().flags.iter().map(|g| g.name).collect();
                PyTypeError::new_err(format!("{command}() has no option `{f}` (its options: {known:?})"))
            })
        })
        .collect()
}

/// A `threads=` argument checked against the CLI's `[1, 4096]` before any
/// pool starts: a non-integer is a `TypeError`, any other integer outside
/// the range (however large) an `etde.JobError` naming `threads`.
pub(crate) fn threads_arg(py: Python<'_>, t: &Bound<'_, PyAny>) -> PyResult<usize> {
    // Any integer (int, numpy integers: whatever has __index__), not bool.
    let index =
        if t.is_instance_of::<pyo3::types::PyBool>() { None } else { t.call_method0("__index__").ok() };
    let Some(t) = index else {
        return Err(PyTypeError::new_err(format!("threads: give an integer, not {}", t.get_type().name()?)));
    };
    let t = &t;
    let checked = match t.extract::<i64>() {
        Ok(n) => etde::limits::check_threads("threads", n),
        Err(_) => Err(etde::limits::threads_error("threads", t.str()?)),
    };
    checked.map_err(|e| to_py(py, e))
}

/// Run a job of `command` (its TOML `text`; `path`: the job file, if any).
#[pyfunction]
#[pyo3(signature = (command, text, path=None, flags=Vec::new(), threads=None, progress=None))]
pub(crate) fn run(
    py: Python<'_>,
    command: &str,
    text: String,
    path: Option<PathBuf>,
    flags: Vec<String>,
    threads: Option<Bound<'_, PyAny>>,
    progress: Option<Py<PyAny>>,
) -> PyResult<Run> {
    let threads = match threads {
        Some(t) => Some(threads_arg(py, &t)?),
        None => None,
    };
    let flags = flag_names(command, &flags)?;
    let stop = Arc::new(AtomicBool::new(false));
    let cb = progress_of(progress, &stop);
    let (p, command) = (cb.progress.clone(), command.to_string());
    let r = off_the_gil(py, &stop, move || execute(&command, text, path, flags, threads, &p))?;
    if let Some(e) = cb.failed.lock().unwrap_or_else(|p| p.into_inner()).take() {
        return Err(e);
    }
    r.map_err(|e| to_py(py, e))
}

/// The engine alone, `n` times: validate and run the job (nothing written
/// or converted), each run's seconds: the baseline of the package's
/// benchmark (`benches/python.py`).
#[pyfunction]
pub(crate) fn engine_seconds(py: Python<'_>, command: &str, text: String, n: usize) -> PyResult<Vec<f64>> {
    let cmd =
        commands::find(command).ok_or_else(|| PyValueError::new_err(format!("no command `{command}`")))?;
    let once = || -> Result<f64, EtdeError> {
        let t0 = std::time::Instant::now();
        let job = Job::parse(text.clone(), None)?;
        let (prepared, _) = cmd.prepare_dyn(&job, &Options::default())?;
        std::hint::black_box(prepared.run(Context::quiet())?);
        Ok(t0.elapsed().as_secs_f64())
    };
    py.detach(|| (0..n).map(|_| once()).collect::<Result<Vec<f64>, _>>()).map_err(|e| to_py(py, e))
}

/// Every node of the etde HDF5 file at `path`.
#[pyfunction]
pub(crate) fn read<'py>(py: Python<'py>, path: PathBuf) -> PyResult<Bound<'py, PyList>> {
    let tree = py.detach(|| Tree::read(&path)).map_err(|e| to_py(py, e))?;
    tree_to_py(py, &tree)
}

impl Run {
    fn finished(&self) -> std::sync::MutexGuard<'_, Box<dyn Finished>> {
        self.done.lock().unwrap_or_else(|p| p.into_inner())
    }
}

#[pymethods]
impl Run {
    /// Every node without its values: `(path, is_dataset, attrs)`.
    fn index<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        tree_index(py, &self.tree)
    }

    /// The values of the dataset `path` (a numpy array or a list of strings).
    fn array<'py>(&self, py: Python<'py>, path: &str) -> PyResult<Bound<'py, PyAny>> {
        let node = self.tree.get(path).ok_or_else(|| PyValueError::new_err(format!("no dataset /{path}")))?;
        node_data(py, node)
    }

    /// The command's name.
    #[getter]
    fn command(&self) -> &str {
        &self.command
    }

    /// The job's TOML text (as stored in the file's `job_toml`).
    #[getter]
    fn job_text(&self) -> &str {
        &self.job_text
    }

    /// The figures' names (`--plot`'s `<stem>_<name>.png`).
    #[getter]
    fn figures(&self) -> Vec<String> {
        self.figures.clone()
    }

    /// Why the figures cannot be drawn for this job, if they cannot.
    #[getter]
    fn figure_error(&self) -> Option<String> {
        self.figure_error.clone()
    }

    /// Notes of validation (what the CLI prints on stderr).
    #[getter]
    fn notes(&self) -> Vec<String> {
        self.notes.clone()
    }

    /// The table the CLI prints.
    fn table(&self) -> PyResult<String> {
        let mut buf = Vec::new();
        self.finished().print(&mut buf).map_err(|e| PyValueError::new_err(e.to_string()))?;
        Ok(String::from_utf8_lossy(&buf).into_owned())
    }

    /// Draw figure `k` into `png` (at `dpi`) and `svg`.
    #[pyo3(signature = (k, png, svg, dpi = 96))]
    fn figure(&self, py: Python<'_>, k: usize, png: PathBuf, svg: PathBuf, dpi: u32) -> PyResult<()> {
        if !(48..=1200).contains(&dpi) {
            return Err(PyValueError::new_err(format!("dpi = {dpi}: expected 48 to 1200 pixels per inch")));
        }
        let fig = self.finished().figure(k).map_err(|e| to_py(py, e))?;
        py.detach(|| etde::output::plot::save_to(&fig, &png, &svg, dpi)).map_err(|e| to_py(py, e))
    }

    /// Write the file the CLI writes for this run to `path` (under a
    /// temporary name, renamed when complete).
    fn save(&self, py: Python<'_>, path: PathBuf) -> PyResult<PathBuf> {
        let done = self.finished();
        save(&**done, self, &path).map_err(|e| to_py(py, e))
    }
}

/// The CLI's outputs of the run at `path`: the HDF5 file and the extra
/// files beside it (`.csv`), all under temporary names renamed together.
fn save(done: &dyn Finished, run: &Run, path: &Path) -> Result<PathBuf, EtdeError> {
    let inputs: Vec<&Path> = run.inputs.iter().map(|p| p.as_path()).collect();
    let mut set = OutputSet::new(&inputs);
    let tmp = set.plan(path, "path")?;
    let dest = set.dest(0).to_path_buf();
    let mut extras = Vec::new();
    for ext in &run.extras {
        extras.push(set.plan(&dest.with_extension(ext), &format!("the .{ext} file beside path"))?);
    }
    let entries = commands::find(&run.command).map_or(&[][..], |c| c.spec().datasets);
    let w = H5Writer::create_at(&tmp, &dest, &run.command, &run.job_text)?.with_entries(entries);
    w.root_attr("threads", &run.threads.to_string())?;
    done.write(&w)?;
    w.close()?;
    done.write_extras(&extras)?;
    set.commit()?;
    Ok(dest)
}
