//! `etde batch` and `etde merge` end to end: points equal lone runs bit for
//! bit, shards (also concurrent) merge to the unsharded result, resume
//! after SIGKILL and SIGTERM, failed points, partial merges, bad sweeps.

mod common;
use common::{etde, files_in, h5_dump, ids_in_parts, merged_results as results_of, write};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

const EXAMPLES: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/data");

/// A 2 × 3 thresholds sweep with a zip group (12 points in all).
fn thresholds_sweep(dir: &Path) -> PathBuf {
    write(
        dir,
        "sweep.toml",
        &format!(
            r#"command = "thresholds"
base = "{EXAMPLES}/threshold_example.toml"
[sweep]
"system.A" = [1.2, 1.5]
"policy.p_event" = {{ start = 0.6, stop = 0.9, num = 3 }}
"network.nodes" = [3, 5]
"network.persistence" = [0.5, 0.4]
zip = [["network.nodes", "network.persistence"]]
[batch]
points_per_file = 5
"#
        ),
    )
}

/// A slow sweep: 8 `evolve` points of about 0.4 s each, one per file.
fn slow_sweep(dir: &Path) -> PathBuf {
    write(
        dir,
        "slow.toml",
        &format!(
            r#"command = "evolve"
base = "{EXAMPLES}/majorization_example.toml"
[sweep]
"system.A" = {{ start = 1.5, stop = 2.5, num = 8 }}
"thresholds.delays" = [100]
"output.densities" = ["none"]
[batch]
points_per_file = 1
"#
        ),
    )
}

fn part_count(dir: &Path) -> usize {
    if !dir.is_dir() {
        return 0;
    }
    files_in(dir).iter().filter(|n| n.starts_with("part-") && n.ends_with(".h5")).count()
}

fn merged_status(path: &Path) -> Vec<u8> {
    hdf5::File::open(path).unwrap().dataset("points/status").unwrap().read_raw().unwrap()
}

