//! What the Python layer asks before a run: the registered commands, a
//! job file's text, and a job's text from a dict, a TOML string or the
//! command's default, with `overrides` applied as a batch point applies
//! its axes (`config::dotted::set_dotted`, then the key-sorted text of
//! `batch::sweep::canonical_text`): a run with overrides is the very job
//! of the batch point with those coordinates.

use crate::convert::{to_table, to_toml};
use crate::errors::to_py;
use etde::commands::REGISTRY;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use std::path::PathBuf;

/// Every registered command: `name`, `about`, `default_job` (its data/
/// stem), `default_text`, `default_what`, `flags` (name → help), `batch`.
#[pyfunction]
pub(crate) fn commands(py: Python<'_>) -> PyResult<Bound<'_, PyList>> {
    let out = PyList::empty(py);
    for c in REGISTRY {
        let s = c.spec();
        let d = PyDict::new(py);
        d.set_item("name", s.name)?;
        d.set_item("about", s.about)?;
        d.set_item("default_job", s.default_job.name)?;
        d.set_item("default_text", s.default_job.text)?;
        d.set_item("default_what", s.default_job.what)?;
        let flags = PyDict::new(py);
        for f in s.flags {
            flags.set_item(f.name, f.help)?;
        }
        d.set_item("flags", flags)?;
        d.set_item("batch", s.batch)?;
        out.append(d)?;
    }
    Ok(out)
}

/// A job file's text (the CLI's reader: size limit, UTF-8, errors naming
/// the file).
#[pyfunction]
pub(crate) fn read_job(py: Python<'_>, path: PathBuf) -> PyResult<String> {
    etde::config::read_job(&path).map_err(|e| to_py(py, e))
}

/// The job's TOML text: `job` is `None` (the command's default), a TOML
/// string, or a mapping of job keys; then `overrides` (dotted key →
/// value), if any.
#[pyfunction]
#[pyo3(signature = (command, job=None, overrides=None))]
pub(crate) fn job_text(
    py: Python<'_>,
    command: &str,
    job: Option<&Bound<'_, PyAny>>,
    overrides: Option<&Bound<'_, PyDict>>,
) -> PyResult<String> {
    let cmd = etde::commands::find(command)
        .ok_or_else(|| PyValueError::new_err(format!("no command `{command}`")))?;
    let text = match job {
        None => cmd.spec().default_job.text.to_string(),
        Some(j) => match j.cast::<PyDict>() {
            Ok(d) => {
                let t = to_table(d.as_mapping(), "")?;
                toml::to_string(&t)
                    .map_err(|e| PyValueError::new_err(format!("the job cannot be written as TOML: {e}")))?
            }
            Err(_) => j.extract::<String>()?,
        },
    };
    let Some(ov) = overrides.filter(|o| !o.is_empty()) else {
        return Ok(text);
    };
    let mut table: toml::Table =
        text.parse().map_err(|e: toml::de::Error| to_py(py, etde::EtdeError::Parse(e.to_string())))?;
    for item in ov.items().iter() {
        let (key, value): (String, Bound<'_, PyAny>) = item.extract()?;
        let v = to_toml(&value, &key)?;
        etde::config::dotted::set_dotted(&mut table, &key, v).map_err(|e| to_py(py, e))?;
    }
    etde::batch::sweep::canonical_text(&table).map_err(|e| to_py(py, e))
}
