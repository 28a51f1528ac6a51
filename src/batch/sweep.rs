//! Sweep files: a base job, axes over dotted job keys, zip groups; the
//! points of the product with their resolved job texts and stable ids.

use crate::commands::{self, Registered};
use crate::config::dotted::set_dotted;
use crate::error::{invalid, EtdeError};
use std::path::Path;
use toml::{Table, Value};

/// Largest number of points in one sweep.
pub(crate) const MAX_POINTS: usize = 10_000_000;
/// Largest `points_per_file`.
pub(crate) const MAX_POINTS_PER_FILE: usize = 100_000;
/// Default `[batch] points_per_file`.
pub(crate) const DEFAULT_POINTS_PER_FILE: usize = 64;
/// Largest `[batch] point_timeout`, seconds (a year).
pub(crate) const MAX_POINT_TIMEOUT_S: f64 = 31_536_000.0;

/// A single-job command a sweep can run: a registered command
/// ([`crate::commands::REGISTRY`]) whose spec allows batches.
#[derive(Clone, Copy)]
pub struct BatchCommand(&'static dyn Registered);

impl BatchCommand {
    /// The commands a sweep may name, in the registry's order.
    pub fn all() -> impl Iterator<Item = BatchCommand> {
        commands::REGISTRY.iter().copied().filter(|c| c.spec().batch).map(BatchCommand)
    }

    /// The command's name on the command line.
    pub fn name(self) -> &'static str {
        self.0.spec().name
    }

    /// The registered command.
    pub fn registered(self) -> &'static dyn Registered {
        self.0
    }

    /// The command named `s` (`"evolve"`, …).
    pub fn parse(s: &str) -> Result<Self, EtdeError> {
        Self::all().find(|c| c.name() == s).ok_or_else(|| {
            let names: Vec<String> = Self::all().map(|c| format!("{:?}", c.name())).collect();
            invalid("command", format!("{s:?}"), &format!("one of {}", names.join(", ")))
        })
    }
}

impl std::fmt::Debug for BatchCommand {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "BatchCommand({})", self.name())
    }
}

impl PartialEq for BatchCommand {
    fn eq(&self, other: &Self) -> bool {
        self.name() == other.name()
    }
}

impl Eq for BatchCommand {}

/// One swept job key and its values.
#[derive(Debug, Clone, PartialEq)]
pub struct Axis {
    /// The dotted job key (`system.A`, `systems.2.A`: the second loop).
    pub key: String,
    /// The values, in order.
    pub values: Vec<Value>,
}

/// A dimension of the sweep: one axis, or a zip group of axes varied
/// together (named after its first axis).
#[derive(Debug, Clone, PartialEq)]
pub struct Dim {
    /// Indices into [`Sweep::axes`]; the first names the dimension.
    pub axes: Vec<usize>,
    /// Number of values along the dimension.
    pub len: usize,
}

/// A parsed, checked sweep file.
#[derive(Debug, Clone)]
pub struct Sweep {
    command: BatchCommand,
    base: Table,
    axes: Vec<Axis>,
    dims: Vec<Dim>,
    points_per_file: usize,
    point_timeout_s: Option<f64>,
}

/// One point of a sweep.
#[derive(Debug, Clone, PartialEq)]
pub struct Point {
    /// Row-major index over the dimensions.
    pub index: usize,
    /// Index along each dimension.
    pub coords: Vec<usize>,
    /// The resolved job (keys sorted: one text per job).
    pub text: String,
    /// Stable id: the hash of the command and the resolved job text.
    pub id: String,
}

fn bad(key: &str, value: impl std::fmt::Display, allowed: &str) -> EtdeError {
    invalid(key, value, allowed)
}

