//! Result files of a batch folder: each holds the results of up to
//! `points_per_file` points, written under a temporary name and renamed
//! when complete (a killed run leaves whole files or none).
//!
//! Layout of one `part-*.h5`: `/points/{id, status, error, wall_s, job}`
//! (one row per point), `/data_index` (the recorded dataset paths, in
//! first-written order) and per path `/data/<path>/{present, shape, values}`
//! (numbers, concatenated in row order; stored as float64, the type the
//! command wrote in the group attribute `dtype` where it is not float64)
//! or `/data/<path>/{present, text}`.
//!
//! `/points/digest` holds one SHA-256 per point over its row of `/points`
//! (id, status, error, job, wall_s) and every dataset it recorded (path,
//! shape, the stored type where not float64, the values' bits, texts), in
//! path order: a part file whose bytes
//! changed after it was written (a bad disk, a stray write) is refused by
//! `etde merge` and by a resuming `etde batch`, naming the file and the
//! point (`read_part`). Part files of earlier versions have no digest and
//! are read unchecked.

use crate::error::EtdeError;
use crate::output::{files, H5Reader, H5Writer, Item, ItemValue, Stored, TempFile, TempStyle, Values};
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// How a point ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Status {
    /// Ran and stored its results.
    Done = 0,
    /// Failed; its error text is stored.
    Failed = 1,
}

/// One point's stored outcome.
#[derive(Debug, Clone)]
pub struct PointResult {
    /// The point's id.
    pub id: String,
    /// Done or failed.
    pub status: Status,
    /// The error text of a failed point (empty when done).
    pub error: String,
    /// Wall-clock seconds the point took.
    pub wall_s: f64,
    /// The resolved job text.
    pub job: String,
    /// The datasets the command wrote.
    pub items: Vec<Item>,
}

fn err(path: &Path, e: impl std::fmt::Display) -> EtdeError {
    EtdeError::Output { path: path.display().to_string(), msg: e.to_string() }
}

/// This machine's short host name (letters, digits and `-` only).
pub(crate) fn host() -> String {
    files::host()
}

/// The suffix of this process's temporaries (`.tmp-<host>-<pid>`).
pub(crate) fn tmp_suffix() -> String {
    files::tmp_suffix()
}

/// Remove temporaries left in `dir` by killed runs of this host (their
/// process is gone); other hosts' temporaries are left alone.
pub(crate) fn remove_stale_temps(dir: &Path) {
    files::remove_stale_temps(dir)
}

/// Write `text` to `dest` through a temporary beside it.
pub(crate) fn write_atomic(dest: &Path, text: &str) -> Result<(), EtdeError> {
    files::write_atomic(dest, text)
}

fn clean(s: &str) -> String {
    s.replace('\0', "\u{fffd}")
}

/// The digest of one point's record: its row of `/points` (with the
/// status byte as stored) and its datasets in path order, each field
/// length-prefixed. Texts as stored (NUL bytes replaced).
fn digest(id: &str, status: u8, error: &str, job: &str, wall_s: f64, items: &[Item]) -> String {
    use sha2::{Digest, Sha256};
    let mut h = Sha256::new();
    let mut put = |b: &[u8]| {
        h.update((b.len() as u64).to_le_bytes());
        h.update(b);
    };
    put(b"etde-part-point-v1");
    put(clean(id).as_bytes());
    put(&[status]);
    put(clean(error).as_bytes());
    put(clean(job).as_bytes());
    put(&wall_s.to_bits().to_le_bytes());
    let mut sorted: Vec<&Item> = items.iter().collect();
    sorted.sort_by(|a, b| a.path.cmp(&b.path));
    for it in sorted {
        put(clean(&it.path).as_bytes());
        match &it.value {
            ItemValue::Text(t) => {
                put(b"text");
                put(clean(t).as_bytes());
            }
            ItemValue::Numbers { shape, data, stored } => {
                put(b"numbers");
                // float64 items hash as before the type was recorded, so
                // that digests of earlier part files still match.
                if *stored != Stored::F64 {
                    put(stored.name().as_bytes());
                }
                let dims: Vec<u8> = shape.iter().flat_map(|&d| (d as u64).to_le_bytes()).collect();
                put(&dims);
                let bits: Vec<u8> = data.iter().flat_map(|x| x.to_bits().to_le_bytes()).collect();
                put(&bits);
            }
        }
    }
    h.finalize().iter().map(|b| format!("{b:02x}")).collect()
}

