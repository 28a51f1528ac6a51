//! `etde merge`: one file with the points table and every result stacked
//! along the sweep's dimensions, with coordinates as HDF5 dimension scales
//! (so `xarray.open_dataset(path, engine="h5netcdf", group=...)` sees named
//! dimensions). Missing and failed points are listed, stored in
//! `/points/status` (0 done, 1 failed, 2 missing) and NaN-filled.

use super::dimscale;
use super::run::MANIFEST;
use super::store::{self, PointResult, Status};
use super::sweep::Sweep;
use crate::error::EtdeError;
use crate::output::{Item, ItemValue};
use hdf5::types::VarLenUnicode;
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use toml::Value;

/// `/points/status` of a point without a result.
pub const STATUS_MISSING: u8 = 2;

/// What a merge found.
#[derive(Debug, Clone, Default)]
pub struct MergeReport {
    /// Points in the sweep.
    pub total: usize,
    /// Points with results.
    pub done: usize,
    /// Failed points: (index, coordinates in words, error).
    pub failed: Vec<(usize, String, String)>,
    /// Points without any record: (index, coordinates in words).
    pub missing: Vec<(usize, String)>,
    /// Records in the folder whose id is not a point of the sweep (an
    /// earlier, different sweep): not merged.
    pub extra: usize,
    /// Part files that could not be read, with why.
    pub unreadable: Vec<(PathBuf, String)>,
}

fn err(path: &Path, e: impl std::fmt::Display) -> EtdeError {
    EtdeError::Output { path: path.display().to_string(), msg: e.to_string() }
}

fn vlu(s: &str) -> VarLenUnicode {
    s.replace('\0', "\u{fffd}").parse::<VarLenUnicode>().unwrap_or_default()
}

/// Read a batch folder's manifest.
pub fn read_manifest(dir: &Path) -> Result<(String, Sweep), EtdeError> {
    let path = dir.join(MANIFEST);
    if !dir.is_dir() {
        return Err(crate::error::invalid(
            "DIR",
            dir.display(),
            "a batch folder (written by `etde batch -o DIR`)",
        ));
    }
    let text = std::fs::read_to_string(&path).map_err(|e| {
        crate::error::invalid(
            "DIR",
            format!("{} ({}: {e})", dir.display(), path.display()),
            "a batch folder with its sweep.toml (written by `etde batch -o DIR`)",
        )
    })?;
    let sweep = Sweep::parse(&text, None)?;
    Ok((text, sweep))
}

/// The coordinate values of an axis: integers, numbers, or text.
enum Coord {
    Int(Vec<i64>),
    Float(Vec<f64>),
    Text(Vec<String>),
}

fn coord(values: &[Value]) -> Coord {
    if values.iter().all(|v| matches!(v, Value::Integer(_))) {
        return Coord::Int(values.iter().map(|v| v.as_integer().unwrap_or(0)).collect());
    }
    if values.iter().all(|v| matches!(v, Value::Integer(_) | Value::Float(_))) {
        return Coord::Float(
            values
                .iter()
                .map(|v| v.as_float().or(v.as_integer().map(|i| i as f64)).unwrap_or(f64::NAN))
                .collect(),
        );
    }
    Coord::Text(
        values
            .iter()
            .map(|v| match v {
                Value::String(s) => s.clone(),
                other => other.to_string(),
            })
            .collect(),
    )
}

struct Writer<'a> {
    file: hdf5::File,
    dest: &'a Path,
    sweep: &'a Sweep,
    /// Per group: its copies of the sweep's dimension scales.
    scales: HashMap<String, Vec<hdf5::Dataset>>,
}