impl Sweep {
    /// Parse a sweep file's text; a `base` job file is looked up beside
    /// `origin` (the sweep file's folder), then in the current folder.
    pub fn parse(text: &str, origin: Option<&Path>) -> Result<Self, EtdeError> {
        let top: Table = text.parse().map_err(|e: toml::de::Error| EtdeError::Parse(e.to_string()))?;
        for k in top.keys() {
            if !["command", "base", "job", "sweep", "batch"].contains(&k.as_str()) {
                return Err(bad(
                    k,
                    "(unknown key)",
                    "sweep files have `command`, `base` or `[job]`, `[sweep]` and `[batch]`",
                ));
            }
        }
        let command = match top.get("command") {
            Some(Value::String(s)) => BatchCommand::parse(s)?,
            Some(v) => return Err(bad("command", v, "a command name as a string, e.g. \"thresholds\"")),
            None => return Err(EtdeError::Missing {
                key: "command".into(),
                why: "the sweep runs one single-job command (evolve, thresholds, majorize, region, simulate)"
                    .into(),
            }),
        };
        let base = match (top.get("base"), top.get("job")) {
            (Some(_), Some(_)) => {
                return Err(bad(
                    "base",
                    "(with [job])",
                    "either a base job file or an inline [job] table, not both",
                ))
            }
            (Some(Value::String(p)), None) => read_base(p, origin)?,
            (Some(v), None) => {
                return Err(bad("base", v, "a job file path as a string (or use an inline [job] table)"))
            }
            (None, Some(Value::Table(t))) => t.clone(),
            (None, Some(v)) => return Err(bad("job", v, "an inline job table, [job]")),
            (None, None) => {
                return Err(EtdeError::Missing {
                    key: "base".into(),
                    why: "give the base job as `base = \"job.toml\"` or an inline [job] table".into(),
                })
            }
        };
        let empty = Table::new();
        let sweep = match top.get("sweep") {
            Some(Value::Table(t)) => t,
            Some(v) => return Err(bad("sweep", v, "a table of axes, [sweep]")),
            None => &empty,
        };
        let mut axes = Vec::new();
        let mut zip: Vec<Vec<String>> = Vec::new();
        for (k, v) in sweep {
            if k == "zip" {
                zip = parse_zip(v)?;
                continue;
            }
            axes.push(Axis { key: k.clone(), values: axis_values(k, v)? });
        }
        let dims = make_dims(&axes, &zip)?;
        let (points_per_file, point_timeout_s) = match top.get("batch") {
            None => (DEFAULT_POINTS_PER_FILE, None),
            Some(Value::Table(t)) => parse_batch(t)?,
            Some(v) => return Err(bad("batch", v, "a table, [batch]")),
        };
        let mut total: usize = 1;
        for d in &dims {
            total = total.checked_mul(d.len).filter(|&t| t <= MAX_POINTS).ok_or_else(|| {
                bad("sweep", "(the product of the axes)", &format!("at most {MAX_POINTS} points"))
            })?;
        }
        Ok(Self { command, base, axes, dims, points_per_file, point_timeout_s })
    }

    /// The command each point runs.
    pub fn command(&self) -> BatchCommand {
        self.command
    }

    /// The axes, in the file's order.
    pub fn axes(&self) -> &[Axis] {
        &self.axes
    }

    /// The dimensions (zip groups are one each), in the file's order.
    pub fn dims(&self) -> &[Dim] {
        &self.dims
    }

    /// The name of dimension `k` (its first axis's key).
    pub(crate) fn dim_name(&self, k: usize) -> &str {
        &self.axes[self.dims[k].axes[0]].key
    }

    /// Shape of the sweep (the length of each dimension).
    pub fn shape(&self) -> Vec<usize> {
        self.dims.iter().map(|d| d.len).collect()
    }

    /// Number of points.
    pub fn len(&self) -> usize {
        self.dims.iter().map(|d| d.len).product()
    }

    /// `true` for a sweep without points (never: a sweep without axes has
    /// one point, the base job).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Points per result file.
    pub fn points_per_file(&self) -> usize {
        self.points_per_file
    }

    /// `[batch] point_timeout`: seconds a point may run before it is
    /// stopped and recorded as failed (`None`: no limit).
    pub(crate) fn point_timeout_s(&self) -> Option<f64> {
        self.point_timeout_s
    }

    /// The index along each dimension of the point with row-major `index`.
    pub(crate) fn coords_of(&self, index: usize) -> Vec<usize> {
        let mut rest = index;
        let mut c = vec![0; self.dims.len()];
        for (k, d) in self.dims.iter().enumerate().rev() {
            c[k] = rest % d.len;
            rest /= d.len;
        }
        c
    }

