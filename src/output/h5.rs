//! The one HDF5 sink of etde: every command's writer, the batch part files
//! and `etde merge` write through [`H5Writer`]. A dataset written with
//! `units` and `description` (the `*_1d`, `*_2d`, `*_nd`, `f64_scalar`
//! methods) is what the schema table ([`super::schema`]) lists; the root of
//! a command's file gets the job text and the etde version.
//!
//! Three backends, one API: a file ([`H5Writer::create_at`],
//! [`H5Writer::create_bare`]; written under a temporary name that the
//! caller's [`super::TempFile`] or [`super::OutputSet`] renames); memory
//! items ([`H5Writer::memory`]): `etde batch` runs each point's command
//! through the very writer functions that `etde <command>` uses, so a
//! point's stored values are the bits a lone run writes; and the tree
//! ([`H5Writer::tree`]) that reading the file back would give, which the
//! Python package returns without a file round trip.

use super::dims::{plan, Record, Step};
use super::h5_common::{out_err, Stored, Values};
use super::h5_file::FileSink;
use super::h5_tree::{Attr, Tree, TreeSink};
use super::schema::Entry;
use crate::error::EtdeError;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// An HDF5 output being written. A file writer dropped without
/// [`H5Writer::close`] removes its temporary file, so no half-written
/// output is ever left.
#[derive(Debug)]
pub struct H5Writer {
    backend: Backend,
    dest: PathBuf,
    /// The datasets written, for the dimension scales made at the end
    /// ([`super::dims`]); `None` where the writer makes none (memory
    /// items, bare files: part files and the merged file attach their own).
    dims: Option<Mutex<Vec<Record>>>,
    /// The command's own schema entries (`Spec::datasets`), for the
    /// dimension names of its datasets beyond the schema table's.
    entries: &'static [Entry],
}

#[derive(Debug)]
enum Backend {
    File(FileSink),
    Memory(Mutex<Vec<Item>>),
    Tree(Mutex<TreeSink>),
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
        /// The type the command stored them as (the values are widened
        /// to float64 here, exactly).
        stored: Stored,
    },
    /// Text (a group attribute).
    Text(String),
}

/// The root attribute `conventions` of a command's file.
const CONVENTIONS: &str =
    "float64; index d along the first axis (see each dataset's description for where d starts); \
     densities normalised to unit mass; Fourier transform F(nu) = int f(x) exp(-i nu x) dx";

impl H5Writer {
    /// Start writing the temporary file `tmp` of the output `dest` of
    /// `command` (an [`super::OutputSet`] renames it; [`Self::close`] only
    /// closes it), with the root attributes `etde_version`, `command`,
    /// `job_toml` and `conventions`.
    pub fn create_at(tmp: &Path, dest: &Path, command: &str, job_toml: &str) -> Result<Self, EtdeError> {
        let mut w = Self::create_bare(tmp, dest)?;
        w.dims = Some(Mutex::new(Vec::new()));
        w.root_attrs(command, job_toml)?;
        Ok(w)
    }

    /// Start writing the temporary file `tmp` of `dest` without any root
    /// attribute (batch part files, the merged file).
    pub(crate) fn create_bare(tmp: &Path, dest: &Path) -> Result<Self, EtdeError> {
        let sink = FileSink::create(tmp, dest)?;
        Ok(Self { backend: Backend::File(sink), dest: dest.to_path_buf(), dims: None, entries: &[] })
    }

    /// A writer that builds in memory the [`Tree`] that reading back the
    /// file of [`Self::create_at`] gives (every group, dataset in its
    /// element type, and attribute; dimension scales left out, as
    /// [`Tree::read`] leaves them out): what the Python results hold,
    /// without an HDF5 round trip. Take it with [`Self::into_tree`].
    pub fn tree(command: &str, job_toml: &str) -> Result<Self, EtdeError> {
        let w = Self {
            backend: Backend::Tree(Mutex::new(TreeSink::default())),
            dest: PathBuf::from("(memory)"),
            dims: Some(Mutex::new(Vec::new())),
            entries: &[],
        };
        w.root_attrs(command, job_toml)?;
        Ok(w)
    }

