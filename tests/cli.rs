//! `etde evolve` end to end: the default run, job files, the HDF5 layout,
//! and bad input (clear error naming the key, non-zero exit, no output).
#![allow(clippy::needless_range_loop)]

mod common;

use common::{etde, files_in};
use std::path::Path;

fn read_attr(loc: &hdf5::Location, name: &str) -> String {
    let a = loc.attr(name).unwrap_or_else(|_| panic!("attribute {name}"));
    a.read_scalar::<hdf5::types::VarLenUnicode>().unwrap().as_str().to_string()
}

#[test]
fn default_run_writes_the_documented_layout() {
    let dir = tempfile::tempdir().unwrap();
    let (code, stdout, stderr) = etde(dir.path(), &["evolve"]);
    assert_eq!(code, 0, "stderr: {stderr}");
    assert!(stderr.contains("built-in default"), "must say it runs the default: {stderr}");
    assert!(stdout.contains("p_event") && stdout.contains("0.317310507862914"), "{stdout}");
    assert_eq!(files_in(dir.path()), vec!["majorization_example.h5".to_string()]);
    let f = hdf5::File::open(dir.path().join("majorization_example.h5")).unwrap();
    assert!(read_attr(&f, "job_toml").contains("busy = 0.6"));
    assert_eq!(read_attr(&f, "etde_version"), env!("CARGO_PKG_VERSION"));
    for (name, len) in [
        ("evolution/p_event", 6),
        ("evolution/p_event_error_estimate", 6),
        ("evolution/variance_predicted", 7),
        ("evolution/variance_predicted_error_estimate", 7),
        ("evolution/variance_bound", 7),
        ("evolution/mass_outside_grid_bound", 7),
        ("markov/pi_idle", 7),
        ("thresholds/delta", 6),
        ("network/delivery", 1),
        ("network/busy", 1),
        ("network/reliability", 1),
    ] {
        let ds = f.dataset(name).unwrap_or_else(|_| panic!("{name}"));
        assert_eq!(ds.shape(), vec![len], "{name}");
        assert!(!read_attr(&ds, "units").is_empty(), "{name} units");
        assert!(!read_attr(&ds, "description").is_empty(), "{name} description");
    }
    let p: Vec<f64> = f.dataset("evolution/p_event").unwrap().read_raw().unwrap();
    assert!((p[0] - 0.317_310_507_862_914_15).abs() < 1e-10);
    let pi: Vec<f64> = f.dataset("markov/pi_idle").unwrap().read_raw().unwrap();
    let tail: f64 = f.dataset("markov/tail_mass").unwrap().read_scalar().unwrap();
    assert!((pi.iter().sum::<f64>() + tail - 1.0).abs() < 1e-14);
    for d in 0..=6 {
        let x: Vec<f64> = f.dataset(&format!("density/d_{d}/x")).unwrap().read_raw().unwrap();
        let phi: Vec<f64> = f.dataset(&format!("density/d_{d}/phi")).unwrap().read_raw().unwrap();
        assert_eq!(x.len(), phi.len());
        let h = x[1] - x[0];
        let mass: f64 = phi.iter().sum::<f64>() * h;
        assert!((mass - 1.0).abs() < 1e-12, "d = {d}: mass {mass}");
        if d >= 1 {
            let ev: Vec<f64> = f.dataset(&format!("density/d_{d}/phi_event")).unwrap().read_raw().unwrap();
            assert_eq!(ev.len(), f.dataset(&format!("density/d_{d}/x_cut")).unwrap().size());
        }
    }
}

#[test]
fn job_file_with_output_path() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("neg.toml"),
        "[system]\nA = -0.8\nnoise_cov = 2.0\n[network]\ndelivery = 0.7\n[thresholds]\nvalues = [0.5, 1.0, 1.5]\ndelays = 5\n",
    )
    .unwrap();
    let (code, stdout, stderr) = etde(dir.path(), &["evolve", "neg.toml", "-o", "res.h5"]);
    assert_eq!(code, 0, "{stderr}");
    assert!(!stderr.contains("built-in default"));
    assert!(stdout.contains("D = 5"));
    let f = hdf5::File::open(dir.path().join("res.h5")).unwrap();
    let delta: Vec<f64> = f.dataset("thresholds/delta").unwrap().read_raw().unwrap();
    assert_eq!(delta, vec![0.5, 1.0, 1.5, 1.5, 1.5]);
    assert!(f.dataset("network/busy").is_err(), "no busy dataset when delivery is given");
}