impl Writer<'_> {
    fn e(&self, x: impl std::fmt::Display) -> EtdeError {
        err(self.dest, x)
    }

    fn group(&self, path: &str) -> Result<hdf5::Group, EtdeError> {
        let mut g: hdf5::Group = (*self.file).clone();
        for p in path.split('/').filter(|p| !p.is_empty()) {
            g = match g.group(p) {
                Ok(sub) => sub,
                Err(_) => g.create_group(p).map_err(|x| self.e(x))?,
            };
        }
        Ok(g)
    }

    fn str_attr(&self, obj: &hdf5::Location, k: &str, v: &str) -> Result<(), EtdeError> {
        obj.new_attr::<VarLenUnicode>()
            .shape(())
            .create(k)
            .and_then(|a| a.write_scalar(&vlu(v)))
            .map_err(|x| self.e(x))
    }

    fn annotate(&self, ds: &hdf5::Dataset, units: &str, description: &str) -> Result<(), EtdeError> {
        self.str_attr(ds, "units", units)?;
        self.str_attr(ds, "description", description)
    }

    /// The sweep's coordinates in group `g` (written once per group).
    fn scales_in(&mut self, gpath: &str) -> Result<Vec<hdf5::Dataset>, EtdeError> {
        if let Some(s) = self.scales.get(gpath) {
            return Ok(s.clone());
        }
        let g = self.group(gpath)?;
        let mut out = Vec::new();
        for dim in self.sweep.dims() {
            let mut first: Option<hdf5::Dataset> = None;
            for &a in &dim.axes {
                let axis = &self.sweep.axes()[a];
                let b = g.new_dataset_builder();
                let ds = match coord(&axis.values) {
                    Coord::Int(v) => b.with_data(&v).create(axis.key.as_str()),
                    Coord::Float(v) => b.with_data(&v).create(axis.key.as_str()),
                    Coord::Text(v) => {
                        let v: Vec<VarLenUnicode> = v.iter().map(|s| vlu(s)).collect();
                        b.with_data(&v).create(axis.key.as_str())
                    }
                }
                .map_err(|x| self.e(x))?;
                self.annotate(
                    &ds,
                    "as in the job",
                    &format!("sweep axis: the values of the job key `{}`", axis.key),
                )?;
                match &first {
                    None => {
                        dimscale::set_scale(&ds, &axis.key)?;
                        first = Some(ds);
                    }
                    Some(scale) => {
                        dimscale::attach(&ds, scale, 0)?;
                    }
                }
            }
            if let Some(f) = first {
                out.push(f);
            }
        }
        self.scales.insert(gpath.to_string(), out.clone());
        Ok(out)
    }

    /// Auxiliary coordinates (zip partners) for the `coordinates` attribute.
    fn aux_coords(&self) -> String {
        let mut v = Vec::new();
        for d in self.sweep.dims() {
            for &a in d.axes.iter().skip(1) {
                v.push(self.sweep.axes()[a].key.clone());
            }
        }
        v.join(" ")
    }

    /// Attach the sweep's scales of `gpath` to the first axes of `ds`.
    fn attach_sweep(&mut self, gpath: &str, ds: &hdf5::Dataset) -> Result<(), EtdeError> {
        let scales = self.scales_in(gpath)?;
        for (k, s) in scales.iter().enumerate() {
            dimscale::attach(ds, s, k)?;
        }
        let aux = self.aux_coords();
        if !aux.is_empty() {
            self.str_attr(ds, "coordinates", &aux)?;
        }
        Ok(())
    }
}

/// Shape of a recorded item.
fn item_shape(it: &Item) -> Vec<usize> {
    match &it.value {
        ItemValue::Numbers { shape, .. } => shape.clone(),
        ItemValue::Text(_) => vec![],
    }
}

/// Copy `data` of shape `shape` into `out` (of shape `full`, row-major),
/// leaving the rest as it is (NaN).
fn place(out: &mut [f64], full: &[usize], data: &[f64], shape: &[usize]) {
    if shape == full {
        out[..data.len()].copy_from_slice(data);
        return;
    }
    let mut idx = vec![0usize; shape.len()];
    for &x in data {
        let mut off = 0;
        for (k, &i) in idx.iter().enumerate() {
            off = off * full[k] + i;
        }
        out[off] = x;
        for k in (0..shape.len()).rev() {
            idx[k] += 1;
            if idx[k] < shape[k] {
                break;
            }
            idx[k] = 0;
        }
    }
}

