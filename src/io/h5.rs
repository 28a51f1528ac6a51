//! The one HDF5 writer: every dataset gets `units` and `description`
//! attributes, the root gets the job text and the etde version, and the
//! file is written under a temporary name and renamed when complete.

use crate::error::EtdeError;
use hdf5::types::VarLenUnicode;
use std::path::{Path, PathBuf};

/// An HDF5 output being written. Dropped without [`H5Writer::finish`], it
/// removes its temporary file, so no half-written output is ever left.
#[derive(Debug)]
pub struct H5Writer {
    file: Option<hdf5::File>,
    tmp: PathBuf,
    dest: PathBuf,
}

fn out_err(path: &Path, e: impl std::fmt::Display) -> EtdeError {
    EtdeError::Output { path: path.display().to_string(), msg: e.to_string() }
}

fn vlu(s: &str, path: &Path) -> Result<VarLenUnicode, EtdeError> {
    s.parse::<VarLenUnicode>().map_err(|e| out_err(path, e))
}

impl H5Writer {
    /// Start writing `dest` (through `dest.tmp-<pid>` in the same folder;
    /// [`Self::finish`] renames it).
    pub fn create(dest: &Path, command: &str, job_toml: &str) -> Result<Self, EtdeError> {
        let mut tmp_name = dest.file_name().ok_or_else(|| out_err(dest, "not a file name"))?.to_os_string();
        tmp_name.push(format!(".tmp-{}", std::process::id()));
        let tmp = dest.with_file_name(tmp_name);
        Self::create_at(&tmp, dest, command, job_toml)
    }

    /// Start writing the temporary file `tmp` of the output `dest` (an
    /// [`super::OutputSet`] renames it; [`Self::close`] only closes it).
    pub fn create_at(tmp: &Path, dest: &Path, command: &str, job_toml: &str) -> Result<Self, EtdeError> {
        let tmp = tmp.to_path_buf();
        let file = hdf5::File::create(&tmp).map_err(|e| out_err(dest, e))?;
        let w = Self { file: Some(file), tmp, dest: dest.to_path_buf() };
        w.root_attr("etde_version", env!("CARGO_PKG_VERSION"))?;
        w.root_attr("command", command)?;
        w.root_attr("job_toml", job_toml)?;
        w.root_attr(
            "conventions",
            "float64; index d along the first axis (see each dataset's description for where d starts); \
             densities normalised to unit mass; Fourier transform F(nu) = int f(x) exp(-i nu x) dx",
        )?;
        Ok(w)
    }

    fn file(&self) -> &hdf5::File {
        self.file.as_ref().expect("writer is open until finish")
    }

    /// A string attribute on the root.
    pub fn root_attr(&self, name: &str, value: &str) -> Result<(), EtdeError> {
        let v = vlu(value, &self.dest)?;
        self.file()
            .new_attr::<VarLenUnicode>()
            .shape(())
            .create(name)
            .and_then(|a| a.write_scalar(&v))
            .map_err(|e| out_err(&self.dest, e))
    }

    fn group_of(&self, path: &str) -> Result<(hdf5::Group, String), EtdeError> {
        let path = path.trim_start_matches('/');
        let mut parts: Vec<&str> = path.split('/').collect();
        let name = parts.pop().unwrap_or_default().to_string();
        let mut g: hdf5::Group = (**self.file()).clone();
        for p in parts {
            g = match g.group(p) {
                Ok(sub) => sub,
                Err(_) => g.create_group(p).map_err(|e| out_err(&self.dest, e))?,
            };
        }
        Ok((g, name))
    }

    fn annotate(&self, ds: &hdf5::Dataset, units: &str, description: &str) -> Result<(), EtdeError> {
        for (k, v) in [("units", units), ("description", description)] {
            let v = vlu(v, &self.dest)?;
            ds.new_attr::<VarLenUnicode>()
                .shape(())
                .create(k)
                .and_then(|a| a.write_scalar(&v))
                .map_err(|e| out_err(&self.dest, e))?;
        }
        Ok(())
    }

    /// A 1-D float64 dataset.
    pub fn f64_1d(&self, path: &str, data: &[f64], units: &str, description: &str) -> Result<(), EtdeError> {
        self.array_1d(path, data, units, description)
    }

    /// A 1-D unsigned 64-bit integer dataset.
    pub fn u64_1d(&self, path: &str, data: &[u64], units: &str, description: &str) -> Result<(), EtdeError> {
        self.array_1d(path, data, units, description)
    }