/// Why a part file could not be used.
#[derive(Debug)]
pub enum PartError {
    /// HDF5 cannot read it (truncated, not a part file): its points count
    /// as missing.
    Unreadable(EtdeError),
    /// It reads, but a point's digest does not match its stored data: the
    /// file was changed or damaged after it was written.
    Corrupt(EtdeError),
}

impl std::fmt::Display for PartError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            PartError::Unreadable(e) | PartError::Corrupt(e) => write!(f, "{e}"),
        }
    }
}

/// Write the results of `points` as the part file `dest` (through a
/// temporary; the rename makes it visible whole).
pub fn write_part(dest: &Path, points: &[PointResult]) -> Result<(), EtdeError> {
    write_part_as(dest, points, true)
}

/// [`write_part`] without `fsync`: for a point process's result, which its
/// parent reads at once and deletes (a crash loses only a point in flight).
pub(crate) fn write_part_transient(dest: &Path, points: &[PointResult]) -> Result<(), EtdeError> {
    write_part_as(dest, points, false)
}

fn write_part_as(dest: &Path, points: &[PointResult], sync: bool) -> Result<(), EtdeError> {
    let tmp = TempFile::beside(dest, TempStyle::Hidden);
    let w = H5Writer::create_bare(tmp.path(), dest)?;
    write_points(&w, points)?;
    write_data(&w, points, dest)?;
    w.close()?;
    tmp.commit(sync)
}

/// `/points`: one row per point, and its digest.
fn write_points(w: &H5Writer, points: &[PointResult]) -> Result<(), EtdeError> {
    let n = [points.len()];
    let texts = |get: &dyn Fn(&PointResult) -> &str| -> Vec<String> {
        points.iter().map(|p| get(p).to_string()).collect()
    };
    w.dataset("points/id", Values::Text(&texts(&|p| &p.id)), &n)?;
    w.dataset("points/error", Values::Text(&texts(&|p| &p.error)), &n)?;
    w.dataset("points/job", Values::Text(&texts(&|p| &p.job)), &n)?;
    let status: Vec<u8> = points.iter().map(|p| p.status as u8).collect();
    w.dataset("points/status", Values::U8(&status), &n)?;
    let wall: Vec<f64> = points.iter().map(|p| p.wall_s).collect();
    w.dataset("points/wall_s", Values::F64(&wall), &n)?;
    let digests: Vec<String> =
        points.iter().map(|p| digest(&p.id, p.status as u8, &p.error, &p.job, p.wall_s, &p.items)).collect();
    w.dataset("points/digest", Values::Text(&digests), &n)
}

/// `/data_index` and `/data/<path>/…` for every recorded path.
fn write_data(w: &H5Writer, points: &[PointResult], dest: &Path) -> Result<(), EtdeError> {
    // Paths in first-written order.
    let mut order: Vec<&str> = Vec::new();
    let mut first: HashMap<&str, &Item> = HashMap::new();
    for p in points {
        for it in &p.items {
            if !first.contains_key(it.path.as_str()) {
                first.insert(&it.path, it);
                order.push(&it.path);
            }
        }
    }
    let index: Vec<String> = order.iter().map(|s| s.to_string()).collect();
    w.dataset("data_index", Values::Text(&index), &[index.len()])?;
    for path in &order {
        let g = format!("data/{path}");
        let proto = first[path];
        w.group_attr(&g, "units", &proto.units)?;
        w.group_attr(&g, "description", &proto.description)?;
        let found: Vec<Option<&Item>> =
            points.iter().map(|p| p.items.iter().find(|i| i.path == *path)).collect();
        let present: Vec<u8> = found.iter().map(|i| u8::from(i.is_some())).collect();
        w.dataset(&format!("{g}/present"), Values::U8(&present), &[present.len()])?;
        match &proto.value {
            ItemValue::Text(_) => {
                let t: Vec<String> = found
                    .iter()
                    .map(|i| match i.map(|i| &i.value) {
                        Some(ItemValue::Text(s)) => s.clone(),
                        _ => String::new(),
                    })
                    .collect();
                w.dataset(&format!("{g}/text"), Values::Text(&t), &[t.len()])?;
            }
            ItemValue::Numbers { shape, stored, .. } => {
                if *stored != Stored::F64 {
                    w.group_attr(&g, "dtype", stored.name())?;
                }
                write_numbers(w, &g, path, shape.len(), &found, dest)?
            }
        }
    }
    Ok(())
}

