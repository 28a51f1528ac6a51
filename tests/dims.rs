//! Every file carries its dimensions as HDF5 dimension scales (issue 30):
//! every `data/` example's file, and the merged sweep of
//! `data/sweep_example.toml`, open group by group with xarray's h5netcdf
//! engine (no phony dimensions: h5netcdf refuses an axis without a scale),
//! every axis of every dataset is named by the schema (no `<name>_dim<k>`
//! fallback), and datasets of a group that share an axis share one
//! dimension. The reader is independent of etde: h5py and h5netcdf.

mod common;
use common::{command_for, etde};
use std::path::Path;

/// Checks every group of each file; prints one line per problem and
/// `ok` when there is none.
const CHECK: &str = r#"
import sys, warnings
import h5py, xarray as xr
bad = []
for f in sys.argv[1:]:
    groups = [""]
    with h5py.File(f, "r") as h:
        def visit(name, o):
            if isinstance(o, h5py.Group):
                groups.append(name)
                return
            if o.ndim == 0:
                return
            if o.attrs.get("CLASS") == b"DIMENSION_SCALE":
                names = [o.name.split("/")[-1]]
            else:
                names = [dim[0].name.split("/")[-1] if len(dim) else None for dim in o.dims]
            for n in names:
                if n is None or "_dim" in n or "_len" in n:
                    bad.append(f"{f}: /{name} {o.shape}: axis named {n}")
        h.visititems(visit)
    for g in groups:
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                xr.open_dataset(f, engine="h5netcdf", group=g or None).load()
        except Exception as e:
            bad.append(f"{f}: group /{g}: {type(e).__name__}: {e}")
print("\n".join(bad) if bad else "ok")
"#;

fn have_xarray() -> bool {
    let probe = std::process::Command::new("python3").args(["-c", "import xarray, h5netcdf, h5py"]).output();
    if matches!(&probe, Ok(o) if o.status.success()) {
        return true;
    }
    common::skip(
        "xarray",
        "python3 with xarray, h5netcdf and h5py is not installed (pip install xarray h5netcdf h5py)",
    );
    false
}

fn python(dir: &Path, script: &str, args: &[String]) -> String {
    let out = std::process::Command::new("python3")
        .arg("-c")
        .arg(script)
        .args(args)
        .current_dir(dir)
        .output()
        .expect("python3");
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    String::from_utf8_lossy(&out.stdout).trim().to_string()
}

#[test]
fn every_example_file_opens_in_xarray_with_every_axis_named() {
    if !have_xarray() {
        return;
    }
    let t = tempfile::tempdir().unwrap();
    let data = Path::new(env!("CARGO_MANIFEST_DIR")).join("data");
    let mut files = Vec::new();
    let mut names: Vec<_> = std::fs::read_dir(&data).unwrap().flatten().map(|e| e.path()).collect();
    names.sort();
    for p in names.iter().filter(|p| p.extension().is_some_and(|e| e == "toml")) {
        let stem = p.file_stem().unwrap().to_string_lossy().to_string();
        let Some(cmd) = command_for(&stem) else { continue };
        let out = t.path().join(format!("{stem}.h5"));
        let (code, _, err) = etde(t.path(), &[cmd, "-q", p.to_str().unwrap(), "-o", out.to_str().unwrap()]);
        assert_eq!(code, 0, "{stem}: {err}");
        files.push(out.to_string_lossy().into_owned());
    }
    assert!(files.len() >= 12, "{files:?}");
    assert_eq!(python(t.path(), CHECK, &files), "ok");
}

#[test]
fn the_merged_sweep_example_shares_one_delay_dimension_across_its_datasets() {
    if !have_xarray() {
        return;
    }
    let t = tempfile::tempdir().unwrap();
    let sweep = Path::new(env!("CARGO_MANIFEST_DIR")).join("data/sweep_example.toml");
    assert_eq!(etde(t.path(), &["batch", "-q", sweep.to_str().unwrap(), "-o", "out"]).0, 0);
    assert_eq!(etde(t.path(), &["merge", "-q", "out", "-o", "all.h5"]).0, 0);
    assert_eq!(python(t.path(), CHECK, &["all.h5".to_string()]), "ok");
    let script = r#"
import xarray as xr
sweep = ("system.A", "policy.p_event", "network.nodes")
ev = xr.open_dataset("all.h5", engine="h5netcdf", group="results/evolution")
assert ev.p_event.dims == sweep + ("d_event",), ev.p_event.dims
assert ev.variance_predicted.dims == sweep + ("d",), ev.variance_predicted.dims
assert ev.d.values.tolist() == list(range(13)) and ev.d_event.values.tolist() == list(range(1, 13))
# Every per-delay dataset of every results group is along the group's one
# d (d = 0..D) or d_event (d = 1..D): no per-dataset axis.
for g in ("evolution", "thresholds", "markov", "coupled", "stability"):
    try:
        ds = xr.open_dataset("all.h5", engine="h5netcdf", group=f"results/{g}")
    except OSError:
        continue
    for name, v in ds.data_vars.items():
        extra = [d for d in v.dims if d not in sweep]
        assert all(d in ("d", "d_event", "d_ratio", "d_fresh", "run", "run_failed", "one", "bound", "loop")
                   for d in extra), (g, name, v.dims)
    for d in ("d", "d_event"):
        if d in ds.dims:
            assert ds[d].values[0] == (0 if d == "d" else 1), (g, d)
# Coordinates select: system.A = 1.5, p_event = 0.7, nodes = 5, d = 3 is
# the stored array's [2, 2, 1, 2] (d = 1..D from index 0).
import h5py
v = ev.p_event.sel({"system.A": 1.5, "policy.p_event": 0.7, "network.nodes": 5, "d_event": 3}).item()
raw = h5py.File("all.h5", "r")["results/evolution/p_event"][2, 2, 1, 2]
assert v == raw and v > 0, (v, raw)
print("ok")
"#;
    assert_eq!(python(t.path(), script, &[]), "ok");
}