    /// The tree of a [`Self::tree`] writer (empty for the other backends,
    /// whose file or items hold what was written).
    pub fn into_tree(self) -> Result<Tree, EtdeError> {
        self.make_scales()?;
        Ok(match self.backend {
            Backend::Tree(t) => t.into_inner().unwrap_or_else(|p| p.into_inner()).finish(),
            _ => Tree::default(),
        })
    }

    /// The command's own schema entries (`Spec::datasets`: datasets beyond
    /// the schema table's), for their dimension names.
    pub fn with_entries(mut self, entries: &'static [Entry]) -> Self {
        self.entries = entries;
        self
    }

    /// Carry out the dimension-scale plan of the datasets written.
    fn make_scales(&self) -> Result<(), EtdeError> {
        let Some(records) = &self.dims else { return Ok(()) };
        let records = std::mem::take(&mut *records.lock().unwrap_or_else(|p| p.into_inner()));
        for step in plan(&records, self.entries) {
            match step {
                Step::Index { path, name, first, len, units, description } => {
                    let values: Vec<u64> = (first..first + len as u64).collect();
                    self.raw_dataset(&path, Values::U64(&values), &[len])?;
                    self.dataset_attr(&path, "units", &units)?;
                    self.dataset_attr(&path, "description", &description)?;
                    self.set_scale(&path, &name)?;
                }
                Step::Coordinate { path, name } => self.set_scale(&path, &name)?,
                Step::Attach { path, scale, axis } => self.attach_scale(&path, &scale, axis)?,
            }
        }
        Ok(())
    }

    /// Name the dimensions of the dataset `path`'s axes (where the
    /// schema's names are templates the writer fills in, such as a
    /// density plane's two state axes).
    pub(crate) fn set_dims(&self, path: &str, dims: &[&str]) {
        let key = path.trim_start_matches('/');
        if let Some(records) = &self.dims {
            let mut v = records.lock().unwrap_or_else(|p| p.into_inner());
            if let Some(r) = v.iter_mut().rev().find(|r| r.path == key) {
                r.explicit = Some(dims.iter().map(|d| d.to_string()).collect());
            }
        }
    }

    fn root_attrs(&self, command: &str, job_toml: &str) -> Result<(), EtdeError> {
        self.root_attr("etde_version", env!("CARGO_PKG_VERSION"))?;
        self.root_attr("command", command)?;
        self.root_attr("job_toml", job_toml)?;
        self.root_attr("conventions", CONVENTIONS)
    }

    /// A writer that records datasets and group attributes into memory
    /// (root attributes, dataset attributes other than `units` and
    /// `description`, and dimension scales are dropped); take them with
    /// [`Self::into_items`].
    pub fn memory() -> Self {
        Self {
            backend: Backend::Memory(Mutex::new(Vec::new())),
            dest: PathBuf::from("(memory)"),
            dims: None,
            entries: &[],
        }
    }

    /// The items recorded by a [`Self::memory`] writer, in writing order
    /// (empty for the other backends).
    pub fn into_items(self) -> Vec<Item> {
        match self.backend {
            Backend::Memory(m) => m.into_inner().unwrap_or_else(|p| p.into_inner()),
            Backend::File(_) | Backend::Tree(_) => Vec::new(),
        }
    }

    fn with_tree(
        t: &Mutex<TreeSink>,
        f: impl FnOnce(&mut TreeSink) -> Result<(), String>,
    ) -> Result<(), EtdeError> {
        f(&mut t.lock().unwrap_or_else(|p| p.into_inner())).map_err(|m| out_err(Path::new("(memory)"), m))
    }

    fn with_memory<R>(m: &Mutex<Vec<Item>>, f: impl FnOnce(&mut Vec<Item>) -> R) -> R {
        f(&mut m.lock().unwrap_or_else(|p| p.into_inner()))
    }

