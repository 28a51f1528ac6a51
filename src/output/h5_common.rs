//! What the writer ([`super::H5Writer`]) and its file backend
//! ([`super::h5_file`]) share: the values of a dataset and the output
//! error, so that neither file imports the other.

use crate::error::EtdeError;
use std::path::Path;

/// The values of one dataset, by element type (stored as that type).
#[derive(Debug, Clone, Copy)]
pub enum Values<'a> {
    /// float64.
    F64(&'a [f64]),
    /// unsigned 64-bit integers.
    U64(&'a [u64]),
    /// signed 64-bit integers.
    I64(&'a [i64]),
    /// unsigned 8-bit (booleans as 0/1, status codes).
    U8(&'a [u8]),
    /// variable-length UTF-8 strings (NUL bytes stored as U+FFFD).
    Text(&'a [String]),
}

/// The element type a dataset is stored as (what [`Values`] carries,
/// text aside); recorded with each memory item so that a merged sweep
/// stores a uint8 flag as uint8, not as float64.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Stored {
    /// float64.
    #[default]
    F64,
    /// unsigned 64-bit integers.
    U64,
    /// signed 64-bit integers.
    I64,
    /// unsigned 8-bit.
    U8,
}

impl Stored {
    /// Its HDF5/numpy name (`float64`, `uint64`, `int64`, `uint8`).
    pub fn name(self) -> &'static str {
        match self {
            Stored::F64 => "float64",
            Stored::U64 => "uint64",
            Stored::I64 => "int64",
            Stored::U8 => "uint8",
        }
    }

    /// The type named `name` (see [`Stored::name`]).
    pub(crate) fn from_name(name: &str) -> Option<Stored> {
        [Stored::F64, Stored::U64, Stored::I64, Stored::U8].into_iter().find(|s| s.name() == name)
    }
}

impl Values<'_> {
    /// The element type (`None` for text).
    pub(super) fn stored(&self) -> Option<Stored> {
        match self {
            Values::F64(_) => Some(Stored::F64),
            Values::U64(_) => Some(Stored::U64),
            Values::I64(_) => Some(Stored::I64),
            Values::U8(_) => Some(Stored::U8),
            Values::Text(_) => None,
        }
    }

    /// Number of elements.
    pub(super) fn len(&self) -> usize {
        match self {
            Values::F64(v) => v.len(),
            Values::U64(v) => v.len(),
            Values::I64(v) => v.len(),
            Values::U8(v) => v.len(),
            Values::Text(v) => v.len(),
        }
    }

    /// The numbers widened to float64 (`None` for text).
    pub(super) fn widened(&self) -> Option<Vec<f64>> {
        match self {
            Values::F64(v) => Some(v.to_vec()),
            Values::U64(v) => Some(v.iter().map(|&x| x as f64).collect()),
            Values::I64(v) => Some(v.iter().map(|&x| x as f64).collect()),
            Values::U8(v) => Some(v.iter().map(|&x| f64::from(x)).collect()),
            Values::Text(_) => None,
        }
    }
}

pub(super) fn out_err(path: &Path, e: impl std::fmt::Display) -> EtdeError {
    EtdeError::Output { path: path.display().to_string(), msg: e.to_string() }
}

/// A failed read of `path` (not the job file).
pub(super) fn in_err(path: &Path, e: impl std::fmt::Display) -> EtdeError {
    EtdeError::Input { path: path.display().to_string(), msg: e.to_string() }
}
