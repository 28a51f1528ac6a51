//! `etde merge`: one file with the points table and every result stacked
//! along the sweep's dimensions, with coordinates as HDF5 dimension scales
//! (so `xarray.open_dataset(path, engine="h5netcdf", group=...)` sees named
//! dimensions). Missing and failed points are listed, stored in
//! `/points/status` (0 done, 1 failed, 2 missing) and NaN-filled.

use super::run::MANIFEST;
use super::store::{self, PointResult, Status};
use super::sweep::Sweep;
use crate::error::EtdeError;
use crate::output::{H5Writer, Item, ItemValue, Stored, Values};
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use toml::Value;

/// `/points/status` of a point without a result.
pub(crate) const STATUS_MISSING: u8 = 2;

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

/// Read a batch folder's manifest.
pub(crate) fn read_manifest(dir: &Path) -> Result<(String, Sweep), EtdeError> {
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

/// The merged file being written, with the sweep whose coordinates it
/// attaches to every dataset.
struct Writer<'a> {
    w: H5Writer,
    sweep: &'a Sweep,
    /// Per group: the paths of its copies of the sweep's dimension scales.
    scales: HashMap<String, Vec<String>>,
    /// Per (group, dimension, length): the index scale of a point's axis.
    trailing: HashMap<(String, String, usize), String>,
}

