//! Which dimension scales a file carries: from the datasets written (path,
//! shape, `units`, `description`) and the schema's dimension names
//! ([`super::schema::Entry::dims`]), the plan of scales to create and
//! attach ([`plan`]). The file and tree backends of
//! [`super::H5Writer`] carry out the same plan, so a file read back
//! ([`super::Tree::read`]) and the tree agree.
//!
//! Rules: a 1-D dataset whose name is its dimension's name is a
//! coordinate (its own scale); an axis whose dimension has a coordinate
//! of its length in the dataset's group or a parent group is attached to
//! it; any other axis gets an index scale (`first, first + 1, …`, uint64,
//! [`super::schema::Dim`]) in the dataset's group, one per name and
//! length, shared by every dataset of the group with that axis. A dataset
//! that no schema entry describes gets `<name>_dim<k>` index scales.

use super::schema;
use std::collections::BTreeMap;

/// One dataset as written.
#[derive(Debug, Clone)]
pub(super) struct Record {
    /// Path without the leading `/`.
    pub(super) path: String,
    /// Shape (non-empty).
    pub(super) shape: Vec<usize>,
    /// `units` attribute.
    pub(super) units: String,
    /// `description` attribute.
    pub(super) description: String,
    /// Dimension names given by the writer ([`super::H5Writer::set_dims`]).
    pub(super) explicit: Option<Vec<String>>,
}

/// One step of the plan, in order: every scale is made before any
/// attachment.
#[derive(Debug, Clone, PartialEq)]
pub(super) enum Step {
    /// Create the index scale `path` named `name`: `first..first + len`.
    Index { path: String, name: String, first: u64, len: usize, units: String, description: String },
    /// Make the coordinate dataset `path` the scale `name`.
    Coordinate { path: String, name: String },
    /// Attach the scale `scale` to axis `axis` of `path`.
    Attach { path: String, scale: String, axis: usize },
}

fn split(path: &str) -> (&str, &str) {
    path.rsplit_once('/').unwrap_or(("", path))
}

fn join(group: &str, name: &str) -> String {
    if group.is_empty() {
        name.to_string()
    } else {
        format!("{group}/{name}")
    }
}

/// The dimension names of a record's axes.
fn names(r: &Record, extra: &[schema::Entry]) -> Vec<String> {
    match &r.explicit {
        Some(e) if e.len() == r.shape.len() => e.clone(),
        Some(_) => fallback(&r.path, r.shape.len()),
        None => dims_in(extra, &r.path, &r.units, &r.description, r.shape.len()),
    }
}

fn fallback(path: &str, rank: usize) -> Vec<String> {
    let (_, base) = split(path);
    (0..rank).map(|k| format!("{base}_dim{k}")).collect()
}

/// The dimension names of the axes of a dataset of rank `rank` written at
/// `path` with these attributes: the schema's ([`schema::Entry::dims`];
/// a templated name is the dataset's own for a 1-D dataset), then those of
/// a command's own entries `extra` (`Spec::datasets`), else
/// `<name>_dim<k>`.
pub(crate) fn dims_in(
    extra: &[schema::Entry],
    path: &str,
    units: &str,
    description: &str,
    rank: usize,
) -> Vec<String> {
    let entry =
        schema::find(path, units, description).or_else(|| schema::find_in(extra, path, units, description));
    let Some(entry) = entry else { return fallback(path, rank) };
    let dims = entry.dims();
    if dims.len() != rank {
        return fallback(path, rank);
    }
    if dims.iter().any(|d| d.contains('{')) {
        return if rank == 1 { vec![split(path).1.to_string()] } else { fallback(path, rank) };
    }
    dims.into_iter().map(str::to_string).collect()
}

/// The scales to create and attach for `records` (in writing order).
pub(super) fn plan(records: &[Record], extra: &[schema::Entry]) -> Vec<Step> {
    let named: Vec<(&Record, Vec<String>)> = records.iter().map(|r| (r, names(r, extra))).collect();
    let written: std::collections::BTreeSet<&str> = records.iter().map(|r| r.path.as_str()).collect();
    let mut steps = Vec::new();
    // Coordinates: (group, name) -> length.
    let mut coords: BTreeMap<(String, String), usize> = BTreeMap::new();
    for (r, n) in &named {
        let (group, base) = split(&r.path);
        if r.shape.len() == 1 && n[0] == base {
            coords.insert((group.to_string(), base.to_string()), r.shape[0]);
            steps.push(Step::Coordinate { path: r.path.clone(), name: base.to_string() });
        }
    }
    // Each axis: a coordinate's path, or the (group, name, length) of the
    // index scale it needs.
    let mut needs = std::collections::BTreeSet::new();
    let mut axes = Vec::new();
    for (r, n) in &named {
        let (group, base) = split(&r.path);
        for (axis, (dim, &len)) in n.iter().zip(&r.shape).enumerate() {
            if r.shape.len() == 1 && dim == base {
                continue; // a coordinate is its own scale
            }
            let scale = coordinate_for(&coords, group, dim, len);
            if scale.is_none() {
                needs.insert((group.to_string(), dim.clone(), len));
            }
            axes.push((r.path.clone(), axis, scale, (group.to_string(), dim.clone(), len)));
        }
    }
    // An index scale lives in the highest group that needs it (a parent's
    // serves its children: one scale, where DataTree would see two).
    let owner = |(g, dim, len): &(String, String, usize)| -> String {
        let mut best = g.clone();
        let mut cur = g.as_str();
        while !cur.is_empty() {
            cur = split(cur).0;
            if needs.contains(&(cur.to_string(), dim.clone(), *len)) {
                best = cur.to_string();
            }
        }
        best
    };
    let mut index: BTreeMap<(String, String, usize), String> = BTreeMap::new();
    let mut attach = Vec::new();
    for (path, axis, scale, key) in axes {
        let scale = scale.unwrap_or_else(|| {
            let g = owner(&key);
            index_scale(&mut index, &mut steps, &written, &coords, &g, &key.1, key.2)
        });
        attach.push(Step::Attach { path, scale, axis });
    }
    steps.extend(attach);
    steps
}

