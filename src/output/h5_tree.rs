//! Every group, dataset and attribute of an etde HDF5 file, read back as
//! one flat list in path order ([`Tree`]): what `etde.open` and the
//! Python results hold. [`Tree::read`] reads a file; the writer's tree
//! backend ([`super::H5Writer::tree`], [`TreeSink`]) builds the same tree
//! from the writer's calls without a file (`tests/tree.rs` checks that the
//! two agree for every command).

use super::h5_common::{in_err, Values};
use crate::error::EtdeError;
use hdf5::types::{FloatSize, IntSize, TypeDescriptor, VarLenAscii, VarLenUnicode};
use std::collections::BTreeMap;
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
    /// A dataset's dimension names, one per axis (its HDF5 dimension
    /// scales; `""` for an axis with none; a scale's own name for a
    /// scale); empty for a scalar or a group.
    pub dims: Vec<String>,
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
        let file = hdf5::File::open(path).map_err(|e| in_err(path, e))?;
        Self::of_file(&file, path)
    }

    /// Read an open file (`name` for errors).
    fn of_file(file: &hdf5::File, name: &Path) -> Result<Self, EtdeError> {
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
    let e = |x: hdf5::Error| in_err(name, x);
    out.push(Node {
        path: path.to_string(),
        shape: vec![],
        data: None,
        attrs: attrs(g, name)?,
        dims: vec![],
    });
    let mut members = g.member_names().map_err(e)?;
    members.sort();
    for m in members {
        let child = if path.is_empty() { m.clone() } else { format!("{path}/{m}") };
        if let Ok(sub) = g.group(&m) {
            walk(&sub, &child, name, out)?;
        } else if let Ok(ds) = g.dataset(&m) {
            let data = read_data(&ds).map_err(e)?;
            let shape = ds.shape();
            let dims = super::dimscale::names(&ds, shape.len());
            out.push(Node { path: child, shape, data: Some(data), attrs: attrs(&ds, name)?, dims });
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
    let mut names = loc.attr_names().map_err(|x| in_err(name, x))?;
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

/// The tree backend of [`super::H5Writer`]: the nodes a file would hold,
/// keyed by their path's parts (so that the map's order is the file
/// walk's: depth first, names in order).
#[derive(Debug, Default)]
pub(super) struct TreeSink {
    nodes: BTreeMap<Vec<String>, Node>,
}

fn parts(path: &str) -> Vec<String> {
    path.split('/').filter(|p| !p.is_empty()).map(str::to_string).collect()
}

impl TreeSink {
    /// The group at `key` and its parents, created if needed.
    fn groups(&mut self, key: &[String]) -> Result<(), String> {
        for n in 0..=key.len() {
            let k = key[..n].to_vec();
            match self.nodes.get(&k) {
                Some(node) if node.data.is_some() => {
                    return Err(format!("`{}` is a dataset, not a group", k.join("/")))
                }
                Some(_) => {}
                None => {
                    let node =
                        Node { path: k.join("/"), shape: vec![], data: None, attrs: vec![], dims: vec![] };
                    self.nodes.insert(k, node);
                }
            }
        }
        Ok(())
    }

    /// Attribute `name` on the existing node `path` (`""`: the root).
    pub(super) fn attr(&mut self, path: &str, name: &str, value: Attr) -> Result<(), String> {
        let key = parts(path);
        if key.is_empty() {
            self.groups(&key)?;
        }
        let node = self.nodes.get_mut(&key).ok_or_else(|| format!("no dataset or group `{path}`"))?;
        if node.attrs.iter().any(|(n, _)| n == name) {
            return Err(format!("`{path}` already has the attribute `{name}`"));
        }
        node.attrs.push((name.to_string(), value));
        Ok(())
    }

    /// Attribute `name` on the group `group` (created if needed).
    pub(super) fn group_attr(&mut self, group: &str, name: &str, value: Attr) -> Result<(), String> {
        self.groups(&parts(group))?;
        self.attr(group, name, value)
    }

    /// A dataset (its parents created if needed).
    pub(super) fn dataset(&mut self, path: &str, values: Values<'_>, shape: &[usize]) -> Result<(), String> {
        let key = parts(path);
        let Some((_, parent)) = key.split_last() else { return Err("a dataset needs a name".into()) };
        self.groups(parent)?;
        if self.nodes.contains_key(&key) {
            return Err(format!("`{path}` exists already"));
        }
        let data = match values {
            Values::F64(v) => Data::F64(v.to_vec()),
            Values::U64(v) => Data::U64(v.to_vec()),
            Values::I64(v) => Data::I64(v.to_vec()),
            Values::U8(v) => Data::U8(v.to_vec()),
            // As the file stores text: NUL bytes as U+FFFD.
            Values::Text(v) => Data::Text(v.iter().map(|s| s.replace('\0', "\u{fffd}")).collect()),
        };
        let dims = vec![String::new(); shape.len()];
        let node = Node { path: key.join("/"), shape: shape.to_vec(), data: Some(data), attrs: vec![], dims };
        self.nodes.insert(key, node);
        Ok(())
    }

    /// Make the dataset `path` the scale `name` (its one axis is named so).
    pub(super) fn set_scale(&mut self, path: &str, name: &str) -> Result<(), String> {
        let node = self.nodes.get_mut(&parts(path)).ok_or_else(|| format!("no dataset `{path}`"))?;
        node.dims = vec![name.to_string()];
        Ok(())
    }

    /// Name axis `axis` of `path` by the scale `scale`.
    pub(super) fn attach_scale(&mut self, path: &str, scale: &str, axis: usize) -> Result<(), String> {
        let name = self
            .nodes
            .get(&parts(scale))
            .and_then(|s| s.dims.first().cloned())
            .filter(|n| !n.is_empty())
            .ok_or_else(|| format!("`{scale}` is not a dimension scale"))?;
        let node = self.nodes.get_mut(&parts(path)).ok_or_else(|| format!("no dataset `{path}`"))?;
        let slot = node.dims.get_mut(axis).ok_or_else(|| format!("`{path}` has no axis {axis}"))?;
        *slot = name;
        Ok(())
    }

    /// The tree, attributes in name order (as [`Tree::read`] gives them).
    pub(super) fn finish(self) -> Tree {
        let mut nodes: Vec<Node> = self.nodes.into_values().collect();
        for n in &mut nodes {
            n.attrs.sort_by(|a, b| a.0.cmp(&b.0));
        }
        Tree { nodes }
    }
}