    /// A string attribute on the root.
    pub fn root_attr(&self, name: &str, value: &str) -> Result<(), EtdeError> {
        match &self.backend {
            Backend::File(f) => f.root_attr(name, value),
            Backend::Memory(_) => Ok(()),
            Backend::Tree(t) => Self::with_tree(t, |t| t.attr("", name, Attr::Text(value.into()))),
        }
    }

    /// A string attribute on a group (created if needed).
    pub fn group_attr(&self, group: &str, name: &str, value: &str) -> Result<(), EtdeError> {
        match &self.backend {
            Backend::File(f) => f.group_attr(group, name, value),
            Backend::Tree(t) => Self::with_tree(t, |t| t.group_attr(group, name, Attr::Text(value.into()))),
            Backend::Memory(m) => {
                let path = format!("{}/{name}", group.trim_end_matches('/'));
                let item = Item {
                    path: path.trim_start_matches('/').to_string(),
                    value: ItemValue::Text(value.to_string()),
                    units: String::new(),
                    description: "group attribute".into(),
                };
                Self::with_memory(m, |v| v.push(item));
                Ok(())
            }
        }
    }

    /// An unsigned 64-bit attribute on a group (created if needed); not
    /// recorded in memory.
    pub fn group_attr_u64(&self, group: &str, name: &str, value: u64) -> Result<(), EtdeError> {
        match &self.backend {
            Backend::File(f) => f.group_attr_u64(group, name, value),
            Backend::Memory(_) => Ok(()),
            Backend::Tree(t) => Self::with_tree(t, |t| t.group_attr(group, name, Attr::U64(value))),
        }
    }

    /// A dataset of `shape` (row-major; `[]`: a scalar) without attributes.
    /// In memory, numbers are recorded (with empty `units` and
    /// `description` until `Self::dataset_attr` sets them); text datasets
    /// are refused.
    pub fn dataset(&self, path: &str, values: Values<'_>, shape: &[usize]) -> Result<(), EtdeError> {
        self.raw_dataset(path, values, shape)?;
        if let (Some(records), false) = (&self.dims, shape.is_empty()) {
            records.lock().unwrap_or_else(|p| p.into_inner()).push(Record {
                path: path.trim_start_matches('/').to_string(),
                shape: shape.to_vec(),
                units: String::new(),
                description: String::new(),
                explicit: None,
            });
        }
        Ok(())
    }

    fn raw_dataset(&self, path: &str, values: Values<'_>, shape: &[usize]) -> Result<(), EtdeError> {
        let expected: usize = shape.iter().product();
        if values.len() != expected {
            return Err(out_err(
                &self.dest,
                format!("`{path}`: {} values for the shape {shape:?}", values.len()),
            ));
        }
        match &self.backend {
            Backend::File(f) => f.dataset(path, values, shape),
            Backend::Tree(t) => Self::with_tree(t, |t| t.dataset(path, values, shape)),
            Backend::Memory(m) => {
                let data = values.widened().ok_or_else(|| {
                    out_err(&self.dest, format!("`{path}`: a memory writer records no text datasets"))
                })?;
                let stored = values.stored().unwrap_or_default();
                let item = Item {
                    path: path.trim_start_matches('/').to_string(),
                    value: ItemValue::Numbers { shape: shape.to_vec(), data, stored },
                    units: String::new(),
                    description: String::new(),
                };
                Self::with_memory(m, |v| v.push(item));
                Ok(())
            }
        }
    }