    /// The point's coordinates in words: `system.A = 1.3, policy.p_event = 0.7`.
    pub(crate) fn describe(&self, coords: &[usize]) -> String {
        if self.axes.is_empty() {
            return "the base job".into();
        }
        let mut parts = Vec::new();
        for (d, &c) in self.dims.iter().zip(coords) {
            for &a in &d.axes {
                parts.push(format!("{} = {}", self.axes[a].key, self.axes[a].values[c]));
            }
        }
        parts.join(", ")
    }

    /// The resolved job of a point.
    pub fn point(&self, index: usize) -> Result<Point, EtdeError> {
        let coords = self.coords_of(index);
        let mut job = self.base.clone();
        for (d, &c) in self.dims.iter().zip(&coords) {
            for &a in &d.axes {
                let axis = &self.axes[a];
                set_dotted(&mut job, &axis.key, axis.values[c].clone())
                    .map_err(|e| point_error(self, &coords, e))?;
            }
        }
        let text = canonical_text(&job).map_err(|e| point_error(self, &coords, e))?;
        let id = point_id(self.command, &text);
        Ok(Point { index, coords, text, id })
    }

    /// All points, in row-major order.
    pub fn points(&self) -> Result<Vec<Point>, EtdeError> {
        (0..self.len()).map(|i| self.point(i)).collect()
    }

    /// The sweep as one self-contained file (the base inline as `[job]`),
    /// as stored in a batch folder.
    pub(crate) fn self_contained_text(&self) -> Result<String, EtdeError> {
        let mut top = Table::new();
        top.insert("command".into(), Value::String(self.command.name().into()));
        top.insert("job".into(), Value::Table(self.base.clone()));
        let mut sw = Table::new();
        for a in &self.axes {
            sw.insert(a.key.clone(), Value::Array(a.values.clone()));
        }
        let zips: Vec<Value> = self
            .dims
            .iter()
            .filter(|d| d.axes.len() > 1)
            .map(|d| Value::Array(d.axes.iter().map(|&a| Value::String(self.axes[a].key.clone())).collect()))
            .collect();
        if !zips.is_empty() {
            sw.insert("zip".into(), Value::Array(zips));
        }
        top.insert("sweep".into(), Value::Table(sw));
        let mut b = Table::new();
        b.insert("points_per_file".into(), Value::Integer(self.points_per_file as i64));
        if let Some(t) = self.point_timeout_s {
            b.insert("point_timeout".into(), Value::Float(t));
        }
        top.insert("batch".into(), Value::Table(b));
        Ok(format!(
            "# etde batch: the sweep as run (base job inline). Written by etde {}.\n{}",
            env!("CARGO_PKG_VERSION"),
            to_toml(&top, "the sweep")?
        ))
    }
}

/// A point's error: its index, coordinates and what is wrong.
pub(crate) fn point_error(sweep: &Sweep, coords: &[usize], e: EtdeError) -> EtdeError {
    let index = coords.iter().zip(sweep.dims()).fold(0, |acc, (&c, d)| acc * d.len + c);
    let at = format!("point {index} ({})", sweep.describe(coords));
    match e {
        EtdeError::Invalid { key, value, allowed } => {
            EtdeError::Invalid { key: format!("{at}: {key}"), value, allowed }
        }
        EtdeError::Missing { key, why } => EtdeError::Missing { key: format!("{at}: {key}"), why },
        EtdeError::Parse(m) => EtdeError::Parse(format!("{at}: {m}")),
        EtdeError::Unsupported(m) => EtdeError::Unsupported(format!("{at}: {m}")),
        EtdeError::Numerics(m) => EtdeError::Numerics(format!("{at}: {m}")),
        EtdeError::Limit { key, needed, limit, msg } => {
            EtdeError::Limit { key, needed, limit, msg: format!("{at}: {msg}") }
        }
        EtdeError::Internal(m) => EtdeError::Internal(format!("{at}: {m}")),
        EtdeError::Input { path, msg } => EtdeError::Input { path, msg: format!("{at}: {msg}") },
        EtdeError::Output { path, msg } => EtdeError::Output { path, msg: format!("{at}: {msg}") },
        EtdeError::Kernel(k) => EtdeError::Numerics(format!("{at}: kernel: {k}")),
        // A stop, a job file that cannot be read: the type is what the
        // caller acts on.
        other @ (EtdeError::Interrupted | EtdeError::ReadJob { .. }) => other,
    }
}

