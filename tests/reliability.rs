//! Output safety, signals and concurrency (`docs/guide/src/reliability.md`): refusal of
//! non-regular and input paths (made inside the test's temp folder only),
//! symlinks written through with the target's mode kept, all files of a
//! run together or none, temp files removed on SIGINT/SIGTERM/SIGHUP and
//! stale ones of killed runs cleaned, concurrent runs never mixed. Only
//! processes started here are signalled, by PID.

mod common;

use common::{etde, files_in};
use std::path::Path;
use std::process::{Command, Stdio};

fn no_temps(dir: &Path) {
    let left: Vec<String> = files_in(dir).into_iter().filter(|n| n.contains(".tmp-")).collect();
    assert!(left.is_empty(), "temporary files left: {left:?}");
}

const JOB: &str = "[system]\nA = 2.0\nnoise_cov = 1.0\n[network]\nbusy = 0.6\npersistence = 1.0\n\
                   [thresholds]\nvalues = [1.0]\ndelays = 6\n";

#[test]
fn non_regular_and_input_outputs_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::write(d.join("job.toml"), JOB).unwrap();
    std::fs::create_dir(d.join("folder")).unwrap();
    let fifo = d.join("fifo");
    assert!(Command::new("mkfifo").arg(&fifo).status().unwrap().success());
    std::fs::create_dir(d.join("p_densities.png")).unwrap();
    for (args, says) in [
        (vec!["evolve", "job.toml", "-o", "folder"], "is a folder"),
        (vec!["evolve", "job.toml", "-o", "fifo"], "not a regular file"),
        (vec!["evolve", "job.toml", "-o", "job.toml"], "overwrite an input"),
        (vec!["thresholds", "-o", "res.csv"], "other output"),
        (vec!["evolve", "job.toml", "-o", "p.h5", "--plot"], "p_densities.png is a folder"),
        (vec!["evolve", "fifo"], "regular file"),
    ] {
        let (code, _, stderr) = etde(d, &args);
        assert_eq!(code, 2, "{args:?}: {stderr}");
        assert!(stderr.contains(says), "{args:?}: {stderr}");
    }
    assert_eq!(std::fs::read_to_string(d.join("job.toml")).unwrap(), JOB);
    assert_eq!(files_in(d), vec!["fifo", "folder", "job.toml", "p_densities.png"]);
}

#[test]
fn symlinks_are_written_through_and_modes_kept() {
    use std::os::unix::fs::PermissionsExt;
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::write(d.join("job.toml"), JOB).unwrap();
    std::fs::create_dir(d.join("t")).unwrap();
    std::fs::write(d.join("t/target.h5"), b"old").unwrap();
    std::fs::set_permissions(d.join("t/target.h5"), std::fs::Permissions::from_mode(0o600)).unwrap();
    std::os::unix::fs::symlink("t/target.h5", d.join("link.h5")).unwrap();
    let (code, _, stderr) = etde(d, &["evolve", "job.toml", "-o", "link.h5", "-q"]);
    assert_eq!(code, 0, "{stderr}");
    assert!(std::fs::symlink_metadata(d.join("link.h5")).unwrap().file_type().is_symlink());
    let m = std::fs::metadata(d.join("t/target.h5")).unwrap();
    assert_eq!(m.permissions().mode() & 0o777, 0o600);
    assert!(m.len() > 1000);
    hdf5::File::open(d.join("link.h5")).unwrap();
    no_temps(d);
    no_temps(&d.join("t"));
}

#[test]
fn a_closed_stdout_writes_nothing_and_fails() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::write(d.join("job.toml"), JOB).unwrap();
    let mut child = Command::new(env!("CARGO_BIN_EXE_etde"))
        .args(["evolve", "job.toml", "-o", "a.h5"])
        .current_dir(d)
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    drop(child.stdout.take()); // the reader goes away, like `| head -0`
    let status = child.wait().unwrap();
    assert_eq!(status.code(), Some(1));
    assert!(!d.join("a.h5").exists());
    no_temps(d);
}