    /// A string attribute on the dataset `path` (in memory only `units`
    /// and `description` are kept).
    pub(crate) fn dataset_attr(&self, path: &str, name: &str, value: &str) -> Result<(), EtdeError> {
        if let (Some(records), "units" | "description") = (&self.dims, name) {
            let key = path.trim_start_matches('/');
            let mut v = records.lock().unwrap_or_else(|p| p.into_inner());
            if let Some(r) = v.iter_mut().rev().find(|r| r.path == key) {
                if name == "units" {
                    r.units = value.to_string();
                } else {
                    r.description = value.to_string();
                }
            }
        }
        match &self.backend {
            Backend::File(f) => f.dataset_attr(path, name, value),
            Backend::Tree(t) => Self::with_tree(t, |t| t.attr(path, name, Attr::Text(value.into()))),
            Backend::Memory(m) => {
                let key = path.trim_start_matches('/');
                Self::with_memory(m, |v| {
                    if let Some(it) = v.iter_mut().rev().find(|it| it.path == key) {
                        match name {
                            "units" => it.units = value.to_string(),
                            "description" => it.description = value.to_string(),
                            _ => {}
                        }
                    }
                });
                Ok(())
            }
        }
    }

    /// Make the dataset `path` an HDF5 dimension scale named `name` (what
    /// netCDF readers see as a named dimension); in the tree, its
    /// dimension; nothing in memory.
    pub(crate) fn set_scale(&self, path: &str, name: &str) -> Result<(), EtdeError> {
        match &self.backend {
            Backend::File(f) => f.set_scale(path, name),
            Backend::Tree(t) => Self::with_tree(t, |t| t.set_scale(path, name)),
            Backend::Memory(_) => Ok(()),
        }
    }

    /// Attach the dimension scale `scale` to axis `axis` of the dataset
    /// `path` (in the tree: name the axis by the scale); nothing in memory.
    pub(crate) fn attach_scale(&self, path: &str, scale: &str, axis: usize) -> Result<(), EtdeError> {
        match &self.backend {
            Backend::File(f) => f.attach_scale(path, scale, axis),
            Backend::Tree(t) => Self::with_tree(t, |t| t.attach_scale(path, scale, axis)),
            Backend::Memory(_) => Ok(()),
        }
    }

    /// A dataset with its `units` and `description` attributes.
    pub fn annotated(
        &self,
        path: &str,
        values: Values<'_>,
        shape: &[usize],
        units: &str,
        description: &str,
    ) -> Result<(), EtdeError> {
        self.dataset(path, values, shape)?;
        self.dataset_attr(path, "units", units)?;
        self.dataset_attr(path, "description", description)?;
        if let Values::F64(v) = values {
            if v.iter().any(|x| !x.is_finite()) {
                if let Some(meaning) = super::schema::non_finite_meaning(path) {
                    self.dataset_attr(path, "non_finite", meaning)?;
                }
            }
        }
        Ok(())
    }

    /// A 1-D float64 dataset.
    pub fn f64_1d(&self, path: &str, data: &[f64], units: &str, description: &str) -> Result<(), EtdeError> {
        self.annotated(path, Values::F64(data), &[data.len()], units, description)
    }

    /// A 1-D unsigned 64-bit integer dataset.
    pub(crate) fn u64_1d(
        &self,
        path: &str,
        data: &[u64],
        units: &str,
        description: &str,
    ) -> Result<(), EtdeError> {
        self.annotated(path, Values::U64(data), &[data.len()], units, description)
    }

    /// A 1-D unsigned 8-bit dataset (booleans as 0/1).
    pub(crate) fn u8_1d(
        &self,
        path: &str,
        data: &[u8],
        units: &str,
        description: &str,
    ) -> Result<(), EtdeError> {
        self.annotated(path, Values::U8(data), &[data.len()], units, description)
    }

    /// A 2-D unsigned 8-bit dataset (row-major).
    pub(crate) fn u8_2d(
        &self,
        path: &str,
        data: &[u8],
        shape: (usize, usize),
        units: &str,
        description: &str,
    ) -> Result<(), EtdeError> {
        self.annotated(path, Values::U8(data), &[shape.0, shape.1], units, description)
    }