/// The stable id of a job: the first 128 bits of SHA-256 over the command
/// and the resolved (key-sorted) job text, in hex.
pub fn point_id(command: BatchCommand, text: &str) -> String {
    use sha2::{Digest, Sha256};
    let mut h = Sha256::new();
    h.update(b"etde-batch-point-v1\n");
    h.update(command.name().as_bytes());
    h.update(b"\n");
    h.update(text.as_bytes());
    h.finalize()[..16].iter().map(|b| format!("{b:02x}")).collect()
}

/// The job text with keys sorted at every level (one text per job, so the
/// order of axes or of keys in the base does not change a point's id). A
/// job that TOML cannot write is an error (its id would otherwise be the
/// empty text's, shared with every other such job).
pub fn canonical_text(job: &Table) -> Result<String, EtdeError> {
    to_toml(&sorted_table(job), "the point's job")
}

/// `t` as TOML text; `what` names it in the error.
fn to_toml(t: &Table, what: &str) -> Result<String, EtdeError> {
    toml::to_string(t).map_err(|e| EtdeError::Parse(format!("{what} cannot be written as TOML: {e}")))
}

fn sorted_table(t: &Table) -> Table {
    let mut keys: Vec<&String> = t.keys().collect();
    keys.sort();
    keys.into_iter().map(|k| (k.clone(), sorted_value(&t[k]))).collect()
}

fn sorted_value(v: &Value) -> Value {
    match v {
        Value::Table(t) => Value::Table(sorted_table(t)),
        Value::Array(a) => Value::Array(a.iter().map(sorted_value).collect()),
        other => other.clone(),
    }
}

fn read_base(p: &str, origin: Option<&Path>) -> Result<Table, EtdeError> {
    let given = Path::new(p);
    let mut tried = Vec::new();
    if let Some(dir) = origin.filter(|_| given.is_relative()) {
        tried.push(dir.join(given));
    }
    tried.push(given.to_path_buf());
    let Some(found) = tried.iter().find(|c| c.is_file()) else {
        let names: Vec<String> = tried.iter().map(|t| t.display().to_string()).collect();
        return Err(bad(
            "base",
            format!("{p:?}"),
            &format!("a job file (looked for {})", names.join(" and ")),
        ));
    };
    let text = crate::config::read_job(found)?;
    text.parse::<Table>().map_err(|e| EtdeError::Parse(format!("base job {}: {e}", found.display())))
}

fn axis_values(key: &str, v: &Value) -> Result<Vec<Value>, EtdeError> {
    let k = format!("sweep.\"{key}\"");
    if key.is_empty() || key.split('.').any(|s| s.is_empty()) {
        return Err(bad(&k, "(empty key part)", "a dotted job key like \"system.A\" or \"systems.2.A\""));
    }
    match v {
        Value::Array(a) if a.is_empty() => Err(bad(&k, "[]", "at least one value")),
        Value::Array(a) => {
            if a.len() > MAX_POINTS {
                return Err(bad(
                    &k,
                    format!("({} values)", a.len()),
                    &format!("at most {MAX_POINTS} values"),
                ));
            }
            Ok(a.clone())
        }
        Value::Table(t) => range_values(&k, t),
        other => {
            Err(bad(&k, other, "a list of values, or {start, stop, num} / {start, stop, num, log = true}"))
        }
    }
}

fn number(k: &str, t: &Table, name: &str) -> Result<f64, EtdeError> {
    match t.get(name) {
        Some(Value::Float(x)) if x.is_finite() => Ok(*x),
        Some(Value::Integer(i)) => Ok(*i as f64),
        Some(v) => Err(bad(&format!("{k}.{name}"), v, "a finite number")),
        None => Err(EtdeError::Missing {
            key: format!("{k}.{name}"),
            why: "a range needs start, stop and num".into(),
        }),
    }
}

