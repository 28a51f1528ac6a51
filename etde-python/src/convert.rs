//! Python values to TOML (a job given as a dict, the values of
//! `overrides`) and an HDF5 tree ([`etde::output::Tree`]) to Python:
//! numpy arrays in the stored element type, strings as lists, attributes
//! as a dict.

use etde::output::{Attr, Data, Node, Tree};
use numpy::{PyArray1, PyArrayMethods};
use pyo3::exceptions::PyTypeError;
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyList, PyMapping, PySequence, PyString, PyTuple};
use toml::Value;

/// A Python value as a TOML value (`key` names it in the error).
pub(crate) fn to_toml(v: &Bound<'_, PyAny>, key: &str) -> PyResult<Value> {
    if v.is_instance_of::<PyBool>() {
        return Ok(Value::Boolean(v.extract()?));
    }
    if v.is_instance_of::<PyFloat>() {
        return Ok(Value::Float(v.extract()?));
    }
    if v.is_instance_of::<PyString>() {
        return Ok(Value::String(v.extract()?));
    }
    if let Ok(i) = v.extract::<i64>() {
        return Ok(Value::Integer(i));
    }
    if let Ok(x) = v.extract::<f64>() {
        return Ok(Value::Float(x));
    }
    if let Ok(d) = v.cast::<PyDict>() {
        return Ok(Value::Table(to_table(d.as_mapping(), key)?));
    }
    if let Ok(m) = v.cast::<PyMapping>() {
        return Ok(Value::Table(to_table(m, key)?));
    }
    // numpy arrays and other array-likes: their nested lists.
    let v = if v.hasattr("tolist")? { v.call_method0("tolist")? } else { v.clone() };
    if let Ok(s) = v.cast::<PySequence>() {
        let mut out = Vec::new();
        for (k, item) in s.try_iter()?.enumerate() {
            out.push(to_toml(&item?, &format!("{key}[{k}]"))?);
        }
        return Ok(Value::Array(out));
    }
    let ty = v.get_type().name()?.to_string();
    Err(PyTypeError::new_err(format!(
        "`{key}`: a {ty} has no TOML form (give a number, bool, string, list or dict)"
    )))
}

/// A mapping as a TOML table (`key`: where it sits, "" for a whole job).
pub(crate) fn to_table(m: &Bound<'_, PyMapping>, key: &str) -> PyResult<toml::Table> {
    let mut t = toml::Table::new();
    for item in m.items()?.try_iter()? {
        let pair = item?;
        let pair = pair.cast::<PyTuple>()?;
        let k: String = pair
            .get_item(0)?
            .extract()
            .map_err(|_| PyTypeError::new_err(format!("`{key}`: job keys are strings")))?;
        let path = if key.is_empty() { k.clone() } else { format!("{key}.{k}") };
        let value = pair.get_item(1)?;
        if value.is_none() {
            return Err(PyTypeError::new_err(format!(
                "`{path}` = None: TOML has no null (leave the key out)"
            )));
        }
        t.insert(k, to_toml(&value, &path)?);
    }
    Ok(t)
}

fn array<'py, T: numpy::Element>(py: Python<'py>, v: Vec<T>, shape: &[usize]) -> PyResult<Bound<'py, PyAny>> {
    let a = PyArray1::from_vec(py, v);
    Ok(a.reshape(shape.to_vec())?.into_any())
}

fn attr<'py>(py: Python<'py>, a: &Attr) -> PyResult<Bound<'py, PyAny>> {
    Ok(match a {
        Attr::Text(s) => PyString::new(py, s).into_any(),
        Attr::U64(u) => u.into_pyobject(py)?.into_any(),
        Attr::F64(x) => PyFloat::new(py, *x).into_any(),
        _ => py.None().into_bound(py),
    })
}

/// A node's values: a numpy array (its stored dtype and shape; strings
/// as an object array of `str`), or `None` for a group.
pub(crate) fn node_data<'py>(py: Python<'py>, n: &Node) -> PyResult<Bound<'py, PyAny>> {
    Ok(match &n.data {
        None => py.None().into_bound(py),
        Some(Data::F64(v)) => array(py, v.clone(), &n.shape)?,
        Some(Data::U64(v)) => array(py, v.clone(), &n.shape)?,
        Some(Data::I64(v)) => array(py, v.clone(), &n.shape)?,
        Some(Data::U8(v)) => array(py, v.clone(), &n.shape)?,
        Some(Data::Text(v)) => {
            let items: Vec<Py<PyAny>> = v.iter().map(|s| PyString::new(py, s).into_any().unbind()).collect();
            array(py, items, &n.shape)?
        }
        Some(_) => py.None().into_bound(py),
    })
}

fn node_attrs<'py>(py: Python<'py>, n: &Node) -> PyResult<Bound<'py, PyDict>> {
    let attrs = PyDict::new(py);
    for (k, a) in &n.attrs {
        attrs.set_item(k, attr(py, a)?)?;
    }
    Ok(attrs)
}

/// The tree as a list of `(path, data, attrs, dims)` (`data` as
/// [`node_data`]; `dims` the dimension names of a dataset's axes).
pub(crate) fn tree_to_py<'py>(py: Python<'py>, tree: &Tree) -> PyResult<Bound<'py, PyList>> {
    let out = PyList::empty(py);
    for n in &tree.nodes {
        out.append((n.path.as_str(), node_data(py, n)?, node_attrs(py, n)?, n.dims.clone()))?;
    }
    Ok(out)
}

/// The tree's index: `(path, is_dataset, attrs, dims)` per node, no values (a
/// run's arrays are made when first asked for).
pub(crate) fn tree_index<'py>(py: Python<'py>, tree: &Tree) -> PyResult<Bound<'py, PyList>> {
    let out = PyList::empty(py);
    for n in &tree.nodes {
        out.append((n.path.as_str(), n.data.is_some(), node_attrs(py, n)?, n.dims.clone()))?;
    }
    Ok(out)
}