/// Each bad job: (file text, words the error must contain).
const BAD: &[(&str, &[&str])] = &[
    ("[system]\nA = 2.0\nnoise_cov = 1.0\nfoo = 3\n[network]\ndelivery = 0.4\n[thresholds]\nvalues = [1.0]\n", &["unknown field", "foo"]),
    ("[sytem]\nA = 2.0\n", &["unknown field", "sytem"]),
    ("[system]\nA = 2.0\nnoise_cov = 0.0\n[network]\ndelivery = 0.4\n[thresholds]\nvalues = [1.0]\n", &["system.noise_cov", "> 0"]),
    ("[system]\nA = 2.0\nnoise_cov = -1.0\n[network]\ndelivery = 0.4\n[thresholds]\nvalues = [1.0]\n", &["system.noise_cov"]),
    ("[system]\nA = nan\nnoise_cov = 1.0\n[network]\ndelivery = 0.4\n[thresholds]\nvalues = [1.0]\n", &["system.A", "finite"]),
    ("[system]\nA = inf\nnoise_cov = 1.0\n[network]\ndelivery = 0.4\n[thresholds]\nvalues = [1.0]\n", &["system.A"]),
    ("[system]\nA = 1.0\nnoise_cov = nan\n[network]\ndelivery = 0.4\n[thresholds]\nvalues = [1.0]\n", &["system.noise_cov"]),
    ("[system]\nA = [[1.0, 2.0]]\nnoise_cov = 1.0\n[network]\ndelivery = 0.4\n[thresholds]\nvalues = [1.0]\n", &["system.A", "square"]),
    ("[system]\nA = 2.0\nnoise_cov = 1.0\n[network]\nbusy = 1.0\npersistence = 1.0\n[thresholds]\nvalues = [1.0]\n", &["network.busy", "[0, 1)"]),
    ("[system]\nA = 2.0\nnoise_cov = 1.0\n[network]\nbusy = -0.1\npersistence = 1.0\n[thresholds]\nvalues = [1.0]\n", &["network.busy"]),
    ("[system]\nA = 2.0\nnoise_cov = 1.0\n[network]\nbusy = 0.5\npersistence = 0.0\n[thresholds]\nvalues = [1.0]\n", &["network.persistence", "(0, 1]"]),
    ("[system]\nA = 2.0\nnoise_cov = 1.0\n[network]\nbusy = 0.5\npersistence = 1.5\n[thresholds]\nvalues = [1.0]\n", &["network.persistence"]),
    ("[system]\nA = 2.0\nnoise_cov = 1.0\n[network]\nbusy = 0.5\n[thresholds]\nvalues = [1.0]\n", &["network.persistence", "missing"]),
    ("[system]\nA = 2.0\nnoise_cov = 1.0\n[network]\ndelivery = 1.5\n[thresholds]\nvalues = [1.0]\n", &["network.delivery", "(0, 1]"]),
    ("[system]\nA = 2.0\nnoise_cov = 1.0\n[network]\ndelivery = 0.4\nbusy = 0.6\n[thresholds]\nvalues = [1.0]\n", &["network.busy", "not both"]),
    ("[system]\nA = 2.0\nnoise_cov = 1.0\n[network]\ndelivery = 0.4\n[thresholds]\nvalues = [0.0]\n", &["thresholds.values.1", "> 0"]),
    ("[system]\nA = 2.0\nnoise_cov = 1.0\n[network]\ndelivery = 0.4\n[thresholds]\nvalues = [1.0, -2.0]\n", &["thresholds.values.2"]),
    ("[system]\nA = 2.0\nnoise_cov = 1.0\n[network]\ndelivery = 0.4\n[thresholds]\nvalues = [1.0]\ndelays = 0\n", &["thresholds.delays", "1..="]),
    ("[system]\nA = 2.0\nnoise_cov = 1.0\n[network]\ndelivery = 0.4\n[thresholds]\nvalues = [1.0, 2.0, 3.0]\ndelays = 2\n", &["thresholds.values", "at most delays"]),
    ("[[systems]]\nA = 2.0\nnoise_cov = 1.0\n[network]\nnodes = 2\nattempts = 10\npersistence = 0.4\n[thresholds]\nvalues = [1.0]\n", &["network.nodes", "number of [[systems]]"]),
    ("[[systems]]\nA = 2.0\nnoise_cov = 1.0\nthresholds = { values = [1.0, -1.0] }\n[network]\npersistence = 0.4\n", &["systems.1.thresholds.values.2"]),
    ("[system]\nA = 2.0\nnoise_cov = 1.0\n[network]\nattempts = 10\npersistence = 0.4\n[thresholds]\nvalues = [1.0]\n", &["network.nodes", "missing"]),
    ("[system]\nA = 2.0\nnoise_cov = 1.0\n[network]\ndelivery = 0.4\n", &["thresholds", "missing"]),
    ("[system]\nA = 2.0\nnoise_cov = 1.0\n[network]\ndelivery = 0.4\n[thresholds]\nvalues = [1.0]\n[numerics]\npanel_nodes = 1\n", &["numerics.panel_nodes"]),
    ("[system]\nA = 2.0\nnoise_cov = 1.0\n[network\ndelivery = 0.4\n", &["not valid", "line"]),
    ("[system]\nA = \"two\"\nnoise_cov = 1.0\n", &["not valid"]),
];