#[test]
fn points_are_bit_identical_to_lone_runs_and_stack_along_the_axes() {
    let t = tempfile::tempdir().unwrap();
    let sweep = thresholds_sweep(t.path());
    let (code, out, err) = etde(t.path(), &["batch", "--list", sweep.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("12 points"), "{out}");
    assert!(out.contains("system.A (2) × policy.p_event (3) × network.nodes (2)"), "{out}");
    let (code, _, err) = etde(t.path(), &["batch", "-q", "sweep.toml", "-o", "out", "--threads", "2"]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(part_count(&t.path().join("out")), 3, "12 points, 5 per file");
    let (code, out, err) = etde(t.path(), &["merge", "out", "-o", "all.h5"]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("12 points: 12 done, 0 failed, 0 missing"), "{out}");
    let f = hdf5::File::open(t.path().join("all.h5")).unwrap();
    let delta = f.dataset("results/thresholds/delta").unwrap();
    assert_eq!(delta.shape(), vec![2, 3, 2, 12]);
    let persistence: Vec<f64> = f.dataset("sweep/network.persistence").unwrap().read_raw().unwrap();
    assert_eq!(persistence, vec![0.5, 0.4]);
    let nodes: Vec<i64> = f.dataset("sweep/network.nodes").unwrap().read_raw().unwrap();
    assert_eq!(nodes, vec![3, 5]);
    let jobs: Vec<hdf5::types::VarLenUnicode> = f.dataset("points/job").unwrap().read_raw().unwrap();
    // Lone runs of two points' stored jobs: every dataset equals its slice.
    for k in [0usize, 7] {
        let job = write(t.path(), &format!("point{k}.toml"), jobs[k].as_str());
        let lone = t.path().join(format!("point{k}.h5"));
        let (code, _, err) =
            etde(t.path(), &["thresholds", "-q", job.to_str().unwrap(), "-o", lone.to_str().unwrap()]);
        assert_eq!(code, 0, "{err}");
        let l = hdf5::File::open(&lone).unwrap();
        let mut compared = 0;
        for name in h5_dump(&lone, "thresholds")
            .keys()
            .chain(h5_dump(&lone, "network").keys())
            .chain(h5_dump(&lone, "stability").keys())
        {
            if l.dataset(name).unwrap().attr("CLASS").is_ok() {
                continue; // a dimension scale: the merged group has its own, not stacked
            }
            let mine: Vec<f64> = l.dataset(name).unwrap().read_raw().unwrap();
            let all: Vec<f64> = f.dataset(&format!("results/{name}")).unwrap().read_raw().unwrap();
            let per = all.len() / 12;
            assert_eq!(per, mine.len(), "{name}");
            let slice = &all[k * per..(k + 1) * per];
            assert!(
                mine.iter().zip(slice).all(|(a, b)| a.to_bits() == b.to_bits()),
                "{name} of point {k}: {mine:?} vs {slice:?}"
            );
            compared += 1;
        }
        assert!(compared > 20, "compared {compared} datasets");
        // Flags and counts keep the type of the point's own file.
        for name in h5_dump(&lone, "thresholds")
            .keys()
            .chain(h5_dump(&lone, "network").keys())
            .chain(h5_dump(&lone, "stability").keys())
        {
            let lone_type = l.dataset(name).unwrap().dtype().unwrap().to_descriptor().unwrap();
            let merged_type =
                f.dataset(&format!("results/{name}")).unwrap().dtype().unwrap().to_descriptor().unwrap();
            assert_eq!(lone_type, merged_type, "{name}");
        }
        let certified = l.dataset("stability/certified").unwrap().dtype().unwrap().to_descriptor().unwrap();
        assert_eq!(certified, hdf5::types::TypeDescriptor::Unsigned(hdf5::types::IntSize::U1));
        let verdict = l
            .group("stability")
            .unwrap()
            .attr("verdict")
            .unwrap()
            .read_scalar::<hdf5::types::VarLenUnicode>()
            .unwrap();
        let all: Vec<hdf5::types::VarLenUnicode> =
            f.dataset("results/stability/verdict").unwrap().read_raw().unwrap();
        assert_eq!(verdict.as_str(), all[k].as_str());
    }
    // Idempotent: merging again gives the same results.
    let (code, _, err) = etde(t.path(), &["merge", "-q", "out", "-o", "again.h5"]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(results_of(&t.path().join("all.h5")), results_of(&t.path().join("again.h5")));
    // A rerun has nothing to do.
    let (code, _, err) = etde(t.path(), &["batch", "sweep.toml", "-o", "out"]);
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("0 to run") && err.contains("12 already in"), "{err}");
    assert_eq!(part_count(&t.path().join("out")), 3);
}

#[test]
fn concurrent_shards_merge_to_the_unsharded_result() {
    let t = tempfile::tempdir().unwrap();
    thresholds_sweep(t.path());
    let (code, _, err) = etde(t.path(), &["batch", "-q", "sweep.toml", "-o", "whole", "--threads", "1"]);
    assert_eq!(code, 0, "{err}");
    let kids: Vec<_> = (0..3)
        .map(|i| {
            std::process::Command::new(env!("CARGO_BIN_EXE_etde"))
                .args([
                    "batch",
                    "-q",
                    "sweep.toml",
                    "-o",
                    "shared",
                    "--threads",
                    "1",
                    "--shard",
                    &format!("{i}/3"),
                ])
                .current_dir(t.path())
                .spawn()
                .unwrap()
        })
        .collect();
    for mut k in kids {
        assert!(k.wait().unwrap().success());
    }
    for d in ["whole", "shared"] {
        let (code, _, err) = etde(t.path(), &["merge", "-q", d, "-o", &format!("{d}.h5")]);
        assert_eq!(code, 0, "{err}");
    }
    let a = results_of(&t.path().join("whole.h5"));
    assert!(a.len() > 40);
    assert_eq!(a, results_of(&t.path().join("shared.h5")));
    // The merged files flag every non-finite value (a point's own, and the
    // merge's fill) with its meaning.
    for f in ["whole.h5", "shared.h5"] {
        let silent = common::unflagged_non_finite(&t.path().join(f));
        assert!(silent.is_empty(), "{f}: non-finite values with no `non_finite` attribute: {silent:?}");
    }
    // Finished folders keep no lock files (issue 29.10: a zero-byte
    // `.lock-shard-0of1` stayed behind).
    for d in ["whole", "shared"] {
        let locks: Vec<String> = std::fs::read_dir(t.path().join(d))
            .unwrap()
            .flatten()
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .filter(|n| n.starts_with(".lock"))
            .collect();
        assert!(locks.is_empty(), "{d}: {locks:?}");
    }
    // Slurm's variables pick the shard when --shard is not given.
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_etde"))
        .args(["batch", "sweep.toml", "-o", "env"])
        .env("SLURM_ARRAY_TASK_ID", "11")
        .env("SLURM_ARRAY_TASK_MIN", "10")
        .env("SLURM_ARRAY_TASK_COUNT", "4")
        .current_dir(t.path())
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(err.contains("shard 1/4: 3 points"), "{err}");
}

#[test]
fn ids_survive_reordered_axes_and_added_points() {
    let t = tempfile::tempdir().unwrap();
    let base = format!("base = \"{EXAMPLES}/threshold_example.toml\"\ncommand = \"thresholds\"\n");
    write(
        t.path(),
        "a.toml",
        &format!("{base}[sweep]\n\"system.A\" = [1.2, 1.5]\n\"policy.p_event\" = [0.7, 0.8]\n"),
    );
    write(
        t.path(),
        "b.toml",
        &format!("{base}[sweep]\n\"policy.p_event\" = [0.8, 0.7, 0.75]\n\"system.A\" = [1.5, 1.2]\n"),
    );
    let ids = |f: &str| -> std::collections::BTreeMap<String, String> {
        let (code, out, err) = etde(t.path(), &["batch", "--list", f]);
        assert_eq!(code, 0, "{err}");
        out.lines()
            .filter(|l| !l.starts_with('#') && l.contains("system.A"))
            .map(|l| {
                let mut w = l.split_whitespace();
                w.next();
                let id = w.next().unwrap().to_string();
                let mut coords: Vec<String> =
                    l.split("  ").last().unwrap().split(", ").map(String::from).collect();
                coords.sort();
                (coords.join(", "), id)
            })
            .collect()
    };
    let (a, b) = (ids("a.toml"), ids("b.toml"));
    assert_eq!((a.len(), b.len()), (4, 6));
    for (coords, id) in &a {
        assert_eq!(b.get(coords), Some(id), "{coords}");
    }
    // Extending a sweep reuses the stored points: only the new ones run.
    let (code, _, err) = etde(t.path(), &["batch", "-q", "a.toml", "-o", "out"]);
    assert_eq!(code, 0, "{err}");
    let (code, _, err) = etde(t.path(), &["batch", "b.toml", "-o", "out"]);
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("2 to run") && err.contains("4 already in"), "{err}");
}

#[test]
fn bad_sweeps_are_refused_before_anything_runs() {
    let t = tempfile::tempdir().unwrap();
    let base = format!("command = \"thresholds\"\nbase = \"{EXAMPLES}/threshold_example.toml\"\n");
    let cases: Vec<(String, &str)> = vec![
        (format!("{base}[sweep]\n\"policy.p_event\" = [0.5, 1.5]\n"), "point 1 (policy.p_event = 1.5)"),
        (format!("{base}[sweep]\n\"system.C\" = [1.0]\n"), "point 0 (system.C = 1.0)"),
        (format!("{base}[sweep]\n\"systems.3.A\" = [1.0]\n"), "systems.3.A"),
        (format!("{base}[sweep]\n\"system.A\" = []\n"), "at least one value"),
        (format!("{base}[sweep]\n\"system.A\" = {{ start = 1, stop = 2 }}\n"), "num"),
        (
            format!("{base}[sweep]\n\"system.A\" = {{ start = -1, stop = 2, num = 3, log = true }}\n"),
            "log range",
        ),
        (format!("{base}[sweep]\na = [1]\nb = [1, 2]\nzip = [[\"a\", \"b\"]]\n"), "same number of values"),
        (format!("{base}[sweep]\na = [1]\nzip = [[\"a\", \"c\"]]\n"), "zip"),
        (format!("{base}[batch]\npoints_per_file = 0\n"), "batch.points_per_file"),
        (format!("{base}[batch]\nthreads = 2\n"), "batch.threads"),
        (format!("{base}color = 1\n"), "color"),
        ("command = \"plot\"\n[job]\n".into(), "command"),
        ("command = \"evolve\"\n".into(), "base"),
        (format!("command = \"evolve\"\nbase = \"{}/nope.toml\"\n", t.path().display()), "nope.toml"),
    ];
    for (k, (text, needle)) in cases.iter().enumerate() {
        let name = format!("bad{k}.toml");
        write(t.path(), &name, text);
        let out = format!("out{k}");
        let (code, _, err) = etde(t.path(), &["batch", &name, "-o", &out]);
        assert_eq!(code, 2, "case {k}: {err}");
        assert!(err.contains(needle), "case {k}: wanted {needle:?} in {err}");
        assert!(!t.path().join(&out).exists(), "case {k}: nothing is created");
    }
    // An output that cannot be a folder.
    write(t.path(), "file", "x");
    thresholds_sweep(t.path());
    let (code, _, err) = etde(t.path(), &["batch", "sweep.toml", "-o", "file"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("folder"), "{err}");
    let (code, _, err) = etde(t.path(), &["batch", "sweep.toml", "-o", "file/sub"]);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("file/sub"), "{err}");
    let (code, _, err) = etde(t.path(), &["merge", "file"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("batch folder"), "{err}");
}

#[test]
fn failed_points_are_recorded_listed_and_retried() {
    let t = tempfile::tempdir().unwrap();
    // The second threshold leaves events unreachable: no steady state.
    write(
        t.path(),
        "f.toml",
        &format!(
            "command = \"evolve\"\nbase = \"{EXAMPLES}/majorization_example.toml\"\n[sweep]\n\"system.A\" = [0.5]\n\"thresholds.values\" = [[1.0], [1000.0], [2.0]]\n"
        ),
    );
    let (code, _, err) = etde(t.path(), &["batch", "f.toml", "-o", "out"]);
    assert_eq!(code, 3, "{err}");
    assert!(err.contains("no steady state"), "{err}");
    let (code, out, err) = etde(t.path(), &["merge", "out", "-o", "m.h5"]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("3 points: 2 done, 1 failed, 0 missing"), "{out}");
    assert!(out.contains("failed        1  system.A = 0.5, thresholds.values = [1000.0]"), "{out}");
    assert_eq!(merged_status(&t.path().join("m.h5")), vec![0, 1, 0]);
    let f = hdf5::File::open(t.path().join("m.h5")).unwrap();
    let p: Vec<f64> = f.dataset("results/evolution/p_event").unwrap().read_raw().unwrap();
    let per = p.len() / 3;
    assert!(p[per..2 * per].iter().all(|x| x.is_nan()) && p[..per].iter().all(|x| x.is_finite()));
    let errors: Vec<hdf5::types::VarLenUnicode> = f.dataset("points/error").unwrap().read_raw().unwrap();
    assert!(errors[1].as_str().contains("no steady state") && errors[0].as_str().is_empty());
    // A plain rerun keeps the failure; --retry-failed runs only it again.
    let (code, _, err) = etde(t.path(), &["batch", "f.toml", "-o", "out"]);
    assert_eq!(code, 3, "{err}");
    assert!(err.contains("0 to run") && err.contains("--retry-failed"), "{err}");
    let (code, _, err) = etde(t.path(), &["batch", "f.toml", "-o", "out", "--retry-failed"]);
    assert_eq!(code, 3, "{err}");
    assert!(err.contains("1 to run"), "{err}");
}

#[test]
fn a_partial_folder_merges_with_missing_points_listed() {
    let t = tempfile::tempdir().unwrap();
    thresholds_sweep(t.path());
    let (code, _, err) = etde(t.path(), &["batch", "-q", "sweep.toml", "-o", "out", "--shard", "0/2"]);
    assert_eq!(code, 0, "{err}");
    let (code, out, err) = etde(t.path(), &["merge", "out"]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("12 points: 6 done, 0 failed, 6 missing"), "{out}");
    assert!(out.contains("missing       1  system.A = 1.2, policy.p_event = 0.6, network.nodes = 5, network.persistence = 0.4"), "{out}");
    let st = merged_status(&t.path().join("out/merged.h5"));
    assert_eq!(st, (0..12).map(|k| if k % 2 == 0 { 0 } else { 2 }).collect::<Vec<u8>>());
    // A uint8 flag with missing points is float64 with NaN there, and
    // says so.
    let f = hdf5::File::open(t.path().join("out/merged.h5")).unwrap();
    let c = f.dataset("results/stability/certified").unwrap();
    assert_eq!(
        c.dtype().unwrap().to_descriptor().unwrap(),
        hdf5::types::TypeDescriptor::Float(hdf5::types::FloatSize::U8)
    );
    let why = c.attr("stored_as").unwrap().read_scalar::<hdf5::types::VarLenUnicode>().unwrap();
    assert!(why.as_str().contains("uint8 in each point's own file"), "{why}");
    let v: Vec<f64> = c.read_raw().unwrap();
    assert!(v.iter().enumerate().all(|(k, x)| (k % 2 == 1) == x.is_nan()), "{v:?}");
}

/// Start the slow sweep; wait until `parts` part files exist.
fn start_slow(dir: &Path, parts: usize) -> std::process::Child {
    let child = std::process::Command::new(env!("CARGO_BIN_EXE_etde"))
        .args(["batch", "slow.toml", "-o", "out", "--threads", "1"])
        .current_dir(dir)
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let t0 = Instant::now();
    while part_count(&dir.join("out")) < parts {
        assert!(t0.elapsed() < Duration::from_secs(60), "no part files appeared");
        std::thread::sleep(Duration::from_millis(20));
    }
    child
}

#[test]
fn sigkill_and_sigterm_lose_at_most_the_points_in_flight() {
    let t = tempfile::tempdir().unwrap();
    slow_sweep(t.path());
    // Reference: an uninterrupted run.
    let (code, _, err) = etde(t.path(), &["batch", "-q", "slow.toml", "-o", "ref", "--threads", "1"]);
    assert_eq!(code, 0, "{err}");
    let (code, _, err) = etde(t.path(), &["merge", "-q", "ref", "-o", "ref.h5"]);
    assert_eq!(code, 0, "{err}");
    // SIGKILL (our own child, by PID) mid-run: whole part files only.
    let mut child = start_slow(t.path(), 2);
    child.kill().unwrap();
    child.wait().unwrap();
    let done = part_count(&t.path().join("out"));
    assert!((2..8).contains(&done), "{done} parts");
    // SIGTERM (preemption, a time limit) and SIGUSR1 (Slurm's warning before
    // the limit): a clean stop within seconds, exit 75, completed points kept.
    let mut done = done;
    for (sig, num) in [("-TERM", 15), ("-USR1", 10)] {
        let mut child = start_slow(t.path(), done + 1);
        let t0 = Instant::now();
        let st = std::process::Command::new("kill").args([sig, &child.id().to_string()]).status().unwrap();
        assert!(st.success());
        let status = child.wait().unwrap();
        assert!(t0.elapsed() < Duration::from_secs(5), "stopped in {:?}", t0.elapsed());
        let mut err = String::new();
        std::io::Read::read_to_string(child.stderr.as_mut().unwrap(), &mut err).unwrap();
        assert_eq!(status.code(), Some(75), "{err}");
        assert!(err.contains(&format!("stopped by signal {num}")), "{err}");
        let now = part_count(&t.path().join("out"));
        assert!(now > done, "completed points are written");
        done = now;
        if done >= 7 {
            break;
        }
    }
    // Resume: the rest runs; no point is stored twice; the merge equals the
    // uninterrupted run's.
    let (code, _, err) = etde(t.path(), &["batch", "slow.toml", "-o", "out", "--threads", "1"]);
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("already in"), "{err}");
    let ids = ids_in_parts(&t.path().join("out"));
    let mut uniq = ids.clone();
    uniq.sort();
    uniq.dedup();
    assert_eq!((ids.len(), uniq.len()), (8, 8), "{ids:?}");
    assert!(files_in(&t.path().join("out")).iter().all(|n| !n.contains(".tmp-")), "no temporaries left");
    let (code, _, err) = etde(t.path(), &["merge", "-q", "out", "-o", "out.h5"]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(results_of(&t.path().join("ref.h5")), results_of(&t.path().join("out.h5")));
}

#[test]
fn merged_files_open_in_xarray_with_named_dimensions() {
    let probe = std::process::Command::new("python3").args(["-c", "import xarray, h5netcdf, h5py"]).output();
    if !matches!(&probe, Ok(o) if o.status.success()) {
        return common::skip(
            "xarray",
            "python3 with xarray, h5netcdf and h5py is not installed (pip install xarray h5netcdf h5py)",
        );
    }
    let t = tempfile::tempdir().unwrap();
    thresholds_sweep(t.path());
    assert_eq!(etde(t.path(), &["batch", "-q", "sweep.toml", "-o", "out"]).0, 0);
    assert_eq!(etde(t.path(), &["merge", "-q", "out", "-o", "all.h5"]).0, 0);
    let script = r#"
import xarray as xr
ds = xr.open_dataset("all.h5", engine="h5netcdf", group="results/thresholds")
assert ds.delta.dims[:3] == ("system.A", "policy.p_event", "network.nodes"), ds.delta.dims
assert list(ds["network.persistence"].values) == [0.5, 0.4]
v = ds.delta.sel({"system.A": 1.5, "policy.p_event": 0.75, "network.nodes": 5}).values
assert v.shape == (12,) and (v > 0).all(), v
p = xr.open_dataset("all.h5", engine="h5netcdf", group="points")
assert p.status.dims == ("system.A", "policy.p_event", "network.nodes")
assert int(p.status.sum()) == 0
print("ok")
"#;
    let out =
        std::process::Command::new("python3").args(["-c", script]).current_dir(t.path()).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
}

#[test]
fn a_full_disk_is_a_clear_error_and_leaves_whole_files_only() {
    let t = tempfile::tempdir().unwrap();
    let mnt = t.path().join("small");
    let Some(_guard) = common::mount_tmpfs(&mnt, "size=256k") else {
        common::skip("tmpfs", "cannot mount a small tmpfs here (needs root); a full disk is not simulated");
        return;
    };
    thresholds_sweep(t.path());
    std::fs::write(
        t.path().join("sweep.toml"),
        std::fs::read_to_string(t.path().join("sweep.toml"))
            .unwrap()
            .replace("points_per_file = 5", "points_per_file = 2"),
    )
    .unwrap();
    let out = mnt.join("out");
    let (code, _, err) =
        etde(t.path(), &["batch", "sweep.toml", "-o", out.to_str().unwrap(), "--threads", "1"]);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("No space left on device"), "{err}");
    let names = files_in(&out);
    assert!(names.iter().all(|n| !n.contains(".tmp-")), "{names:?}");
    let parts: Vec<&String> = names.iter().filter(|n| n.starts_with("part-")).collect();
    for p in &parts {
        let f = hdf5::File::open(out.join(p)).expect("every part file is whole");
        assert_eq!(f.dataset("points/id").unwrap().shape(), vec![2]);
    }
}

#[test]
fn a_second_process_on_the_same_shard_is_refused() {
    let t = tempfile::tempdir().unwrap();
    slow_sweep(t.path());
    let mut first = start_slow(t.path(), 1);
    let (code, _, err) = etde(t.path(), &["batch", "slow.toml", "-o", "out", "--threads", "1"]);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("shard 0/1 is already running"), "{err}");
    // A shard that overlaps the running one (the whole sweep) is refused
    // too (issue 18.18: no point computed twice); see tests/batch_reliability.rs.
    let (code, _, err) =
        etde(t.path(), &["batch", "-q", "slow.toml", "-o", "out", "--threads", "1", "--shard", "1/4"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("shard 0/1"), "{err}");
    first.kill().unwrap();
    first.wait().unwrap();
}