    /// A 1-D unsigned 8-bit dataset (booleans as 0/1).
    pub fn u8_1d(&self, path: &str, data: &[u8], units: &str, description: &str) -> Result<(), EtdeError> {
        self.array_1d(path, data, units, description)
    }

    /// A 2-D unsigned 8-bit dataset (row-major).
    pub fn u8_2d(
        &self,
        path: &str,
        data: &[u8],
        shape: (usize, usize),
        units: &str,
        description: &str,
    ) -> Result<(), EtdeError> {
        let view = ndarray::ArrayView2::from_shape(shape, data).map_err(|e| out_err(&self.dest, e))?;
        self.array(path, view.into_dyn(), units, description)
    }

    /// A float64 dataset of any shape (row-major).
    pub fn f64_nd(
        &self,
        path: &str,
        data: &[f64],
        shape: &[usize],
        units: &str,
        description: &str,
    ) -> Result<(), EtdeError> {
        let view = ndarray::ArrayViewD::from_shape(ndarray::IxDyn(shape), data)
            .map_err(|e| out_err(&self.dest, e))?;
        self.array(path, view, units, description)
    }

    /// A string attribute on a group (created if needed).
    pub fn group_attr(&self, group: &str, name: &str, value: &str) -> Result<(), EtdeError> {
        let (parent, last) = self.group_of(&format!("{}/_", group.trim_end_matches('/')))?;
        let _ = last;
        let v = vlu(value, &self.dest)?;
        parent
            .new_attr::<VarLenUnicode>()
            .shape(())
            .create(name)
            .and_then(|a| a.write_scalar(&v))
            .map_err(|e| out_err(&self.dest, e))
    }

    fn array_1d<T: hdf5::H5Type>(
        &self,
        path: &str,
        data: &[T],
        units: &str,
        description: &str,
    ) -> Result<(), EtdeError> {
        let view = ndarray::ArrayView1::from(data).into_dyn();
        self.array(path, view, units, description)
    }

    fn array<T: hdf5::H5Type>(
        &self,
        path: &str,
        view: ndarray::ArrayViewD<'_, T>,
        units: &str,
        description: &str,
    ) -> Result<(), EtdeError> {
        let (g, name) = self.group_of(path)?;
        let ds = g
            .new_dataset_builder()
            .with_data(&view)
            .create(name.as_str())
            .map_err(|e| out_err(&self.dest, e))?;
        self.annotate(&ds, units, description)
    }

    /// A 2-D float64 dataset (row-major `rows × cols`).
    pub fn f64_2d(
        &self,
        path: &str,
        data: &[f64],
        rows: usize,
        cols: usize,
        units: &str,
        description: &str,
    ) -> Result<(), EtdeError> {
        let view = ndarray::ArrayView2::from_shape((rows, cols), data).map_err(|e| out_err(&self.dest, e))?;
        self.array(path, view.into_dyn(), units, description)
    }

    /// A float64 scalar dataset.
    pub fn f64_scalar(
        &self,
        path: &str,
        value: f64,
        units: &str,
        description: &str,
    ) -> Result<(), EtdeError> {
        let (g, name) = self.group_of(path)?;
        let ds =
            g.new_dataset::<f64>().shape(()).create(name.as_str()).map_err(|e| out_err(&self.dest, e))?;
        ds.write_scalar(&value).map_err(|e| out_err(&self.dest, e))?;
        self.annotate(&ds, units, description)
    }

    /// Close the file, leaving it under its temporary name.
    pub fn close(mut self) -> Result<(), EtdeError> {
        if let Some(f) = self.file.take() {
            f.close().map_err(|e| out_err(&self.dest, e))?;
        }
        Ok(())
    }

    /// Close the file and move it to its final name.
    pub fn finish(mut self) -> Result<PathBuf, EtdeError> {
        if let Some(f) = self.file.take() {
            f.close().map_err(|e| out_err(&self.dest, e))?;
        }
        std::fs::rename(&self.tmp, &self.dest).map_err(|e| out_err(&self.dest, e))?;
        Ok(self.dest.clone())
    }
}

impl Drop for H5Writer {
    fn drop(&mut self) {
        if let Some(f) = self.file.take() {
            let _ = f.close();
            let _ = std::fs::remove_file(&self.tmp);
        }
    }
}