#[test]
fn bad_input_is_rejected_with_the_key_and_nothing_is_written() {
    for (i, (text, words)) in BAD.iter().enumerate() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join("job.toml"), text).unwrap();
        let (code, _, stderr) = etde(dir.path(), &["evolve", "job.toml", "-o", "out.h5"]);
        assert_eq!(code, 2, "case {i}: exit code {code}, stderr {stderr}");
        for w in *words {
            assert!(stderr.contains(w), "case {i}: error must mention {w:?}: {stderr}");
        }
        assert_eq!(files_in(dir.path()), vec!["job.toml".to_string()], "case {i}: something was written");
    }
}

#[test]
fn missing_job_file_is_an_error() {
    let dir = tempfile::tempdir().unwrap();
    let (code, _, stderr) = etde(dir.path(), &["evolve", "nope.toml"]);
    assert_eq!(code, 2);
    assert!(stderr.contains("nope.toml"), "{stderr}");
    assert!(files_in(dir.path()).is_empty());
}

#[test]
fn unwritable_output_is_an_error_and_leaves_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let (code, _, stderr) = etde(dir.path(), &["evolve", "-o", "no/such/folder/out.h5"]);
    // A missing output folder is bad input, said in words (issue 18.13).
    assert_eq!(code, 2, "{stderr}");
    assert!(
        stderr.contains("output folder no/such/folder does not exist") && stderr.contains("out.h5"),
        "{stderr}"
    );
    assert!(files_in(dir.path()).is_empty());
}

#[test]
fn batch_and_merge_need_their_inputs() {
    let dir = tempfile::tempdir().unwrap();
    let (code, _, stderr) = etde(dir.path(), &["batch"]);
    assert_eq!(code, 2);
    assert!(stderr.contains("<SWEEP>"), "{stderr}");
    let (code, _, stderr) = etde(dir.path(), &["merge"]);
    assert_eq!(code, 2);
    assert!(stderr.contains("<DIR>"), "{stderr}");
    assert!(files_in(dir.path()).is_empty());
}

#[test]
fn failure_during_the_computation_leaves_no_partial_file() {
    // Valid input whose grid would exceed numerics.max_points: the writer is
    // already open when the engine fails, and its temporary file must go.
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("big.toml"),
        "[system]\nA = 2.0\nnoise_cov = 1.0\n[network]\ndelivery = 0.4\n[thresholds]\nvalues = [1.0]\ndelays = 6\n[numerics]\nmax_points = 600\n",
    )
    .unwrap();
    let (code, _, stderr) = etde(dir.path(), &["evolve", "big.toml"]);
    assert_eq!(code, 1, "{stderr}");
    assert!(stderr.contains("numerics.max_points"), "{stderr}");
    assert_eq!(files_in(dir.path()), vec!["big.toml".to_string()]);
}