/// One numeric path's `shape` (points × ndim) and `values` (concatenated).
fn write_numbers(
    w: &H5Writer,
    g: &str,
    path: &str,
    ndim: usize,
    found: &[Option<&Item>],
    dest: &Path,
) -> Result<(), EtdeError> {
    let mut shapes: Vec<u64> = Vec::with_capacity(found.len() * ndim.max(1));
    let mut values: Vec<f64> = Vec::new();
    for i in found {
        match i.map(|i| &i.value) {
            Some(ItemValue::Numbers { shape, data, .. }) => {
                if shape.len() != ndim {
                    return Err(err(
                        dest,
                        format!("`{path}` has {} axes in one point and {ndim} in another", shape.len()),
                    ));
                }
                shapes.extend(shape.iter().map(|&s| s as u64));
                values.extend_from_slice(data);
            }
            _ => shapes.extend(std::iter::repeat_n(0, ndim)),
        }
    }
    w.group_attr_u64(g, "ndim", ndim as u64)?;
    if ndim > 0 {
        w.dataset(&format!("{g}/shape"), Values::U64(&shapes), &[found.len(), ndim])?;
    }
    w.dataset(&format!("{g}/values"), Values::F64(&values), &[values.len()])
}

/// Read one part file (`with_items`: also the datasets, else only the
/// points table) and check every point's digest (the datasets are read
/// for that either way; without `with_items` they are dropped after).
pub(crate) fn read_part(path: &Path, with_items: bool) -> Result<Vec<PointResult>, PartError> {
    let (mut out, status, digests) = read_part_unchecked(path).map_err(PartError::Unreadable)?;
    if let Some(stored) = digests {
        for (k, p) in out.iter().enumerate() {
            if digest(&p.id, status[k], &p.error, &p.job, p.wall_s, &p.items) != stored[k] {
                return Err(PartError::Corrupt(corrupt(path, k, &p.id)));
            }
        }
    }
    if !with_items {
        for p in &mut out {
            p.items = Vec::new();
            p.job = String::new();
        }
    }
    Ok(out)
}

/// The points (with their datasets), the status bytes as stored, and the
/// stored digests (`None`: a part file without them).
type Unchecked = (Vec<PointResult>, Vec<u8>, Option<Vec<String>>);

fn read_part_unchecked(path: &Path) -> Result<Unchecked, EtdeError> {
    let f = H5Reader::open(path)?;
    let ids = f.texts("points/id")?;
    let errors = f.texts("points/error")?;
    let jobs = f.texts("points/job")?;
    let status: Vec<u8> = f.u8s("points/status")?;
    let wall: Vec<f64> = f.f64s("points/wall_s")?;
    let n = ids.len();
    if [errors.len(), jobs.len(), status.len(), wall.len()].iter().any(|&l| l != n) {
        return Err(err(path, "the /points columns differ in length"));
    }
    let mut out: Vec<PointResult> = (0..n)
        .map(|k| PointResult {
            id: ids[k].clone(),
            status: if status[k] == 0 { Status::Done } else { Status::Failed },
            error: errors[k].clone(),
            wall_s: wall[k],
            job: jobs[k].clone(),
            items: Vec::new(),
        })
        .collect();
    for p in f.texts("data_index")? {
        read_path(&f, path, &p, &mut out)?;
    }
    let digests = if f.has_dataset("points/digest") {
        let stored = f.texts("points/digest")?;
        if stored.len() != n {
            return Err(err(path, "the /points columns differ in length"));
        }
        Some(stored)
    } else {
        None
    };
    Ok((out, status, digests))
}

