//! `etde batch --slurm` on a real single-node Slurm (Debian's slurm-wlm
//! and munge; daemons started by `tests/slurm/cluster.sh` in the test's
//! temp folder and stopped by their PIDs). Without root or Slurm the test
//! says why it is skipped; with `ETDE_REQUIRE_SLURM=1` (set by `.ci/run`)
//! a skip is a failure.

mod common;
use common::{etde, files_in, ids_in_parts, merged_results as results_of};
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

const EXAMPLES: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/data");
const CLUSTER: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/slurm/cluster.sh");

/// The cluster; stopped (by its daemons' PIDs) when dropped.
struct Cluster {
    dir: PathBuf,
    conf: PathBuf,
}

impl Drop for Cluster {
    fn drop(&mut self) {
        let _ = Command::new("bash").arg(CLUSTER).arg("stop").arg(&self.dir).status();
    }
}

fn skip_or_fail(why: &str) {
    if std::env::var("ETDE_REQUIRE_SLURM").as_deref() == Ok("1") {
        panic!("the Slurm test cannot run here ({why}) but ETDE_REQUIRE_SLURM=1 requires it");
    }
    eprintln!("skipped: {why}");
}

fn start(dir: &Path) -> Result<Cluster, String> {
    let have = Command::new("bash")
        .args(["-c", "command -v slurmctld && command -v munged && command -v sbatch"])
        .output();
    if !matches!(&have, Ok(o) if o.status.success()) {
        return Err(
            "Slurm is not installed (apt-get install -y --no-install-recommends slurm-wlm munge)".into()
        );
    }
    let uid =
        Command::new("id").arg("-u").output().map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string());
    if uid.ok().as_deref() != Some("0") {
        return Err("slurmd needs root".into());
    }
    let out = Command::new("bash").arg(CLUSTER).arg("start").arg(dir).output().map_err(|e| e.to_string())?;
    let cluster = Cluster { dir: dir.to_path_buf(), conf: dir.join("slurm.conf") };
    if !out.status.success() {
        return Err(format!("the cluster did not start: {}", String::from_utf8_lossy(&out.stderr)));
    }
    Ok(cluster)
}