impl Writer<'_> {
    /// The sweep's coordinates in group `gpath` (written once per group).
    fn scales_in(&mut self, gpath: &str) -> Result<Vec<String>, EtdeError> {
        if let Some(s) = self.scales.get(gpath) {
            return Ok(s.clone());
        }
        let mut out = Vec::new();
        for dim in self.sweep.dims() {
            let mut first: Option<String> = None;
            for &a in &dim.axes {
                let axis = &self.sweep.axes()[a];
                let path = format!("{gpath}/{}", axis.key);
                let n = [axis.values.len()];
                match coord(&axis.values) {
                    Coord::Int(v) => self.w.dataset(&path, Values::I64(&v), &n)?,
                    Coord::Float(v) => {
                        self.w.dataset(&path, Values::F64(&v), &n)?;
                        if v.iter().any(|x| !x.is_finite()) {
                            self.w.dataset_attr(&path, "non_finite", "as given in the sweep (inf or nan)")?;
                        }
                    }
                    Coord::Text(v) => self.w.dataset(&path, Values::Text(&v), &n)?,
                }
                self.w.dataset_attr(&path, "units", "as in the job")?;
                self.w.dataset_attr(
                    &path,
                    "description",
                    &format!("sweep axis: the values of the job key `{}`", axis.key),
                )?;
                match &first {
                    None => {
                        self.w.set_scale(&path, &axis.key)?;
                        first = Some(path);
                    }
                    Some(scale) => self.w.attach_scale(&path, scale, 0)?,
                }
            }
            if let Some(f) = first {
                out.push(f);
            }
        }
        self.scales.insert(gpath.to_string(), out.clone());
        Ok(out)
    }

    /// The index scale of a point's axis `dim` of length `len` in `gpath`
    /// (one per name and length, shared by the group's results; named
    /// `<dim>_index` where a result of the group holds that name's
    /// values per point, `<dim>_len<len>` beside a scale of another length).
    fn trailing_scale(
        &mut self,
        gpath: &str,
        dim: &str,
        len: usize,
        order: &[String],
    ) -> Result<String, EtdeError> {
        let key = (gpath.to_string(), dim.to_string(), len);
        if let Some(p) = self.trailing.get(&key) {
            return Ok(p.clone());
        }
        let group = gpath.strip_prefix("results").unwrap_or(gpath).trim_start_matches('/');
        let is_result = |n: &str| {
            let p = if group.is_empty() { n.to_string() } else { format!("{group}/{n}") };
            order.contains(&p)
        };
        let other_len = self.trailing.keys().any(|(g, d, _)| g == gpath && d == dim);
        let mut name = if other_len { format!("{dim}_len{len}") } else { dim.to_string() };
        let spec = crate::output::schema::dimension(dim).filter(|d| d.first.is_some());
        if is_result(&name) || spec.is_none() && !dim.contains("_dim") {
            name = format!("{name}_index");
        }
        let path = format!("{gpath}/{name}");
        let first = spec.and_then(|d| d.first).unwrap_or(0);
        let idx: Vec<u64> = (first..first + len as u64).collect();
        self.w.dataset(&path, Values::U64(&idx), &[len])?;
        let (units, description) = match spec {
            Some(d) => (d.units.to_string(), d.description.to_string()),
            None => (
                "".to_string(),
                format!("index along the axis `{dim}` (its values per point: see the result of that name)"),
            ),
        };
        self.w.dataset_attr(&path, "units", &units)?;
        self.w.dataset_attr(&path, "description", &description)?;
        self.w.set_scale(&path, &name)?;
        self.trailing.insert(key, path.clone());
        Ok(path)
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
    fn attach_sweep(&mut self, gpath: &str, ds: &str) -> Result<(), EtdeError> {
        let scales = self.scales_in(gpath)?;
        for (k, s) in scales.iter().enumerate() {
            self.w.attach_scale(ds, s, k)?;
        }
        let aux = self.aux_coords();
        if !aux.is_empty() {
            self.w.dataset_attr(ds, "coordinates", &aux)?;
        }
        Ok(())
    }

    /// A dataset of the points table (`/points/<name>`, one value per
    /// point along the sweep's dimensions).
    fn points_column(
        &mut self,
        name: &str,
        values: Values<'_>,
        units: &str,
        d: &str,
    ) -> Result<(), EtdeError> {
        let path = format!("points/{name}");
        self.w.dataset(&path, values, &self.sweep.shape())?;
        self.w.dataset_attr(&path, "units", units)?;
        self.w.dataset_attr(&path, "description", d)?;
        if matches!(values, Values::F64(v) if v.iter().any(|x| !x.is_finite())) {
            self.w.dataset_attr(&path, "non_finite", "NaN: a point with no record (missing)")?;
        }
        self.attach_sweep("points", &path)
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

/// Result paths in first-seen order, each with its first item, largest
/// shape and whether points differ in shape.
type Layout = (Vec<String>, HashMap<String, (Item, Vec<usize>, bool)>);

/// The results' paths over the done points `recs`.
fn layout(recs: &[Option<&PointResult>], dest: &Path) -> Result<Layout, EtdeError> {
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
    Ok((order, info))
}

/// The root attribute `conventions` of a merged file.
const CONVENTIONS: &str = "results stacked along the sweep's dimensions (in /sweep, as HDF5 dimension scales, copied into each group), \
     then each result's own axes; float64 (integers and booleans widened, exact below 2^53); \
     NaN (text: empty) where a point failed, is missing (/points/status 1, 2), did not record the result or is \
     shorter than the longest point; a result that some done points did not record has a mask \
     <name>_present beside it (1: the point recorded it), named in its `present` attribute";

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
    let mut w = Writer {
        w: H5Writer::create_bare(tmp, dest)?,
        sweep: &sweep,
        scales: HashMap::new(),
        trailing: HashMap::new(),
    };
    w.w.root_attr("etde_version", env!("CARGO_PKG_VERSION"))?;
    w.w.root_attr("command", "merge")?;
    w.w.root_attr("batch_command", sweep.command().name())?;
    w.w.root_attr("sweep_toml", &manifest)?;
    w.w.root_attr("conventions", CONVENTIONS)?;
    w.scales_in("sweep")?;
    write_points_table(&mut w, &points, &recs)?;
    write_results(&mut w, &recs, dest)?;
    w.w.close()?;
    Ok(report)
}

/// `/points`: id, job, error, status, done, wall_s, index.
fn write_points_table(
    w: &mut Writer<'_>,
    points: &[crate::batch::Point],
    recs: &[Option<&PointResult>],
) -> Result<(), EtdeError> {
    let ids: Vec<String> = points.iter().map(|p| p.id.clone()).collect();
    w.points_column(
        "id",
        Values::Text(&ids),
        "",
        "stable id: SHA-256 (first 128 bits) of the command and the resolved job text",
    )?;
    let jobs: Vec<String> = points.iter().map(|p| p.text.clone()).collect();
    w.points_column("job", Values::Text(&jobs), "", "the point's resolved job (TOML, keys sorted)")?;
    let errors: Vec<String> = recs
        .iter()
        .map(|r| r.map_or("missing: no result in the folder", |r| r.error.as_str()).to_string())
        .collect();
    w.points_column("error", Values::Text(&errors), "", "error text of a failed point (empty when done)")?;
    let status: Vec<u8> = recs.iter().map(|r| r.map_or(STATUS_MISSING, |r| r.status as u8)).collect();
    let done: Vec<u8> = status.iter().map(|&s| u8::from(s == 0)).collect();
    let wall: Vec<f64> = recs.iter().map(|r| r.map_or(f64::NAN, |r| r.wall_s)).collect();
    let index: Vec<u64> = (0..points.len() as u64).collect();
    w.points_column("status", Values::U8(&status), "", "0 done, 1 failed, 2 missing")?;
    w.points_column("done", Values::U8(&done), "", "mask: 1 where the point has results")?;
    w.points_column("wall_s", Values::F64(&wall), "s", "wall-clock time of the point (NaN: missing)")?;
    w.points_column(
        "index",
        Values::U64(&index),
        "",
        "row-major index of the point (the order of `etde batch --list`)",
    )
}

/// `/results/…`: every recorded path stacked along the sweep.
fn write_results(w: &mut Writer<'_>, recs: &[Option<&PointResult>], dest: &Path) -> Result<(), EtdeError> {
    let (order, info) = layout(recs, dest)?;
    // Each done point's items by path.
    let by_path: Vec<HashMap<&str, &Item>> = recs
        .iter()
        .map(|r| match r {
            Some(r) if r.status == Status::Done => r.items.iter().map(|i| (i.path.as_str(), i)).collect(),
            _ => HashMap::new(),
        })
        .collect();
    let done_mask: Vec<u8> =
        recs.iter().map(|r| u8::from(matches!(r, Some(r) if r.status == Status::Done))).collect();
    for path in &order {
        let (proto, full, ragged) = &info[path];
        let (gpath, name) = match path.rsplit_once('/') {
            Some((g, n)) => (format!("results/{g}"), n.to_string()),
            None => ("results".to_string(), path.clone()),
        };
        let ds = format!("{gpath}/{name}");
        let non_finite = write_result(w, &ds, proto, full, &by_path)?;
        w.w.dataset_attr(&ds, "units", &proto.units)?;
        w.w.dataset_attr(&ds, "description", &proto.description)?;
        if non_finite {
            // A point's own NaN/inf keeps its meaning; the merge adds its
            // NaN where a point has no value.
            let fill =
                "NaN where a point has no value (failed or missing: see /points/done; a ragged result: \
                        beyond the point's extent)";
            let meaning = match crate::output::schema::non_finite_meaning(path) {
                Some(m) => format!("{m}; {fill}"),
                None => fill.to_string(),
            };
            w.w.dataset_attr(&ds, "non_finite", &meaning)?;
        }
        // Which points recorded it: /points/done, or its own mask where
        // some done points did not (a result written only in some cases).
        let present: Vec<u8> = by_path.iter().map(|m| u8::from(m.contains_key(path.as_str()))).collect();
        if present == done_mask {
            w.w.dataset_attr(&ds, "present", "where /points/done = 1 (every done point recorded it)")?;
        } else {
            write_mask(w, &gpath, &name, &order, &present)?;
        }
        if *ragged {
            w.w.dataset_attr(
                &ds,
                "padded",
                "points differ in this result's shape: NaN beyond each point's own extent",
            )?;
        }
        w.attach_sweep(&gpath, &ds)?;
        let lead = w.sweep.shape().len();
        let own = w.sweep.command().registered().spec().datasets;
        let names = crate::output::dims_in(own, path, &proto.units, &proto.description, full.len());
        for (j, (&len, dim)) in full.iter().zip(&names).enumerate() {
            let scale = w.trailing_scale(&gpath, dim, len, &order)?;
            w.w.attach_scale(&ds, &scale, lead + j)?;
        }
    }
    Ok(())
}

/// One result's values along the sweep (NaN or empty where a point has
/// none); whether a value written is not finite.
fn write_result(
    w: &Writer<'_>,
    ds: &str,
    proto: &Item,
    full: &[usize],
    by_path: &[HashMap<&str, &Item>],
) -> Result<bool, EtdeError> {
    let path = proto.path.as_str();
    let dims = w.sweep.shape();
    match &proto.value {
        ItemValue::Text(_) => {
            let v: Vec<String> = by_path
                .iter()
                .map(|m| match m.get(path).map(|i| &i.value) {
                    Some(ItemValue::Text(s)) => s.clone(),
                    _ => String::new(),
                })
                .collect();
            w.w.dataset(ds, Values::Text(&v), &dims).map(|()| false)
        }
        ItemValue::Numbers { .. } => {
            let per: usize = full.iter().product();
            let mut data = vec![f64::NAN; by_path.len() * per];
            for (k, m) in by_path.iter().enumerate() {
                if let Some(ItemValue::Numbers { shape, data: d, .. }) = m.get(path).map(|i| &i.value) {
                    place(&mut data[k * per..(k + 1) * per], full, d, shape);
                }
            }
            let shape: Vec<usize> = dims.iter().chain(full).copied().collect();
            let stored = match &proto.value {
                ItemValue::Numbers { stored, .. } => *stored,
                ItemValue::Text(_) => Stored::F64,
            };
            // Integers and flags keep their type where every point has
            // every value; a NaN fill (a failed point, a ragged result)
            // needs float64, which the attribute `stored_as` explains.
            let whole = data.iter().all(|x| x.is_finite());
            match stored {
                Stored::U8 if whole => {
                    let v: Vec<u8> = data.iter().map(|&x| x as u8).collect();
                    w.w.dataset(ds, Values::U8(&v), &shape)?;
                }
                Stored::U64 if whole => {
                    let v: Vec<u64> = data.iter().map(|&x| x as u64).collect();
                    w.w.dataset(ds, Values::U64(&v), &shape)?;
                }
                Stored::I64 if whole => {
                    let v: Vec<i64> = data.iter().map(|&x| x as i64).collect();
                    w.w.dataset(ds, Values::I64(&v), &shape)?;
                }
                Stored::F64 => w.w.dataset(ds, Values::F64(&data), &shape)?,
                other => {
                    w.w.dataset(ds, Values::F64(&data), &shape)?;
                    w.w.dataset_attr(
                        ds,
                        "stored_as",
                        &format!(
                            "float64 here ({} in each point's own file): NaN marks where a point has no value",
                            other.name()
                        ),
                    )?;
                }
            }
            Ok(!whole)
        }
    }
}

/// The mask `<name>_present` of a result that only some done points
/// recorded.
fn write_mask(
    w: &mut Writer<'_>,
    gpath: &str,
    name: &str,
    order: &[String],
    present: &[u8],
) -> Result<(), EtdeError> {
    let mut mname = format!("{name}_present");
    while order.iter().any(|o| o.rsplit('/').next() == Some(mname.as_str())) {
        mname.push('_');
    }
    let m = format!("{gpath}/{mname}");
    w.w.dataset(&m, Values::U8(present), &w.sweep.shape())?;
    w.w.dataset_attr(&m, "units", "1")?;
    w.w.dataset_attr(
        &m,
        "description",
        &format!(
            "mask: 1 where the point recorded `{name}` (done points record it only in some cases; \
             elsewhere `{name}` is NaN or empty)"
        ),
    )?;
    w.attach_sweep(gpath, &m)?;
    w.w.dataset_attr(
        &format!("{gpath}/{name}"),
        "present",
        &format!("where {mname} = 1 (not every done point records it)"),
    )
}