/// Merge the batch folder `dir` into the HDF5 file `tmp` (renamed to
/// `dest` by the caller).
pub fn merge(dir: &Path, tmp: &Path, dest: &Path) -> Result<MergeReport, EtdeError> {
    let (manifest, sweep) = read_manifest(dir)?;
    let points = sweep.points()?;
    let (held, unreadable) = store::read_folder(dir, true, &|| false)?.unwrap_or_default();
    let mut report = MergeReport { total: points.len(), unreadable, ..Default::default() };
    let ids: std::collections::HashSet<&str> = points.iter().map(|p| p.id.as_str()).collect();
    report.extra = held.keys().filter(|k| !ids.contains(k.as_str())).count();
    let recs: Vec<Option<&PointResult>> = points.iter().map(|p| held.get(&p.id)).collect();
    for (p, r) in points.iter().zip(&recs) {
        match r {
            Some(r) if r.status == Status::Done => report.done += 1,
            Some(r) => report.failed.push((p.index, sweep.describe(&p.coords), r.error.clone())),
            None => report.missing.push((p.index, sweep.describe(&p.coords))),
        }
    }
    // Result paths in first-seen order, with their largest shape.
    let mut order: Vec<String> = Vec::new();
    let mut info: HashMap<String, (Item, Vec<usize>, bool)> = HashMap::new();
    for r in recs.iter().flatten().filter(|r| r.status == Status::Done) {
        for it in &r.items {
            let shape = item_shape(it);
            match info.get_mut(&it.path) {
                None => {
                    order.push(it.path.clone());
                    info.insert(it.path.clone(), (it.clone(), shape, false));
                }
                Some((proto, max, ragged)) => {
                    if shape.len() != max.len()
                        || matches!(proto.value, ItemValue::Text(_)) != matches!(it.value, ItemValue::Text(_))
                    {
                        return Err(err(
                            dest,
                            format!("`{}` changes its number of axes or its kind between points", it.path),
                        ));
                    }
                    if shape != *max {
                        *ragged = true;
                        for (m, s) in max.iter_mut().zip(&shape) {
                            *m = (*m).max(*s);
                        }
                    }
                }
            }
        }
    }
    // Each done point's items by path.
    let by_path: Vec<HashMap<&str, &Item>> = recs
        .iter()
        .map(|r| match r {
            Some(r) if r.status == Status::Done => r.items.iter().map(|i| (i.path.as_str(), i)).collect(),
            _ => HashMap::new(),
        })
        .collect();
    let file = hdf5::File::create(tmp).map_err(|e| err(dest, e))?;
    let mut w = Writer { file, dest, sweep: &sweep, scales: HashMap::new() };
    let root: hdf5::Location = (**w.file).clone();
    w.str_attr(&root, "etde_version", env!("CARGO_PKG_VERSION"))?;
    w.str_attr(&root, "command", "merge")?;
    w.str_attr(&root, "batch_command", sweep.command().name())?;
    w.str_attr(&root, "sweep_toml", &manifest)?;
    w.str_attr(
        &root,
        "conventions",
        "results stacked along the sweep's dimensions (in /sweep, as HDF5 dimension scales, copied into each group), \
         then each result's own axes; float64 (integers and booleans widened, exact below 2^53); \
         NaN (text: empty) where a point failed, is missing (/points/status 1, 2), did not record the result or is \
         shorter than the longest point; a result that some done points did not record has a mask \
         <name>_present beside it (1: the point recorded it), named in its `present` attribute",
    )?;
    w.scales_in("sweep")?;
    let dims = sweep.shape();
    let n = points.len();
    let sh = |extra: &[usize]| -> Vec<usize> { dims.iter().chain(extra).copied().collect() };
    // The points table.
    {
        let put_str = |w: &mut Writer, name: &str, v: Vec<VarLenUnicode>, d: &str| -> Result<(), EtdeError> {
            let arr = ndarray::ArrayD::from_shape_vec(ndarray::IxDyn(&sh(&[])), v).map_err(|x| w.e(x))?;
            let ds =
                w.group("points")?.new_dataset_builder().with_data(&arr).create(name).map_err(|x| w.e(x))?;
            w.annotate(&ds, "", d)?;
            w.attach_sweep("points", &ds)
        };
        put_str(
            &mut w,
            "id",
            points.iter().map(|p| vlu(&p.id)).collect(),
            "stable id: SHA-256 (first 128 bits) of the command and the resolved job text",
        )?;
        put_str(
            &mut w,
            "job",
            points.iter().map(|p| vlu(&p.text)).collect(),
            "the point's resolved job (TOML, keys sorted)",
        )?;
        put_str(
            &mut w,
            "error",
            recs.iter()
                .map(|r| vlu(r.map_or("missing: no result in the folder", |r| r.error.as_str())))
                .collect(),
            "error text of a failed point (empty when done)",
        )?;
        let status: Vec<u8> = recs.iter().map(|r| r.map_or(STATUS_MISSING, |r| r.status as u8)).collect();
        let done: Vec<u8> = status.iter().map(|&s| u8::from(s == 0)).collect();
        let wall: Vec<f64> = recs.iter().map(|r| r.map_or(f64::NAN, |r| r.wall_s)).collect();
        let index: Vec<u64> = (0..n as u64).collect();
        for (name, data, units, d) in [
            ("status", &status, "", "0 done, 1 failed, 2 missing"),
            ("done", &done, "", "mask: 1 where the point has results"),
        ] {
            let arr = ndarray::ArrayD::from_shape_vec(ndarray::IxDyn(&sh(&[])), data.clone())
                .map_err(|x| w.e(x))?;
            let ds =
                w.group("points")?.new_dataset_builder().with_data(&arr).create(name).map_err(|x| w.e(x))?;
            w.annotate(&ds, units, d)?;
            w.attach_sweep("points", &ds)?;
        }
        let arr = ndarray::ArrayD::from_shape_vec(ndarray::IxDyn(&sh(&[])), wall).map_err(|x| w.e(x))?;
        let ds =
            w.group("points")?.new_dataset_builder().with_data(&arr).create("wall_s").map_err(|x| w.e(x))?;
        w.annotate(&ds, "s", "wall-clock time of the point (NaN: missing)")?;
        w.attach_sweep("points", &ds)?;
        let arr = ndarray::ArrayD::from_shape_vec(ndarray::IxDyn(&sh(&[])), index).map_err(|x| w.e(x))?;
        let ds =
            w.group("points")?.new_dataset_builder().with_data(&arr).create("index").map_err(|x| w.e(x))?;
        w.annotate(&ds, "", "row-major index of the point (the order of `etde batch --list`)")?;
        w.attach_sweep("points", &ds)?;
    }
    // The results.
    for path in &order {
        let (proto, full, ragged) = &info[path];
        let (gpath, name) = match path.rsplit_once('/') {
            Some((g, n)) => (format!("results/{g}"), n.to_string()),
            None => ("results".to_string(), path.clone()),
        };
        let g = w.group(&gpath)?;
        let ds = match &proto.value {
            ItemValue::Text(_) => {
                let v: Vec<VarLenUnicode> = by_path
                    .iter()
                    .map(|m| {
                        m.get(path.as_str()).map_or_else(VarLenUnicode::default, |i| match &i.value {
                            ItemValue::Text(s) => vlu(s),
                            ItemValue::Numbers { .. } => VarLenUnicode::default(),
                        })
                    })
                    .collect();
                let arr = ndarray::ArrayD::from_shape_vec(ndarray::IxDyn(&sh(&[])), v).map_err(|x| w.e(x))?;
                g.new_dataset_builder().with_data(&arr).create(name.as_str()).map_err(|x| w.e(x))?
            }
            ItemValue::Numbers { .. } => {
                let per: usize = full.iter().product();
                let mut data = vec![f64::NAN; n * per];
                for (k, r) in recs.iter().enumerate() {
                    let Some(it) = r
                        .filter(|r| r.status == Status::Done)
                        .and_then(|r| r.items.iter().find(|i| &i.path == path))
                    else {
                        continue;
                    };
                    if let ItemValue::Numbers { shape, data: d } = &it.value {
                        place(&mut data[k * per..(k + 1) * per], full, d, shape);
                    }
                }
                let arr =
                    ndarray::ArrayD::from_shape_vec(ndarray::IxDyn(&sh(full)), data).map_err(|x| w.e(x))?;
                g.new_dataset_builder().with_data(&arr).create(name.as_str()).map_err(|x| w.e(x))?
            }
        };
        w.annotate(&ds, &proto.units, &proto.description)?;
        // Which points recorded it: /points/done, or its own mask where
        // some done points did not (a result written only in some cases).
        let present: Vec<u8> = by_path.iter().map(|m| u8::from(m.contains_key(path.as_str()))).collect();
        let done_mask: Vec<u8> =
            recs.iter().map(|r| u8::from(matches!(r, Some(r) if r.status == Status::Done))).collect();
        if present == done_mask {
            w.str_attr(&ds, "present", "where /points/done = 1 (every done point recorded it)")?;
        } else {
            let mut mname = format!("{name}_present");
            while order.iter().any(|o| o.rsplit('/').next() == Some(mname.as_str())) {
                mname.push('_');
            }
            let arr =
                ndarray::ArrayD::from_shape_vec(ndarray::IxDyn(&sh(&[])), present).map_err(|x| w.e(x))?;
            let m = g.new_dataset_builder().with_data(&arr).create(mname.as_str()).map_err(|x| w.e(x))?;
            w.annotate(
                &m,
                "1",
                &format!(
                    "mask: 1 where the point recorded `{name}` (done points record it only in some cases; \
                     elsewhere `{name}` is NaN or empty)"
                ),
            )?;
            w.attach_sweep(&gpath, &m)?;
            w.str_attr(&ds, "present", &format!("where {mname} = 1 (not every done point records it)"))?;
        }
        if *ragged {
            w.str_attr(
                &ds,
                "padded",
                "points differ in this result's shape: NaN beyond each point's own extent",
            )?;
        }
        w.attach_sweep(&gpath, &ds)?;
        for (j, &len) in full.iter().enumerate() {
            let sname = format!("{name}_dim{j}");
            let idx: Vec<u64> = (0..len as u64).collect();
            let s = g.new_dataset_builder().with_data(&idx).create(sname.as_str()).map_err(|x| w.e(x))?;
            w.annotate(&s, "", &format!("index along axis {j} of `{name}` (see its description)"))?;
            dimscale::set_scale(&s, &sname)?;
            dimscale::attach(&ds, &s, dims.len() + j)?;
        }
    }
    w.file.close().map_err(|e| err(dest, e))?;
    Ok(report)
}
