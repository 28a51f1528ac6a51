//! The one HDF5 writer: every dataset gets `units` and `description`
//! attributes, the root gets the job text and the etde version, and the
//! file is written under a temporary name and renamed when complete.
//!
//! The same writer can record into memory instead ([`H5Writer::memory`]):
//! `etde batch` runs each point's command through the very writer functions
//! that `etde <command>` uses, so a point's stored values are the bits a
//! lone run writes.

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
    /// `Some` for a writer that records into memory.
    memory: Option<std::sync::Mutex<Vec<Item>>>,
}

/// One dataset (or group attribute) recorded by [`H5Writer::memory`].
#[derive(Debug, Clone, PartialEq)]
pub struct Item {
    /// Path without the leading `/`, e.g. `thresholds/delta`; a group
    /// attribute is `group/name`.
    pub path: String,
    /// The value.
    pub value: ItemValue,
    /// `units` attribute.
    pub units: String,
    /// `description` attribute.
    pub description: String,
}

/// A recorded value: numbers (integers and booleans widened to float64,
/// exact below 2⁵³) of a shape (row-major; `[]` for a scalar), or text.
#[derive(Debug, Clone, PartialEq)]
pub enum ItemValue {
    /// Numbers with their shape.
    Numbers {
        /// Shape (row-major).
        shape: Vec<usize>,
        /// Values.
        data: Vec<f64>,
    },
    /// Text (a group attribute).
    Text(String),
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
        let w = Self { file: Some(file), tmp, dest: dest.to_path_buf(), memory: None };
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

    /// A writer that records datasets and group attributes into memory
    /// (root attributes are dropped); take them with [`Self::into_items`].
    pub fn memory() -> Self {
        Self {
            file: None,
            tmp: PathBuf::new(),
            dest: PathBuf::from("(memory)"),
            memory: Some(std::sync::Mutex::new(Vec::new())),
        }
    }

    /// The items recorded by a [`Self::memory`] writer, in writing order
    /// (empty for a file writer).
    pub fn into_items(mut self) -> Vec<Item> {
        match self.memory.take() {
            Some(m) => m.into_inner().unwrap_or_else(|p| p.into_inner()),
            None => Vec::new(),
        }
    }

    /// Record an item; `true` if this writer records into memory.
    fn record(&self, path: &str, value: impl FnOnce() -> ItemValue, units: &str, description: &str) -> bool {
        let Some(m) = &self.memory else { return false };
        let item = Item {
            path: path.trim_start_matches('/').to_string(),
            value: value(),
            units: units.to_string(),
            description: description.to_string(),
        };
        m.lock().unwrap_or_else(|p| p.into_inner()).push(item);
        true
    }

    fn file(&self) -> &hdf5::File {
        self.file.as_ref().expect("writer is open until finish")
    }

    /// A string attribute on the root.
    pub fn root_attr(&self, name: &str, value: &str) -> Result<(), EtdeError> {
        if self.memory.is_some() {
            return Ok(());
        }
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
        let path = format!("{}/{name}", group.trim_end_matches('/'));
        if self.record(&path, || ItemValue::Text(value.to_string()), "", "group attribute") {
            return Ok(());
        }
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

    fn array_1d<T: hdf5::H5Type + Widen>(
        &self,
        path: &str,
        data: &[T],
        units: &str,
        description: &str,
    ) -> Result<(), EtdeError> {
        let view = ndarray::ArrayView1::from(data).into_dyn();
        self.array(path, view, units, description)
    }

    fn array<T: hdf5::H5Type + Widen>(
        &self,
        path: &str,
        view: ndarray::ArrayViewD<'_, T>,
        units: &str,
        description: &str,
    ) -> Result<(), EtdeError> {
        let numbers = || ItemValue::Numbers {
            shape: view.shape().to_vec(),
            data: view.iter().map(|x| x.widen()).collect(),
        };
        if self.record(path, numbers, units, description) {
            return Ok(());
        }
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
        let scalar = || ItemValue::Numbers { shape: vec![], data: vec![value] };
        if self.record(path, scalar, units, description) {
            return Ok(());
        }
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

/// Element types the writer stores, widened to float64 when recorded.
trait Widen: Copy {
    fn widen(self) -> f64;
}

impl Widen for f64 {
    fn widen(self) -> f64 {
        self
    }
}

impl Widen for u64 {
    fn widen(self) -> f64 {
        self as f64
    }
}

impl Widen for u8 {
    fn widen(self) -> f64 {
        f64::from(self)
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