fn range_values(k: &str, t: &Table) -> Result<Vec<Value>, EtdeError> {
    for key in t.keys() {
        if !["start", "stop", "num", "log"].contains(&key.as_str()) {
            return Err(bad(&format!("{k}.{key}"), "(unknown key)", "a range has start, stop, num and log"));
        }
    }
    let (a, b) = (number(k, t, "start")?, number(k, t, "stop")?);
    let num = match t.get("num") {
        Some(Value::Integer(n)) if *n >= 1 && (*n as u64) <= MAX_POINTS as u64 => *n as usize,
        Some(v) => return Err(bad(&format!("{k}.num"), v, &format!("an integer in [1, {MAX_POINTS}]"))),
        None => {
            return Err(EtdeError::Missing {
                key: format!("{k}.num"),
                why: "a range needs start, stop and num".into(),
            })
        }
    };
    let log = match t.get("log") {
        None => false,
        Some(Value::Boolean(b)) => *b,
        Some(v) => return Err(bad(&format!("{k}.log"), v, "true or false")),
    };
    if log && !(a > 0.0 && b > 0.0) {
        return Err(bad(
            &format!("{k}.start"),
            format!("{a} (stop {b})"),
            "start and stop > 0 for a log range",
        ));
    }
    Ok(range(a, b, num, log).into_iter().map(Value::Float).collect())
}

/// `num` values from `a` to `b` inclusive, evenly spaced (geometrically
/// for `log`); the ends are exact.
pub fn range(a: f64, b: f64, num: usize, log: bool) -> Vec<f64> {
    if num == 1 {
        return vec![a];
    }
    let n = (num - 1) as f64;
    (0..num)
        .map(|i| {
            if i == num - 1 {
                b
            } else if log {
                a * (b / a).powf(i as f64 / n)
            } else {
                a + (b - a) * (i as f64 / n)
            }
        })
        .collect()
}

fn parse_zip(v: &Value) -> Result<Vec<Vec<String>>, EtdeError> {
    let shape = "a list of groups of axis keys, e.g. [[\"network.nodes\", \"network.persistence\"]]";
    let Value::Array(groups) = v else { return Err(bad("sweep.zip", v, shape)) };
    groups
        .iter()
        .map(|g| match g {
            Value::Array(keys) if keys.len() >= 2 => keys
                .iter()
                .map(|k| match k {
                    Value::String(s) => Ok(s.clone()),
                    other => Err(bad("sweep.zip", other, shape)),
                })
                .collect(),
            other => Err(bad("sweep.zip", other, &format!("{shape}; each group has at least two keys"))),
        })
        .collect()
}

fn make_dims(axes: &[Axis], zip: &[Vec<String>]) -> Result<Vec<Dim>, EtdeError> {
    let mut group_of = vec![None; axes.len()];
    for (g, keys) in zip.iter().enumerate() {
        for k in keys {
            let Some(a) = axes.iter().position(|x| &x.key == k) else {
                return Err(bad("sweep.zip", format!("{k:?}"), "keys of axes given in [sweep]"));
            };
            if group_of[a].is_some() {
                return Err(bad("sweep.zip", format!("{k:?}"), "each axis in at most one zip group, once"));
            }
            group_of[a] = Some(g);
        }
        let lens: Vec<usize> =
            keys.iter().map(|k| axes.iter().find(|x| &x.key == k).map_or(0, |x| x.values.len())).collect();
        if lens.iter().any(|&l| l != lens[0]) {
            let what: Vec<String> = keys.iter().zip(&lens).map(|(k, l)| format!("{k}: {l}")).collect();
            return Err(bad(
                "sweep.zip",
                what.join(", "),
                "axes zipped together have the same number of values",
            ));
        }
    }
    let mut dims: Vec<Dim> = Vec::new();
    let mut seen_group = vec![None; zip.len()];
    for (a, axis) in axes.iter().enumerate() {
        match group_of[a] {
            None => dims.push(Dim { axes: vec![a], len: axis.values.len() }),
            Some(g) => match seen_group[g] {
                Some(d) => {
                    let dim: &mut Dim = &mut dims[d];
                    dim.axes.push(a);
                }
                None => {
                    seen_group[g] = Some(dims.len());
                    dims.push(Dim { axes: vec![a], len: axis.values.len() });
                }
            },
        }
    }
    Ok(dims)
}

