//! Every group, dataset and attribute of an etde HDF5 file, read back as
//! one flat list in path order ([`Tree`]): what `etde.open` and the
//! Python results hold. It reads a file on disk or the in-memory file of
//! [`super::H5Writer::in_memory`], so a run's result and the file the CLI
//! writes for it are read by the same code.

use super::h5_common::out_err;
use crate::error::EtdeError;
use hdf5::types::{FloatSize, IntSize, TypeDescriptor, VarLenAscii, VarLenUnicode};
use std::path::Path;

/// The values of a dataset, in its stored element type (row-major).
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum Data {
    /// float64.
    F64(Vec<f64>),
    /// unsigned 64-bit.
    U64(Vec<u64>),
    /// signed 64-bit.
    I64(Vec<i64>),
    /// unsigned 8-bit (booleans as 0/1, status codes).
    U8(Vec<u8>),
    /// strings.
    Text(Vec<String>),
}

/// An attribute's value (attributes of other types, such as the
/// references of dimension scales, are not read).
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum Attr {
    /// A string.
    Text(String),
    /// An unsigned integer.
    U64(u64),
    /// A float.
    F64(f64),
}

/// One group (`data` = `None`) or dataset of the file.
#[derive(Debug, Clone, PartialEq)]
pub struct Node {
    /// Path without the leading `/` (`""` for the root group).
    pub path: String,
    /// Shape of a dataset (`[]`: a scalar); empty for a group.
    pub shape: Vec<usize>,
    /// A dataset's values; `None` for a group.
    pub data: Option<Data>,
    /// Its attributes, by name.
    pub attrs: Vec<(String, Attr)>,
}

/// Every node of a file: the root first, then depth-first in name order.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Tree {
    /// The nodes.
    pub nodes: Vec<Node>,
}

/// The dimension-scale bookkeeping of HDF5 (references, not data).
const SCALE_ATTRS: &[&str] = &["CLASS", "NAME", "REFERENCE_LIST", "DIMENSION_LIST", "_Netcdf4Dimid"];

impl Tree {
    /// Read the file at `path`.
    pub fn read(path: &Path) -> Result<Self, EtdeError> {
        let file = hdf5::File::open(path).map_err(|e| out_err(path, e))?;
        Self::of_file(&file, path)
    }

    /// Read an open file (`name` for errors).
    pub(super) fn of_file(file: &hdf5::File, name: &Path) -> Result<Self, EtdeError> {
        let mut nodes = Vec::new();
        walk(file, "", name, &mut nodes)?;
        Ok(Self { nodes })
    }

    /// The node at `path` (no leading `/`).
    pub fn get(&self, path: &str) -> Option<&Node> {
        let p = path.trim_matches('/');
        self.nodes.iter().find(|n| n.path == p)
    }
}

fn walk(g: &hdf5::Group, path: &str, name: &Path, out: &mut Vec<Node>) -> Result<(), EtdeError> {
    let e = |x: hdf5::Error| out_err(name, x);
    out.push(Node { path: path.to_string(), shape: vec![], data: None, attrs: attrs(g, name)? });
    let mut members = g.member_names().map_err(e)?;
    members.sort();
    for m in members {
        let child = if path.is_empty() { m.clone() } else { format!("{path}/{m}") };
        if let Ok(sub) = g.group(&m) {
            walk(&sub, &child, name, out)?;
        } else if let Ok(ds) = g.dataset(&m) {
            let data = read_data(&ds).map_err(e)?;
            out.push(Node { path: child, shape: ds.shape(), data: Some(data), attrs: attrs(&ds, name)? });
        }
    }
    Ok(())
}

fn read_data(ds: &hdf5::Dataset) -> hdf5::Result<Data> {
    Ok(match ds.dtype()?.to_descriptor()? {
        TypeDescriptor::Float(_) => Data::F64(ds.read_raw::<f64>()?),
        TypeDescriptor::Unsigned(IntSize::U1) | TypeDescriptor::Boolean => Data::U8(ds.read_raw::<u8>()?),
        TypeDescriptor::Unsigned(_) => Data::U64(ds.read_raw::<u64>()?),
        TypeDescriptor::Integer(_) => Data::I64(ds.read_raw::<i64>()?),
        TypeDescriptor::VarLenUnicode => {
            Data::Text(ds.read_raw::<VarLenUnicode>()?.iter().map(|s| s.as_str().to_string()).collect())
        }
        TypeDescriptor::VarLenAscii => {
            Data::Text(ds.read_raw::<VarLenAscii>()?.iter().map(|s| s.as_str().to_string()).collect())
        }
        other => {
            return Err(hdf5::Error::from(format!("a dataset of type {other}, which etde never writes")))
        }
    })
}

fn attrs(loc: &hdf5::Location, name: &Path) -> Result<Vec<(String, Attr)>, EtdeError> {
    let mut names = loc.attr_names().map_err(|x| out_err(name, x))?;
    names.sort();
    let mut out = Vec::new();
    for n in names.into_iter().filter(|n| !SCALE_ATTRS.contains(&n.as_str())) {
        let Ok(a) = loc.attr(&n) else { continue };
        let value = match a.dtype().and_then(|t| t.to_descriptor()) {
            Ok(TypeDescriptor::VarLenUnicode) => {
                a.read_scalar::<VarLenUnicode>().map(|s| Attr::Text(s.as_str().into()))
            }
            Ok(TypeDescriptor::VarLenAscii) => {
                a.read_scalar::<VarLenAscii>().map(|s| Attr::Text(s.as_str().into()))
            }
            Ok(TypeDescriptor::Unsigned(_)) => a.read_scalar::<u64>().map(Attr::U64),
            Ok(TypeDescriptor::Float(FloatSize::U8)) => a.read_scalar::<f64>().map(Attr::F64),
            _ => continue,
        };
        if let Ok(v) = value {
            out.push((n, v));
        }
    }
    Ok(out)
}