#[test]
fn every_example_job_in_data_runs() {
    let data = Path::new(env!("CARGO_MANIFEST_DIR")).join("data");
    let mut n = 0;
    for entry in std::fs::read_dir(&data).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().and_then(|e| e.to_str()) != Some("toml") {
            continue;
        }
        let dir = tempfile::tempdir().unwrap();
        let name = path.file_name().unwrap().to_string_lossy().into_owned();
        if name.starts_with("sweep") {
            let (code, _, stderr) = etde(dir.path(), &["batch", path.to_str().unwrap(), "-o", "x", "-q"]);
            assert_eq!(code, 0, "{}: {stderr}", path.display());
            let (code, _, stderr) = etde(dir.path(), &["merge", "x", "-o", "x.h5", "-q"]);
            assert_eq!(code, 0, "{}: {stderr}", path.display());
            assert!(dir.path().join("x.h5").exists());
            n += 1;
            continue;
        }
        let cmd = common::command_for(&name).expect("a single job");
        let (code, _, stderr) = etde(dir.path(), &[cmd, path.to_str().unwrap(), "-o", "x.h5", "-q"]);
        assert_eq!(code, 0, "{}: {stderr}", path.display());
        assert!(dir.path().join("x.h5").exists());
        let silent = common::unflagged_non_finite(&dir.path().join("x.h5"));
        assert!(
            silent.is_empty(),
            "{}: non-finite values with no `non_finite` attribute: {silent:?}",
            path.display()
        );
        n += 1;
    }
    assert!(n >= 3, "expected the example jobs in data/");
}

#[test]
fn built_in_default_is_the_data_file() {
    let text =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("data/majorization_example.toml"))
            .unwrap();
    assert_eq!(text, etde::config::MAJORIZATION_EXAMPLE);
}

#[test]
fn auto_horizon_and_density_selection_end_to_end() {
    let dir = tempfile::tempdir().unwrap();
    let job = "[system]\nA = 2.0\nnoise_cov = 1.0\n[network]\nbusy = 0.6\npersistence = 1.0\n\
               [thresholds]\nvalues = [1.0]\ndelays = \"auto\"\n[output]\ndensities = [0, 3]\n";
    std::fs::write(dir.path().join("auto.toml"), job).unwrap();
    let (code, stdout, stderr) = etde(dir.path(), &["evolve", "auto.toml", "-o", "auto.h5"]);
    assert_eq!(code, 0, "{stderr}");
    assert!(stdout.contains("chosen by delays = \"auto\""), "{stdout}");
    let f = hdf5::File::open(dir.path().join("auto.h5")).unwrap();
    let auto: Vec<u8> = f.dataset("markov/delays_auto").unwrap().read_raw().unwrap();
    assert_eq!(auto, vec![1]);
    let h: f64 = f.dataset("markov/horizon_error_estimate").unwrap().read_scalar().unwrap();
    let e: f64 = f.dataset("markov/reliability_error_estimate").unwrap().read_scalar().unwrap();
    assert!(h > 0.0 && h <= 1e-12 && e >= h, "{h:e} {e:e}");
    let d = f.dataset("evolution/p_event").unwrap().size();
    assert!(d > 6, "D = {d}");
    // Only the selected densities are written.
    let group = f.group("density").unwrap();
    let mut names = group.member_names().unwrap();
    names.sort();
    assert_eq!(names, vec!["d_0".to_string(), "d_3".to_string()]);

    // "none", and bad values name the key.
    let none = job.replace("densities = [0, 3]", "densities = \"none\"");
    std::fs::write(dir.path().join("none.toml"), none).unwrap();
    let (code, _, stderr) = etde(dir.path(), &["evolve", "none.toml", "-o", "none.h5"]);
    assert_eq!(code, 0, "{stderr}");
    assert!(hdf5::File::open(dir.path().join("none.h5")).unwrap().group("density").is_err());
    for (bad, key) in [
        (job.replace("densities = [0, 3]", "densities = \"some\""), "output.densities"),
        (job.replace("delays = \"auto\"", "delays = \"forever\""), "thresholds.delays"),
        (format!("{job}[numerics]\nhorizon_tol = 0.5\n"), "numerics.horizon_tol"),
        (format!("{job}[numerics]\nwindow_points = 8\n"), "numerics.window_points"),
    ] {
        std::fs::write(dir.path().join("bad.toml"), bad).unwrap();
        let (code, _, stderr) = etde(dir.path(), &["evolve", "bad.toml", "-o", "bad.h5"]);
        assert_eq!(code, 2, "{key}: {stderr}");
        assert!(stderr.contains(key), "{key}: {stderr}");
        assert!(!dir.path().join("bad.h5").exists());
    }
}

