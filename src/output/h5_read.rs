//! Reading back what [`super::H5Writer`] wrote (batch part files): the
//! only HDF5 reading in the library's output layer.

use super::h5_common::out_err;
use crate::error::EtdeError;
use hdf5::types::VarLenUnicode;
use std::path::{Path, PathBuf};

/// An HDF5 file open for reading.
#[derive(Debug)]
pub struct H5Reader {
    file: hdf5::File,
    path: PathBuf,
}

impl H5Reader {
    /// Open `path` (an error names it).
    pub fn open(path: &Path) -> Result<Self, EtdeError> {
        let file = hdf5::File::open(path).map_err(|e| out_err(path, e))?;
        Ok(Self { file, path: path.to_path_buf() })
    }

    fn e(&self, x: impl std::fmt::Display) -> EtdeError {
        out_err(&self.path, x)
    }

    fn raw<T: hdf5::H5Type>(&self, name: &str) -> Result<Vec<T>, EtdeError> {
        self.file.dataset(name).and_then(|d| d.read_raw::<T>()).map_err(|x| self.e(x))
    }

    /// Whether the dataset `name` exists.
    pub(crate) fn has_dataset(&self, name: &str) -> bool {
        self.file.dataset(name).is_ok()
    }

    /// A string dataset's values (row-major).
    pub fn texts(&self, name: &str) -> Result<Vec<String>, EtdeError> {
        Ok(self.raw::<VarLenUnicode>(name)?.iter().map(|s| s.as_str().to_string()).collect())
    }

    /// A float64 dataset's values (row-major).
    pub(crate) fn f64s(&self, name: &str) -> Result<Vec<f64>, EtdeError> {
        self.raw(name)
    }

    /// An unsigned 64-bit dataset's values (row-major).
    pub(crate) fn u64s(&self, name: &str) -> Result<Vec<u64>, EtdeError> {
        self.raw(name)
    }

    /// An unsigned 8-bit dataset's values (row-major).
    pub(crate) fn u8s(&self, name: &str) -> Result<Vec<u8>, EtdeError> {
        self.raw(name)
    }

    /// The string attribute `name` of the group `group` (`None`: no such
    /// group or attribute, or not a string).
    pub(crate) fn group_text_attr(&self, group: &str, name: &str) -> Option<String> {
        self.file
            .group(group)
            .and_then(|g| g.attr(name))
            .and_then(|a| a.read_scalar::<VarLenUnicode>())
            .ok()
            .map(|s| s.as_str().to_string())
    }

    /// The unsigned 64-bit attribute `name` of the group `group`.
    pub(crate) fn group_u64_attr(&self, group: &str, name: &str) -> Result<u64, EtdeError> {
        self.file
            .group(group)
            .and_then(|g| g.attr(name))
            .and_then(|a| a.read_scalar::<u64>())
            .map_err(|x| self.e(x))
    }
}