/// Add the recorded path `p` of the part file `f` (at `path`) to the
/// points `out` that hold it.
fn read_path(f: &H5Reader, path: &Path, p: &str, out: &mut [PointResult]) -> Result<(), EtdeError> {
    let n = out.len();
    let g = format!("data/{p}");
    let units = f.group_text_attr(&g, "units").unwrap_or_default();
    let description = f.group_text_attr(&g, "description").unwrap_or_default();
    let item =
        |value| Item { path: p.to_string(), value, units: units.clone(), description: description.clone() };
    let present = f.u8s(&format!("{g}/present"))?;
    if present.len() != n {
        return Err(err(path, format!("`{p}`: {} rows for {n} points", present.len())));
    }
    if f.has_dataset(&format!("{g}/text")) {
        let t = f.texts(&format!("{g}/text"))?;
        for k in (0..n).filter(|&k| present[k] != 0) {
            out[k].items.push(item(ItemValue::Text(t.get(k).cloned().unwrap_or_default())));
        }
        return Ok(());
    }
    let ndim = f.group_u64_attr(&g, "ndim")? as usize;
    let shapes: Vec<u64> = if ndim > 0 { f.u64s(&format!("{g}/shape"))? } else { vec![] };
    let values = f.f64s(&format!("{g}/values"))?;
    // Absent in part files written before the type was recorded: float64.
    let stored = match f.group_text_attr(&g, "dtype") {
        Some(name) => {
            Stored::from_name(&name).ok_or_else(|| err(path, format!("`{p}`: unknown dtype `{name}`")))?
        }
        None => Stored::F64,
    };
    let mut at = 0usize;
    for k in 0..n {
        let shape: Vec<usize> =
            shapes.get(k * ndim..(k + 1) * ndim).unwrap_or(&[]).iter().map(|&s| s as usize).collect();
        if present[k] == 0 {
            continue;
        }
        let len: usize = shape.iter().product();
        let data =
            values.get(at..at + len).ok_or_else(|| err(path, format!("`{p}`: values end early")))?.to_vec();
        at += len;
        out[k].items.push(item(ItemValue::Numbers { shape, data, stored }));
    }
    Ok(())
}

/// Marker in the message of a digest mismatch (see [`read_part`]).
const CORRUPT: &str = "fails its checksum";

fn corrupt(path: &Path, row: usize, id: &str) -> EtdeError {
    let folder = path.parent().unwrap_or(path);
    EtdeError::Input {
        path: folder.display().to_string(),
        msg: format!(
            "part file {}: point {id} (row {row}) {CORRUPT}: its stored data changed after they were \
             written (a damaged disk or file); move this part file out of the folder and rerun `etde batch` \
             to compute its points again",
            path.display()
        ),
    }
}
/// The part files of a batch folder, sorted by name.
pub fn part_files(dir: &Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .map(|rd| {
            rd.flatten()
                .map(|e| e.path())
                .filter(|p| {
                    let n = p.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
                    n.starts_with("part-") && n.ends_with(".h5")
                })
                .collect()
        })
        .unwrap_or_default();
    v.sort();
    v
}

/// What a folder holds: per id, the point's outcome (a done record wins
/// over a failed one; among failed ones the last file's), plus the part
/// files that could not be read, with why. A part file that fails its
/// digests is an error (see [`read_part`]). `stop` is asked between files
/// (`Some(signal)`: the read is abandoned, `Ok(None)`).
pub(crate) fn read_folder(
    dir: &Path,
    with_items: bool,
    stop: &dyn Fn() -> bool,
) -> Result<Option<Folder>, EtdeError> {
    let mut map: HashMap<String, PointResult> = HashMap::new();
    let mut bad = Vec::new();
    for p in part_files(dir) {
        if stop() {
            return Ok(None);
        }
        match read_part(&p, with_items) {
            Ok(points) => {
                for r in points {
                    let keep_old = matches!(map.get(&r.id), Some(old) if old.status == Status::Done);
                    if !keep_old {
                        map.insert(r.id.clone(), r);
                    }
                }
            }
            Err(PartError::Unreadable(e)) => bad.push((p, e.to_string())),
            Err(PartError::Corrupt(e)) => return Err(e),
        }
    }
    Ok(Some((map, bad)))
}

/// A folder's records by id, and its unreadable part files with why.
pub type Folder = (HashMap<String, PointResult>, Vec<(PathBuf, String)>);