#[test]
fn signals_remove_temporary_files_with_the_conventional_exit_codes() {
    // A job that runs a few seconds: A = 1 over 20000 delays whose
    // thresholds alternate (so no stationary fill shortens it).
    let values: Vec<&str> = (0..20000).map(|k| if k % 2 == 0 { "1.0" } else { "1.1" }).collect();
    let long = format!(
        "[system]\nA = 1.0\nnoise_cov = 1.0\n[network]\ndelivery = 0.5\n\
         [thresholds]\nvalues = [{}]\ndelays = 20000\n[output]\ndensities = \"none\"\n",
        values.join(", ")
    );
    let long = long.as_str();
    for (sig, code) in [("INT", 130), ("TERM", 143), ("HUP", 129)] {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path();
        std::fs::write(d.join("long.toml"), long).unwrap();
        let mut child = Command::new(env!("CARGO_BIN_EXE_etde"))
            .args(["evolve", "long.toml", "-o", "out.h5", "-q"])
            .current_dir(d)
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        // Wait for the temporary HDF5 file, then signal our own child by PID.
        let t0 = std::time::Instant::now();
        while !files_in(d).iter().any(|n| n.contains(".tmp-")) {
            assert!(t0.elapsed().as_secs() < 20, "no temporary file appeared");
            std::thread::sleep(std::time::Duration::from_millis(20));
        }
        std::thread::sleep(std::time::Duration::from_millis(100));
        let pid = child.id().to_string();
        assert!(Command::new("kill").args([&format!("-{sig}"), &pid]).status().unwrap().success());
        let status = child.wait().unwrap();
        assert_eq!(status.code(), Some(code), "SIG{sig}");
        assert!(!d.join("out.h5").exists());
        no_temps(d);
    }
}

#[test]
fn stale_temporary_files_of_killed_runs_are_cleaned() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::write(d.join("job.toml"), JOB).unwrap();
    // A PID that does not exist (above the kernel's pid_max) and a live one
    // (this test process): only the dead one's temp is removed.
    std::fs::write(d.join("out.tmp-4194305.h5"), b"stale").unwrap();
    let live = format!("out.tmp-{}.h5", std::process::id());
    std::fs::write(d.join(&live), b"in use").unwrap();
    let (code, _, stderr) = etde(d, &["evolve", "job.toml", "-o", "out.h5", "-q"]);
    assert_eq!(code, 0, "{stderr}");
    assert!(!d.join("out.tmp-4194305.h5").exists());
    assert!(d.join(&live).exists());
    assert!(d.join("out.h5").exists());
}

#[test]
fn concurrent_runs_to_one_output_never_mix() {
    // Two thresholds jobs (different plants) race to the same -o many times:
    // the HDF5 file and the CSV beside it must always come from one job.
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let job = |a: f64| {
        format!(
            "[system]\nA = {a}\nnoise_cov = 1.0\n[network]\ndelivery = 0.9\n\
             [policy]\nkind = \"constant\"\np_event = 0.8\n[thresholds]\ndelays = 4\n"
        )
    };
    std::fs::write(d.join("a.toml"), job(1.5)).unwrap();
    std::fs::write(d.join("b.toml"), job(0.5)).unwrap();
    for _ in 0..12 {
        let spawn = |j: &str| {
            Command::new(env!("CARGO_BIN_EXE_etde"))
                .args(["thresholds", j, "-o", "out.h5", "-q"])
                .current_dir(d)
                .spawn()
                .unwrap()
        };
        let (mut x, mut y) = (spawn("a.toml"), spawn("b.toml"));
        assert!(x.wait().unwrap().success() && y.wait().unwrap().success());
        let f = hdf5::File::open(d.join("out.h5")).unwrap();
        let delta: Vec<f64> = f.dataset("thresholds/delta").unwrap().read_raw().unwrap();
        let csv = std::fs::read_to_string(d.join("out.csv")).unwrap();
        let first: f64 = csv.lines().nth(1).unwrap().split(',').nth(2).unwrap().parse().unwrap();
        assert!(
            (first - delta[0]).abs() < 1e-15,
            "HDF5 from one job, CSV from the other: {first} vs {}",
            delta[0]
        );
        no_temps(d);
    }
}