/// The coordinate named `dim` of length `len` in `group` or a parent.
fn coordinate_for(
    coords: &BTreeMap<(String, String), usize>,
    group: &str,
    dim: &str,
    len: usize,
) -> Option<String> {
    let mut g = group;
    loop {
        if coords.get(&(g.to_string(), dim.to_string())) == Some(&len) {
            return Some(join(g, dim));
        }
        if g.is_empty() {
            return None;
        }
        g = split(g).0;
    }
}

/// The index scale `dim` of length `len` in `group`, planned on first use
/// (named apart where the name is taken: `<dim>_index` by a dataset,
/// `<dim>_len<len>` by a scale of another length).
fn index_scale(
    index: &mut BTreeMap<(String, String, usize), String>,
    steps: &mut Vec<Step>,
    written: &std::collections::BTreeSet<&str>,
    coords: &BTreeMap<(String, String), usize>,
    group: &str,
    dim: &str,
    len: usize,
) -> String {
    let key = (group.to_string(), dim.to_string(), len);
    if let Some(p) = index.get(&key) {
        return p.clone();
    }
    let other_len = index.keys().any(|(g, d, _)| g == group && d == dim);
    let mut name = if other_len { format!("{dim}_len{len}") } else { dim.to_string() };
    if written.contains(join(group, &name).as_str())
        || coords.contains_key(&(group.to_string(), name.clone()))
    {
        name = format!("{name}_index");
    }
    let (first, units, description) = match schema::dimension(dim) {
        Some(d) if d.first.is_some() => {
            (d.first.unwrap_or(0), d.units.to_string(), d.description.to_string())
        }
        _ => (0, "1".to_string(), format!("index along the axis `{dim}`")),
    };
    let path = join(group, &name);
    steps.push(Step::Index { path: path.clone(), name, first, len, units, description });
    index.insert(key, path.clone());
    path
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rec(path: &str, shape: &[usize], units: &str, description: &str) -> Record {
        Record {
            path: path.into(),
            shape: shape.to_vec(),
            units: units.into(),
            description: description.into(),
            explicit: None,
        }
    }

    #[test]
    fn axes_that_share_a_dimension_share_one_scale_and_coordinates_are_their_own() {
        let records = [
            rec("thresholds/delta", &[3], "state", "thresholds Delta_d; d = 1..D"),
            rec(
                "thresholds/p_event",
                &[3],
                "1",
                "achieved p_gamma,d = P(|x| > Delta_d), x ~ phi_{d-1}; d = 1..D",
            ),
            rec("region/p_event", &[2], "1", "constant-policy event probability p_gamma (rows)"),
            rec("region/persistence", &[4], "1", "persistence p_alpha (columns)"),
            rec("region/loss", &[2, 4], "1", "p_l = 1 - pi(I,0)"),
            rec("mystery/values", &[5], "1", "not in the schema"),
        ];
        let steps = plan(&records, &[]);
        let index: Vec<&Step> = steps.iter().filter(|s| matches!(s, Step::Index { .. })).collect();
        assert_eq!(index.len(), 2, "{steps:?}");
        assert!(steps.contains(&Step::Index {
            path: "thresholds/d_event".into(),
            name: "d_event".into(),
            first: 1,
            len: 3,
            units: "delay".into(),
            description: schema::dimension("d_event").unwrap().description.into(),
        }));
        assert!(steps.contains(&Step::Coordinate { path: "region/p_event".into(), name: "p_event".into() }));
        for (path, scale, axis) in [
            ("thresholds/delta", "thresholds/d_event", 0),
            ("thresholds/p_event", "thresholds/d_event", 0),
            ("region/loss", "region/p_event", 0),
            ("region/loss", "region/persistence", 1),
            ("mystery/values", "mystery/values_dim0", 0),
        ] {
            let s = Step::Attach { path: path.into(), scale: scale.into(), axis };
            assert!(steps.contains(&s), "{s:?} in {steps:?}");
        }
    }

    #[test]
    fn a_taken_name_or_another_length_gets_a_scale_of_its_own() {
        let mut a = rec("g/first", &[3], "1", "x");
        a.explicit = Some(vec!["d".into()]);
        let mut b = rec("g/second", &[4], "1", "x");
        b.explicit = Some(vec!["d".into()]);
        let mut c = rec("g/d", &[2, 2], "1", "x");
        c.explicit = Some(vec!["one".into(), "one".into()]);
        let steps = plan(&[a, b, c], &[]);
        let paths: Vec<&str> = steps
            .iter()
            .filter_map(|s| match s {
                Step::Index { path, .. } => Some(path.as_str()),
                _ => None,
            })
            .collect();
        assert_eq!(paths, ["g/d_index", "g/d_len4", "g/one"]);
    }
}
