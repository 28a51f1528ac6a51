//! etde's errors as Python exceptions: `etde.JobError` (a `ValueError`
//! with `.key`, `.value`, `.expected`) for what is wrong with a job (or
//! what this build cannot run),
//! `etde.NumericalError` (a `RuntimeError`; `.key`, `.needed`, `.limit`
//! where a job key's size limit was reached) for a numerical limit,
//! `OSError` for files, `KeyboardInterrupt` for a stopped run, and a
//! `RuntimeError` naming a bug for a panic or a broken internal invariant
//! (`EtdeError::Internal`).

use etde::EtdeError;
use pyo3::exceptions::{PyKeyboardInterrupt, PyOSError, PyRuntimeError};
use pyo3::prelude::*;

/// An exception class of the pure-Python layer (`etde._errors`).
fn class<'py>(py: Python<'py>, name: &str) -> PyResult<Bound<'py, PyAny>> {
    py.import("etde._errors")?.getattr(name)
}

fn job_error(
    py: Python<'_>,
    msg: String,
    key: Option<String>,
    value: Option<String>,
    expected: Option<String>,
) -> PyErr {
    match class(py, "JobError").and_then(|c| c.call1((msg.clone(), key, value, expected))) {
        Ok(e) => PyErr::from_value(e),
        Err(e) => e,
    }
}

/// `etde.NumericalError`, with the key, the need and the limit of a size
/// limit a job key sets (`EtdeError::Limit`).
fn numerical_error(py: Python<'_>, msg: String, limit: Option<(String, f64, f64)>) -> PyErr {
    let (key, needed, limit) = match limit {
        Some((k, n, l)) => (Some(k), Some(n), Some(l)),
        None => (None, None, None),
    };
    match class(py, "NumericalError").and_then(|c| c.call1((msg, key, needed, limit))) {
        Ok(e) => PyErr::from_value(e),
        Err(e) => e,
    }
}

/// The Python exception of an etde error.
pub(crate) fn to_py(py: Python<'_>, e: EtdeError) -> PyErr {
    let msg = e.to_string();
    match e {
        EtdeError::Invalid { key, value, allowed } => {
            job_error(py, msg, Some(key), Some(value), Some(allowed))
        }
        EtdeError::Missing { key, why } => job_error(py, msg, Some(key), None, Some(why)),
        EtdeError::Parse(_) => job_error(py, msg, None, None, None),
        // The CLI counts a job it cannot run as bad input (exit 2), as here.
        EtdeError::Unsupported(_) => job_error(py, msg, None, None, None),
        EtdeError::ReadJob { source, .. } => PyOSError::new_err((source.raw_os_error().unwrap_or(0), msg)),
        EtdeError::Output { .. } => PyOSError::new_err(msg),
        EtdeError::Input { ref path, .. } if !std::path::Path::new(path).exists() => {
            pyo3::exceptions::PyFileNotFoundError::new_err((2, msg))
        }
        EtdeError::Input { .. } => PyOSError::new_err(msg),
        EtdeError::Interrupted => PyKeyboardInterrupt::new_err(msg),
        EtdeError::Internal(_) => PyRuntimeError::new_err(msg),
        EtdeError::Numerics(_) | EtdeError::Kernel(_) => numerical_error(py, msg, None),
        EtdeError::Limit { key, needed, limit, .. } => numerical_error(py, msg, Some((key, needed, limit))),
    }
}

/// A panic's payload as a `RuntimeError` (a bug in etde, never a crash).
pub(crate) fn panicked(payload: Box<dyn std::any::Any + Send>) -> PyErr {
    let what = payload
        .downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| payload.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "(no message)".into());
    PyRuntimeError::new_err(format!("internal error in etde (a bug, please report it): {what}"))
}