fn etde_slurm(c: &Cluster, dir: &Path, args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_etde"))
        .args(args)
        .env("SLURM_CONF", &c.conf)
        .current_dir(dir)
        .output()
        .unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn scontrol(c: &Cluster, args: &[&str]) -> String {
    let out = Command::new("scontrol").args(args).env("SLURM_CONF", &c.conf).output().unwrap();
    String::from_utf8_lossy(&out.stdout).into_owned() + &String::from_utf8_lossy(&out.stderr)
}

fn wait_for(path: &Path, secs: u64, c: &Cluster) {
    let t0 = Instant::now();
    while !path.exists() {
        if t0.elapsed() > Duration::from_secs(secs) {
            let logs = c.dir.join("log");
            panic!(
                "{} did not appear in {secs} s\nqueue: {}\nlogs: {:?}",
                path.display(),
                scontrol(c, &["show", "job"]),
                files_in(&logs)
            );
        }
        std::thread::sleep(Duration::from_millis(200));
    }
}

#[test]
fn slurm_array_merge_and_requeue() {
    let t = tempfile::tempdir().unwrap();
    let cdir = t.path().join("cluster");
    std::fs::create_dir(&cdir).unwrap();
    let c = match start(&cdir) {
        Ok(c) => c,
        Err(why) => return skip_or_fail(&why),
    };
    let work = t.path().join("work");
    std::fs::create_dir(&work).unwrap();

    // 1. A 4-task array plus its merge job equals the unsharded run.
    std::fs::write(
        work.join("sweep.toml"),
        format!(
            "command = \"thresholds\"\nbase = \"{EXAMPLES}/threshold_example.toml\"\n[sweep]\n\
             \"system.A\" = [1.2, 1.4, 1.6]\n\"policy.p_event\" = {{ start = 0.6, stop = 0.9, num = 4 }}\n\
             [batch]\npoints_per_file = 2\n"
        ),
    )
    .unwrap();
    let (code, out, err) =
        etde_slurm(&c, &work, &["batch", "sweep.toml", "-o", "arr", "--slurm", "--tasks", "4", "--dry-run"]);
    assert_eq!(code, 0, "{err}");
    // The test cluster's MaxArraySize is 3: two arrays, shards 0-2 and 3.
    assert!(out.contains("#SBATCH --array=0-2") && out.contains("#SBATCH --array=0-0"), "{out}");
    assert!(
        out.contains("SLURM_ARRAY_TASK_ID + 3") && out.contains("--requeue") && out.contains("afterany"),
        "{out}"
    );
    assert!(!work.join("arr").exists(), "a dry run writes nothing");
    let (code, out, err) = etde_slurm(
        &c,
        &work,
        &["batch", "sweep.toml", "-o", "arr", "--slurm", "--tasks", "4", "--array-limit", "2"],
    );
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("submitted 12 points as 4 array task(s): job(s) ") && out.contains(", "), "{out}");
    wait_for(&work.join("arr/merged.h5"), 90, &c);
    // The merge job writes through a temporary: once the name exists the file is whole.
    let (code, _, err) = etde(&work, &["batch", "-q", "sweep.toml", "-o", "local"]);
    assert_eq!(code, 0, "{err}");
    let (code, _, err) = etde(&work, &["merge", "-q", "local", "-o", "local.h5"]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(results_of(&work.join("arr/merged.h5")), results_of(&work.join("local.h5")));
    let parts: Vec<String> =
        files_in(&work.join("arr")).into_iter().filter(|n| n.starts_with("part-")).collect();
    for i in 0..4 {
        assert!(parts.iter().any(|n| n.starts_with(&format!("part-s{i:05}of00004"))), "shard {i}: {parts:?}");
    }

    // 2. Requeue a running task: it stops cleanly, restarts and resumes
    //    without losing or repeating points.
    std::fs::write(
        work.join("slow.toml"),
        format!(
            "command = \"evolve\"\nbase = \"{EXAMPLES}/majorization_example.toml\"\n[sweep]\n\
             \"system.A\" = {{ start = 1.5, stop = 2.5, num = 10 }}\n\"thresholds.delays\" = [100]\n\
             \"output.densities\" = [\"none\"]\n[batch]\npoints_per_file = 1\n"
        ),
    )
    .unwrap();
    let (code, out, err) = etde_slurm(
        &c,
        &work,
        &["-q", "batch", "slow.toml", "-o", "slow", "--slurm", "--tasks", "1", "--threads", "1"],
    );
    assert_eq!(code, 0, "{err}");
    let array_id = out.split_whitespace().next().unwrap().to_string();
    let dir = work.join("slow");
    let t0 = Instant::now();
    while ids_in_parts(&dir).len() < 2 {
        assert!(
            t0.elapsed() < Duration::from_secs(60),
            "the task wrote nothing: {}",
            scontrol(&c, &["show", "job"])
        );
        std::thread::sleep(Duration::from_millis(100));
    }
    let before = ids_in_parts(&dir).len();
    let said = scontrol(&c, &["requeue", &format!("{array_id}_0")]);
    assert!(!said.to_lowercase().contains("error"), "{said}");
    wait_for(&dir.join("merged.h5"), 120, &c);
    let ids = ids_in_parts(&dir);
    let mut uniq = ids.clone();
    uniq.sort();
    uniq.dedup();
    assert_eq!((ids.len(), uniq.len()), (10, 10), "no point lost or stored twice: {ids:?}");
    let log: String = files_in(&dir.join("slurm/logs"))
        .iter()
        .filter(|n| n.starts_with("task-"))
        .map(|n| std::fs::read_to_string(dir.join("slurm/logs").join(n)).unwrap())
        .collect();
    assert!(log.contains("(restart 1)"), "the task ran again after the requeue: {log}");
    assert!(before < 10, "the requeue hit a running task ({before} points were done)");
    let (code, _, err) = etde(&work, &["batch", "-q", "slow.toml", "-o", "slow_local", "--threads", "2"]);
    assert_eq!(code, 0, "{err}");
    let (code, _, err) = etde(&work, &["merge", "-q", "slow_local", "-o", "slow_local.h5"]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(results_of(&dir.join("merged.h5")), results_of(&work.join("slow_local.h5")));
}