/// A small simulate job (quick), with `extra` lines appended to `[system]`
/// and `tail` after everything.
fn sim_job(system_extra: &str, tail: &str) -> String {
    format!(
        "[system]\nA = 1.5\nnoise_cov = 1.0\nB = 1.0\n{system_extra}\n[network]\nnodes = 5\npersistence = 0.4\n\
         attempts = 10\n[policy]\nkind = \"constant\"\np_event = 0.8\n[thresholds]\ndelays = 12\n\
         [simulate]\nperiods = 2000\nwarmup = 100\nreplications = 8\nseed = 3\n{tail}"
    )
}

#[test]
fn misapplied_settings_and_bad_results_are_errors_naming_the_keys() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // A two-loop design file.
    let design = "[[systems]]\nA = 1.5\nnoise_cov = 1.0\n[[systems]]\nA = 0.5\nnoise_cov = 1.0\n[network]\n\
                  persistence = 0.4\nattempts = 10\n[policy]\nkind = \"constant\"\np_event = 0.8\n[thresholds]\ndelays = 4\n";
    std::fs::write(d.join("design.toml"), design).unwrap();
    assert_eq!(etde(d, &["thresholds", "design.toml", "-o", "design.h5", "-q"]).0, 0);
    let cases: Vec<(String, i32, &str)> = vec![
        // A gain that destabilises the loop: E|x|^2 = inf is a failure, not a result.
        (sim_job("L = -5.0", ""), 1, "diverges"),
        // Cost matrices out of range name their key.
        (sim_job("Q = -1.0", ""), 2, "system.Q"),
        (sim_job("R = 0.0", ""), 2, "system.R"),
        // One source of thresholds.
        (sim_job("", "thresholds_file = \"design.h5\"\n"), 2, "simulate.thresholds_file"),
        // A two-loop design for a one-type job.
        (
            sim_job("", "thresholds_file = \"design.h5\"\n")
                .replace("[policy]\nkind = \"constant\"\np_event = 0.8\n", ""),
            2,
            "loop type",
        ),
        // A folder as the design file: a clear message, no HDF5 error stack.
        (
            sim_job("", "thresholds_file = \".\"\n")
                .replace("[policy]\nkind = \"constant\"\np_event = 0.8\n", ""),
            2,
            "no such regular file",
        ),
    ];
    for (text, want, says) in cases {
        std::fs::write(d.join("sim.toml"), &text).unwrap();
        let (code, _, stderr) = etde(d, &["simulate", "sim.toml", "-o", "sim.h5", "-q"]);
        assert_eq!(code, want, "{text}\n{stderr}");
        assert!(stderr.contains(says), "{says}: {stderr}");
        assert!(stderr.contains(&format!("exit {want}")), "{stderr}");
        assert!(!d.join("sim.h5").exists());
        no_temps(d);
    }
    // Parser shapes in words, and numbers in their shortest form.
    std::fs::write(d.join("bad.toml"), "[system]\nA = \"x\"\nnoise_cov = 1.0\n").unwrap();
    let (code, _, stderr) = etde(d, &["evolve", "bad.toml", "-o", "bad.h5"]);
    assert_eq!(code, 2);
    assert!(stderr.contains("a number, or a matrix as rows") && !stderr.contains("untagged"), "{stderr}");
    std::fs::write(
        d.join("big.toml"),
        "[system]\nA = 1.0\nnoise_cov = -1e300\n[network]\ndelivery = 0.5\n[thresholds]\nvalues = [1.0]\n",
    )
    .unwrap();
    let (_, _, stderr) = etde(d, &["evolve", "big.toml", "-o", "big.h5"]);
    assert!(stderr.contains("-1e300") && !stderr.contains("00000000000"), "{stderr}");
}
