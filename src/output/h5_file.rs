//! The file backend of [`super::H5Writer`]: the only code that creates
//! HDF5 groups, datasets and attributes.

use super::dimscale;
use super::h5_common::{out_err, Values};
use crate::error::EtdeError;
use hdf5::types::VarLenUnicode;
use std::path::{Path, PathBuf};

/// An open HDF5 file under its temporary name.
#[derive(Debug)]
pub(super) struct FileSink {
    file: Option<hdf5::File>,
    tmp: PathBuf,
    dest: PathBuf,
}

/// Text as stored: NUL bytes (which HDF5 strings cannot hold) as U+FFFD.
pub(super) fn vlu(s: &str, dest: &Path) -> Result<VarLenUnicode, EtdeError> {
    s.replace('\0', "\u{fffd}").parse::<VarLenUnicode>().map_err(|e| out_err(dest, e))
}

fn str_attr(loc: &hdf5::Location, name: &str, value: &str, dest: &Path) -> Result<(), EtdeError> {
    let v = vlu(value, dest)?;
    loc.new_attr::<VarLenUnicode>()
        .shape(())
        .create(name)
        .and_then(|a| a.write_scalar(&v))
        .map_err(|e| out_err(dest, e))
}

impl FileSink {
    /// Create (truncate) `tmp`, the temporary of `dest`.
    pub(super) fn create(tmp: &Path, dest: &Path) -> Result<Self, EtdeError> {
        let file = hdf5::File::create(tmp).map_err(|e| out_err(dest, e))?;
        Ok(Self { file: Some(file), tmp: tmp.to_path_buf(), dest: dest.to_path_buf() })
    }

    fn e(&self, x: impl std::fmt::Display) -> EtdeError {
        out_err(&self.dest, x)
    }

    fn file(&self) -> Result<&hdf5::File, EtdeError> {
        self.file.as_ref().ok_or_else(|| self.e("the file is already closed"))
    }

    /// The group `path` (`a/b`), created with its parents if needed.
    fn group(&self, path: &str) -> Result<hdf5::Group, EtdeError> {
        let mut g: hdf5::Group = (**self.file()?).clone();
        for p in path.split('/').filter(|p| !p.is_empty()) {
            g = match g.group(p) {
                Ok(sub) => sub,
                Err(_) => g.create_group(p).map_err(|x| self.e(x))?,
            };
        }
        Ok(g)
    }

    /// The parent group of `path` (created if needed) and the last name.
    fn parent_of(&self, path: &str) -> Result<(hdf5::Group, String), EtdeError> {
        let path = path.trim_start_matches('/');
        let (parent, name) = path.rsplit_once('/').unwrap_or(("", path));
        Ok((self.group(parent)?, name.to_string()))
    }

    fn open(&self, path: &str) -> Result<hdf5::Dataset, EtdeError> {
        self.file()?.dataset(path.trim_start_matches('/')).map_err(|x| self.e(x))
    }

    pub(super) fn root_attr(&self, name: &str, value: &str) -> Result<(), EtdeError> {
        str_attr(self.file()?, name, value, &self.dest)
    }

    pub(super) fn group_attr(&self, group: &str, name: &str, value: &str) -> Result<(), EtdeError> {
        let g = self.group(group)?;
        str_attr(&g, name, value, &self.dest)
    }

    pub(super) fn group_attr_u64(&self, group: &str, name: &str, value: u64) -> Result<(), EtdeError> {
        self.group(group)?
            .new_attr::<u64>()
            .shape(())
            .create(name)
            .and_then(|a| a.write_scalar(&value))
            .map_err(|x| self.e(x))
    }

    pub(super) fn dataset_attr(&self, path: &str, name: &str, value: &str) -> Result<(), EtdeError> {
        let ds = self.open(path)?;
        str_attr(&ds, name, value, &self.dest)
    }

    pub(super) fn dataset(&self, path: &str, values: Values<'_>, shape: &[usize]) -> Result<(), EtdeError> {
        match values {
            Values::F64(v) => self.typed(path, v, shape),
            Values::U64(v) => self.typed(path, v, shape),
            Values::I64(v) => self.typed(path, v, shape),
            Values::U8(v) => self.typed(path, v, shape),
            Values::Text(v) => {
                let v: Vec<VarLenUnicode> = v.iter().map(|s| vlu(s, &self.dest)).collect::<Result<_, _>>()?;
                self.typed(path, &v, shape)
            }
        }
    }

    fn typed<T: hdf5::H5Type>(&self, path: &str, data: &[T], shape: &[usize]) -> Result<(), EtdeError> {
        let (g, name) = self.parent_of(path)?;
        if shape.is_empty() {
            let first = data.first().ok_or_else(|| self.e(format!("`{path}`: no value for a scalar")))?;
            let ds = g.new_dataset::<T>().shape(()).create(name.as_str()).map_err(|x| self.e(x))?;
            return ds.write_scalar(first).map_err(|x| self.e(x));
        }
        let view = ndarray::ArrayViewD::from_shape(ndarray::IxDyn(shape), data).map_err(|x| self.e(x))?;
        g.new_dataset_builder().with_data(&view).create(name.as_str()).map(drop).map_err(|x| self.e(x))
    }

    pub(super) fn set_scale(&self, path: &str, name: &str) -> Result<(), EtdeError> {
        dimscale::set_scale(&self.open(path)?, name).map_err(|m| self.e(m))
    }

    pub(super) fn attach_scale(&self, path: &str, scale: &str, axis: usize) -> Result<(), EtdeError> {
        dimscale::attach(&self.open(path)?, &self.open(scale)?, axis).map_err(|m| self.e(m))
    }

    /// Close the file, leaving it under its temporary name.
    pub(super) fn close(mut self) -> Result<(), EtdeError> {
        match self.file.take() {
            Some(f) => f.close().map_err(|x| out_err(&self.dest, x)),
            None => Ok(()),
        }
    }
}

impl Drop for FileSink {
    fn drop(&mut self) {
        if let Some(f) = self.file.take() {
            let _ = f.close();
            let _ = std::fs::remove_file(&self.tmp);
        }
    }
}