/// Issue 32.4 / 30.5: every job command takes `--threads N` (checked
/// against [1, 4096], exit 2 naming it), records the threads it ran with
/// (root attribute `threads`), and gives the same bits with one thread as
/// with two (`design`, 4.6 s a run, is covered by the batch and Python
/// determinism tests).
#[test]
fn every_job_command_takes_threads_and_gives_the_same_bits() {
    let dir = tempfile::tempdir().unwrap();
    let data = concat!(env!("CARGO_MANIFEST_DIR"), "/data");
    let jobs = [
        ("evolve", "majorization_example.toml"),
        ("thresholds", "threshold_coupled.toml"),
        ("majorize", "majorize_example.toml"),
        ("region", "region_example.toml"),
        ("region", "region_coupled.toml"),
        ("simulate", "simulate_example.toml"),
        ("rate", "rate_example.toml"),
        ("evolve", "order2_example.toml"),
    ];
    for (k, (cmd, file)) in jobs.iter().enumerate() {
        let job = format!("{data}/{file}");
        let mut dumps = Vec::new();
        for t in ["1", "2"] {
            let out = dir.path().join(format!("{k}_{t}.h5"));
            let (code, _, err) =
                etde(dir.path(), &[cmd, &job, "-q", "--threads", t, "-o", out.to_str().unwrap()]);
            assert_eq!(code, 0, "{cmd} {file} --threads {t}: {err}");
            let f = hdf5::File::open(&out).unwrap();
            assert_eq!(read_attr(&f, "threads"), t, "{cmd} {file}");
            dumps.push(common::results_of(&out));
        }
        assert!(!dumps[0].is_empty(), "{cmd} {file}: nothing compared");
        for (name, v) in &dumps[0] {
            assert_eq!(Some(v), dumps[1].get(name), "{cmd} {file}: {name} differs between 1 and 2 threads");
        }
    }
    for bad in ["0", "-3", "4097", "1e3", "x"] {
        let (code, _, err) = etde(dir.path(), &["evolve", "-q", "--threads", bad, "-o", "bad.h5"]);
        assert_eq!(code, 2, "--threads {bad}: {err}");
        assert!(err.contains("--threads"), "--threads {bad}: {err}");
        assert!(!dir.path().join("bad.h5").exists());
    }
}

/// Issue 31.3: `etde completions <shell>` and `etde manpage` come from the
/// same clap definitions as the parser: the bash script completes every
/// command, the man page has a section per command and renders with
/// `man -l` (where `man` is installed: CI's machine has it), and
/// `--version` names the commit.
#[test]
fn completions_man_page_and_version_come_from_the_clap_definitions() {
    let dir = tempfile::tempdir().unwrap();
    let commands: Vec<&str> =
        etde::commands::REGISTRY.iter().map(|c| c.spec().name).chain(["batch", "merge"]).collect();
    let (code, bash, err) = etde(dir.path(), &["completions", "bash"]);
    assert_eq!(code, 0, "{err}");
    for c in &commands {
        assert!(
            bash.contains(&format!("etde__{c}")) || bash.contains(&format!(" {c} ")),
            "bash completes {c}"
        );
    }
    assert!(bash.contains("--threads") && bash.contains("--plot"), "options are completed");
    for shell in ["zsh", "fish"] {
        let (code, text, err) = etde(dir.path(), &["completions", shell]);
        assert_eq!(code, 0, "{shell}: {err}");
        assert!(text.contains("thresholds"), "{shell}");
    }
    let (code, _, err) = etde(dir.path(), &["completions", "tcsh"]);
    assert_eq!(code, 2, "an unknown shell is a usage error: {err}");
    let (code, roff, err) = etde(dir.path(), &["manpage"]);
    assert_eq!(code, 0, "{err}");
    assert!(roff.starts_with(".ie") && roff.contains(".TH etde 1"), "{}", &roff[..200.min(roff.len())]);
    for c in &commands {
        assert!(roff.contains(&format!(".SH \"ETDE {}\"", c.to_uppercase())), "a section for {c}");
    }
    let page = dir.path().join("etde.1");
    std::fs::write(&page, &roff).unwrap();
    match std::process::Command::new("man")
        .arg("-l")
        .arg(&page)
        .env("MANPAGER", "cat")
        .env("COLUMNS", "100")
        .output()
    {
        Ok(o) => {
            let text = String::from_utf8_lossy(&o.stdout);
            assert!(o.status.success(), "man -l: {}", String::from_utf8_lossy(&o.stderr));
            assert!(text.contains("ETDE THRESHOLDS") && text.contains("--threads"), "{text}");
        }
        Err(e) => common::skip("man", &format!("rendering with man -l (man is not installed: {e})")),
    }
    let (code, version, _) = etde(dir.path(), &["--version"]);
    assert_eq!(code, 0);
    assert!(version.starts_with(&format!("etde {} (commit ", env!("CARGO_PKG_VERSION"))), "{version}");
}