fn parse_batch(t: &Table) -> Result<(usize, Option<f64>), EtdeError> {
    let mut ppf = DEFAULT_POINTS_PER_FILE;
    let mut timeout = None;
    for (k, v) in t {
        match (k.as_str(), v) {
            ("points_per_file", Value::Integer(n))
                if *n >= 1 && (*n as u64) <= MAX_POINTS_PER_FILE as u64 =>
            {
                ppf = *n as usize
            }
            ("points_per_file", v) => {
                return Err(bad(
                    "batch.points_per_file",
                    v,
                    &format!("an integer in [1, {MAX_POINTS_PER_FILE}]"),
                ))
            }
            ("point_timeout", v) => {
                let x = match v {
                    Value::Float(x) => *x,
                    Value::Integer(i) => *i as f64,
                    _ => f64::NAN,
                };
                if !(x.is_finite() && x > 0.0 && x <= MAX_POINT_TIMEOUT_S) {
                    return Err(bad(
                        "batch.point_timeout",
                        v,
                        &format!(
                            "seconds in (0, {MAX_POINT_TIMEOUT_S}] (a finite number > 0, at most a year)"
                        ),
                    ));
                }
                timeout = Some(x);
            }
            (k, _) => {
                return Err(bad(
                    &format!("batch.{k}"),
                    "(unknown key)",
                    "[batch] has points_per_file and point_timeout",
                ))
            }
        }
    }
    Ok((ppf, timeout))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sweep(text: &str) -> Result<Sweep, EtdeError> {
        Sweep::parse(text, None)
    }

    #[test]
    fn ranges_hit_their_ends_exactly() {
        let r = range(0.5, 0.9, 5, false);
        assert_eq!((r[0], r[4]), (0.5, 0.9));
        assert!(r.windows(2).all(|w| (w[1] - w[0] - 0.1).abs() < 1e-15));
        let g = range(1e-3, 1e3, 7, true);
        assert_eq!((g[0], g[6]), (1e-3, 1e3));
        for (k, x) in g.iter().enumerate() {
            assert!((x.log10() - (k as f64 - 3.0)).abs() < 1e-12, "{x}");
        }
        assert_eq!(range(2.0, 5.0, 1, false), vec![2.0]);
    }

    #[test]
    fn points_are_row_major_and_zip_groups_share_a_dimension() {
        let s = sweep(
            "command = \"evolve\"\n[job]\n[sweep]\na = [1, 2]\nb = [10, 20, 30]\nc = [\"x\", \"y\", \"z\"]\nzip = [[\"b\", \"c\"]]\n",
        )
        .unwrap();
        assert_eq!(s.shape(), vec![2, 3]);
        assert_eq!(s.dim_name(1), "b");
        assert_eq!(s.coords_of(4), vec![1, 1]);
        let p = s.point(4).unwrap();
        assert!(
            p.text.contains("a = 2") && p.text.contains("b = 20") && p.text.contains("c = \"y\""),
            "{}",
            p.text
        );
        assert_eq!(s.describe(&p.coords), "a = 2, b = 20, c = \"y\"");
    }

    #[test]
    fn ids_ignore_key_order_and_depend_on_command_and_values() {
        let a = sweep("command = \"evolve\"\n[job.system]\nA = 1.0\nnoise_cov = 1.0\n")
            .unwrap()
            .point(0)
            .unwrap();
        let b = sweep("command = \"evolve\"\n[job.system]\nnoise_cov = 1.0\nA = 1.0\n")
            .unwrap()
            .point(0)
            .unwrap();
        let c = sweep("command = \"thresholds\"\n[job.system]\nA = 1.0\nnoise_cov = 1.0\n")
            .unwrap()
            .point(0)
            .unwrap();
        let d = sweep("command = \"evolve\"\n[job.system]\nA = 1.5\nnoise_cov = 1.0\n")
            .unwrap()
            .point(0)
            .unwrap();
        assert_eq!(a.id, b.id);
        assert_eq!(a.text, b.text);
        assert_ne!(a.id, c.id);
        assert_ne!(a.id, d.id);
        assert_eq!(a.id.len(), 32);
    }

    #[test]
    fn the_stored_sweep_reads_back_to_the_same_points() {
        let s = sweep(
            "command = \"evolve\"\n[job.system]\nA = 1.0\n[sweep]\n\"system.A\" = { start = 0.1, stop = 0.7, num = 7 }\nb = [1, 2]\nc = [3, 4]\nzip = [[\"b\", \"c\"]]\n[batch]\npoints_per_file = 3\n",
        )
        .unwrap();
        let back = sweep(&s.self_contained_text().unwrap()).unwrap();
        assert_eq!(back.self_contained_text().unwrap(), s.self_contained_text().unwrap());
        assert_eq!(back.points().unwrap(), s.points().unwrap());
        assert_eq!(back.points_per_file(), 3);
    }
}