    /// A float64 dataset of any shape (row-major).
    pub(crate) fn f64_nd(
        &self,
        path: &str,
        data: &[f64],
        shape: &[usize],
        units: &str,
        description: &str,
    ) -> Result<(), EtdeError> {
        self.annotated(path, Values::F64(data), shape, units, description)
    }

    /// A 2-D float64 dataset (row-major `rows × cols`).
    pub(crate) fn f64_2d(
        &self,
        path: &str,
        data: &[f64],
        rows: usize,
        cols: usize,
        units: &str,
        description: &str,
    ) -> Result<(), EtdeError> {
        self.annotated(path, Values::F64(data), &[rows, cols], units, description)
    }

    /// A float64 scalar dataset.
    pub fn f64_scalar(
        &self,
        path: &str,
        value: f64,
        units: &str,
        description: &str,
    ) -> Result<(), EtdeError> {
        self.annotated(path, Values::F64(&[value]), &[], units, description)
    }

    /// Close the file, leaving it under its temporary name (the caller's
    /// [`super::OutputSet`] or [`super::TempFile`] renames it).
    pub fn close(self) -> Result<(), EtdeError> {
        self.make_scales()?;
        match self.backend {
            Backend::File(f) => f.close(),
            Backend::Memory(_) | Backend::Tree(_) => Ok(()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn memory_and_file_writers_take_the_same_calls() {
        let dir = tempfile::tempdir().unwrap();
        let (tmp, dest) = (dir.path().join("t.h5"), dir.path().join("d.h5"));
        let file = H5Writer::create_bare(&tmp, &dest).unwrap();
        let mem = H5Writer::memory();
        for w in [&file, &mem] {
            w.f64_1d("a/x", &[1.0, 2.0], "state", "grid").unwrap();
            w.dataset("a/n", Values::U64(&[3, 4, 5]), &[3]).unwrap();
            w.dataset_attr("a/n", "units", "1").unwrap();
            w.dataset_attr("a/n", "coordinates", "k").unwrap();
            w.group_attr("a", "note", "text").unwrap();
            w.f64_scalar("b", 0.5, "1", "scalar").unwrap();
            assert!(w.dataset("a/bad", Values::F64(&[1.0]), &[2]).is_err(), "shape checked");
        }
        assert!(mem.dataset("t", Values::Text(&["x".into()]), &[1]).is_err(), "no text in memory");
        file.dataset("t", Values::Text(&["x\0y".into()]), &[1]).unwrap();
        file.close().unwrap();
        let items = mem.into_items();
        let paths: Vec<&str> = items.iter().map(|i| i.path.as_str()).collect();
        assert_eq!(paths, ["a/x", "a/n", "a/note", "b"]);
        assert_eq!(
            items[1].value,
            ItemValue::Numbers { shape: vec![3], data: vec![3.0, 4.0, 5.0], stored: Stored::U64 }
        );
        assert_eq!((items[1].units.as_str(), items[1].description.as_str()), ("1", ""));
        assert_eq!(
            items[3].value,
            ItemValue::Numbers { shape: vec![], data: vec![0.5], stored: Stored::F64 }
        );
        let r = super::super::H5Reader::open(&tmp).unwrap();
        assert_eq!(r.f64s("a/x").unwrap(), [1.0, 2.0]);
        assert_eq!(r.u64s("a/n").unwrap(), [3, 4, 5]);
        assert_eq!(r.f64s("b").unwrap(), [0.5]);
        assert_eq!(r.group_text_attr("a", "note").as_deref(), Some("text"));
        assert_eq!(r.texts("t").unwrap(), ["x\u{fffd}y"]);
    }

    #[test]
    fn a_file_writer_dropped_before_close_leaves_nothing() {
        let dir = tempfile::tempdir().unwrap();
        let tmp = dir.path().join("t.h5");
        let w = H5Writer::create_at(&tmp, &dir.path().join("d.h5"), "evolve", "").unwrap();
        w.f64_1d("x", &[1.0], "1", "x").unwrap();
        drop(w);
        assert!(!tmp.exists());
    }
}
