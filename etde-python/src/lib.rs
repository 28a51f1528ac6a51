//! The extension module `etde._etde` of the Python package `etde` (the
//! pure-Python layer is in `python/etde/`). Every job runs through the
//! command registry of the `etde` crate (`etde::commands::REGISTRY`), the
//! same code as the CLI and the batch points, so the two cannot disagree.
//!
//! The module is private: users call the functions of `etde` (see
//! `python/etde/__init__.py`). The engine runs on a worker thread with the
//! GIL released; the calling thread wakes every 50 ms to look for signals
//! (Ctrl-C), and on one sets the run's stop flag, waits for the run to end
//! and raises.

mod convert;
mod errors;
mod job;
mod run;
mod sweep;

use pyo3::prelude::*;

/// The extension module.
#[pymodule]
fn _etde(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_function(wrap_pyfunction!(job::commands, m)?)?;
    m.add_function(wrap_pyfunction!(job::job_text, m)?)?;
    m.add_function(wrap_pyfunction!(job::read_job, m)?)?;
    m.add_function(wrap_pyfunction!(run::run, m)?)?;
    m.add_function(wrap_pyfunction!(run::read, m)?)?;
    m.add_function(wrap_pyfunction!(run::engine_seconds, m)?)?;
    m.add_function(wrap_pyfunction!(sweep::sweep, m)?)?;
    m.add_function(wrap_pyfunction!(cli_main, m)?)?;
    m.add_class::<run::Run>()?;
    Ok(())
}

/// `python -m etde …` (and the wheel's `etde` script): the command line,
/// run in this process by the same code as the `etde` binary; returns its
/// exit code.
#[pyfunction]
fn cli_main(py: Python<'_>, argv: Vec<String>) -> i32 {
    py.detach(|| etde::cli::main_from(&argv))
}
