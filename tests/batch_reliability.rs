//! Batch and cluster reliability (issue 18, items 4, 10, 15, 16, 17, 18,
//! 19, 20, 21): option ranges checked before a folder exists, presence
//! masks in merged files, points that print nothing inside a batch, a merge
//! that cannot overwrite its inputs, signals during validation, overlapping
//! shards, `#SBATCH` quoting, per-point time limits, part-file checksums.

mod common;
use common::{etde, files_in, ids_in_parts, merged_results, write};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

const EXAMPLES: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/data");

fn spawn(dir: &Path, args: &[&str]) -> Child {
    Command::new(env!("CARGO_BIN_EXE_etde"))
        .args(args)
        .current_dir(dir)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

fn stderr_of(child: &mut Child) -> String {
    let mut err = String::new();
    std::io::Read::read_to_string(child.stderr.as_mut().unwrap(), &mut err).unwrap();
    err
}

fn part_files(dir: &Path) -> Vec<PathBuf> {
    if !dir.is_dir() {
        return Vec::new();
    }
    files_in(dir)
        .iter()
        .filter(|n| n.starts_with("part-") && n.ends_with(".h5"))
        .map(|n| dir.join(n))
        .collect()
}

/// A 2 × 3 × 2 thresholds sweep (12 quick points, 5 per file).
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
[batch]
points_per_file = 5
"#
        ),
    )
}

/// `n` evolve points of about 0.4 s each, one per file.
fn slow_sweep(dir: &Path, n: usize) -> PathBuf {
    write(
        dir,
        "slow.toml",
        &format!(
            r#"command = "evolve"
base = "{EXAMPLES}/majorization_example.toml"
[sweep]
"system.A" = {{ start = 1.5, stop = 2.5, num = {n} }}
"thresholds.delays" = [100]
"output.densities" = ["none"]
[batch]
points_per_file = 1
"#
        ),
    )
}

/// Issue 18.4: `--progress-every 1e20` panicked (exit 101) after creating
/// the folder. Every out-of-range value is bad input, and nothing exists.
#[test]
fn progress_every_out_of_range_is_refused_before_the_folder_exists() {
    let t = tempfile::tempdir().unwrap();
    thresholds_sweep(t.path());
    for (k, v) in ["1e20", "86401", "0", "-1", "nan", "inf", "-inf"].iter().enumerate() {
        let out = format!("out{k}");
        let arg = format!("--progress-every={v}");
        let (code, _, err) = etde(t.path(), &["batch", "sweep.toml", "-o", &out, &arg]);
        assert_eq!(code, 2, "--progress-every {v}: {err}");
        assert!(err.contains("--progress-every") && err.contains("86400"), "{v}: {err}");
        assert!(!err.contains("panicked"), "{err}");
        assert!(!t.path().join(&out).exists(), "{v}: no folder is created");
    }
    let (code, _, err) =
        etde(t.path(), &["batch", "-q", "sweep.toml", "-o", "ok", "--progress-every", "86400"]);
    assert_eq!(code, 0, "{err}");
}

/// Issue 18.10: merged sweeps filled NaN where a done point had not
/// recorded a dataset (`variance_predicted_sum_diverges` is written only
/// when the sum diverges), indistinguishable from a stored NaN. A mask
/// `<name>_present` now says which points recorded it.
#[test]
fn merged_results_say_which_points_recorded_them() {
    let t = tempfile::tempdir().unwrap();
    let sweep = format!("{EXAMPLES}/sweep_example.toml");
    let (code, _, err) = etde(t.path(), &["batch", "-q", &sweep, "-o", "out"]);
    assert_eq!(code, 0, "{err}");
    let (code, _, err) = etde(t.path(), &["merge", "-q", "out", "-o", "m.h5"]);
    assert_eq!(code, 0, "{err}");
    let f = hdf5::File::open(t.path().join("m.h5")).unwrap();
    let done: Vec<u8> = f.dataset("points/done").unwrap().read_raw().unwrap();
    assert_eq!(done.len(), 45);
    assert!(done.iter().all(|&d| d == 1));
    let mut seen_partial = 0;
    for what in ["variance_predicted_sum", "variance_bound_sum"] {
        let div = f.dataset(&format!("results/stability/{what}_diverges")).unwrap();
        let div_v: Vec<f64> = div.read_raw().unwrap();
        let div_p: Vec<u8> =
            f.dataset(&format!("results/stability/{what}_diverges_present")).unwrap().read_raw().unwrap();
        let int_v: Vec<f64> =
            f.dataset(&format!("results/stability/{what}_interval")).unwrap().read_raw().unwrap();
        let int_p: Vec<u8> =
            f.dataset(&format!("results/stability/{what}_interval_present")).unwrap().read_raw().unwrap();
        assert_eq!((div_p.len(), int_p.len(), int_v.len()), (45, 45, 90));
        for k in 0..45 {
            // Each point states either a divergence or an interval, never both.
            assert_eq!(div_p[k] + int_p[k], 1, "{what}, point {k}");
            assert_eq!(
                div_p[k] == 1,
                div_v[k].to_bits() == 1f64.to_bits(),
                "{what}, point {k}: {}",
                div_v[k]
            );
            assert_eq!(div_p[k] == 0, div_v[k].is_nan());
            assert_eq!(int_p[k] == 1, int_v[2 * k].is_finite() && int_v[2 * k + 1].is_finite());
        }
        seen_partial += usize::from(div_p.contains(&0) && div_p.contains(&1));
        let attr = div.attr("present").unwrap().read_scalar::<hdf5::types::VarLenUnicode>().unwrap();
        assert!(attr.as_str().contains(&format!("{what}_diverges_present")), "{}", attr.as_str());
    }
    assert!(seen_partial > 0, "the example has points of both kinds");
    // A result every done point recorded has no mask, and says so.
    let delta = f.dataset("results/thresholds/delta").unwrap();
    assert!(f.dataset("results/thresholds/delta_present").is_err());
    let attr = delta.attr("present").unwrap().read_scalar::<hdf5::types::VarLenUnicode>().unwrap();
    assert!(attr.as_str().contains("/points/done"), "{}", attr.as_str());
}

/// Issue 18.15 (last part): each point's progress lines ("evolution …:
/// delay 106 of at most 400") leaked into the batch's output.
#[test]
fn points_inside_a_batch_print_no_progress_of_their_own() {
    let t = tempfile::tempdir().unwrap();
    write(
        t.path(),
        "s.toml",
        &format!(
            r#"command = "evolve"
base = "{EXAMPLES}/majorization_example.toml"
[sweep]
"system.A" = [1.5, 1.6, 1.7, 1.8]
"thresholds.delays" = [400]
"output.densities" = ["none"]
"#
        ),
    );
    let (code, _, err) =
        etde(t.path(), &["batch", "s.toml", "-o", "out", "--threads", "1", "--progress-every", "1"]);
    assert_eq!(code, 0, "{err}");
    for line in err.lines() {
        assert!(line.starts_with("batch:"), "a line that is not the batch's own: {line:?}\n{err}");
    }
    assert!(err.contains("batch: shard 0/1: 4 points run in"), "{err}");
}

/// Issue 18.16: `etde merge DIR -o DIR/part-….h5` overwrote one of its own
/// input part files. Every input (also through a hard link), and any
/// part-file name inside the folder, is refused as the output.
#[test]
fn merge_never_writes_over_its_inputs() {
    let t = tempfile::tempdir().unwrap();
    thresholds_sweep(t.path());
    let (code, _, err) = etde(t.path(), &["batch", "-q", "sweep.toml", "-o", "out"]);
    assert_eq!(code, 0, "{err}");
    let parts = part_files(&t.path().join("out"));
    assert_eq!(parts.len(), 3);
    let before: Vec<Vec<u8>> = parts.iter().map(|p| std::fs::read(p).unwrap()).collect();
    std::fs::hard_link(&parts[1], t.path().join("linked.h5")).unwrap();
    let first = parts[0].to_str().unwrap().to_string();
    let via_dots = format!("out/../out/{}", parts[2].file_name().unwrap().to_str().unwrap());
    for target in [first.as_str(), &via_dots, "linked.h5", "out/part-new.h5", "out/sweep.toml"] {
        let (code, _, err) = etde(t.path(), &["merge", "out", "-o", target]);
        assert_eq!(code, 2, "-o {target}: {err}");
        assert!(err.contains("`-o`"), "{err}");
    }
    let after: Vec<Vec<u8>> = parts.iter().map(|p| std::fs::read(p).unwrap()).collect();
    assert!(before == after, "the part files are untouched");
    assert!(!t.path().join("out/part-new.h5").exists());
    let (code, out, err) = etde(t.path(), &["merge", "out", "-o", "m.h5"]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("12 points: 12 done, 0 failed, 0 missing"), "{out}");
}

fn vm_hwm_kib(pid: u32) -> Option<u64> {
    let s = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    let line = s.lines().find(|l| l.starts_with("VmHWM:"))?;
    line.split_whitespace().nth(1)?.parse().ok()
}

/// Issue 18.17: a signal during the sweep's validation killed the process
/// (143, 138) instead of exit 75, so Slurm did not requeue; and validation
/// kept every resolved job in memory. Now it streams: after seconds of
/// validating 2 million points the peak memory stays small, and TERM, USR1,
/// INT and HUP each give 75 with nothing created.
#[test]
fn signals_during_validation_give_75_and_memory_stays_bounded() {
    let t = tempfile::tempdir().unwrap();
    write(
        t.path(),
        "big.toml",
        &format!(
            r#"command = "evolve"
base = "{EXAMPLES}/majorization_example.toml"
[sweep]
"system.A" = {{ start = 0.1, stop = 0.9, num = 2000 }}
"system.noise_cov" = {{ start = 1.0, stop = 2.0, num = 1000 }}
"#
        ),
    );
    for (k, (sig, num, wait_ms)) in
        [("-TERM", 15, 2500u64), ("-USR1", 10, 300), ("-INT", 2, 300), ("-HUP", 1, 300)].iter().enumerate()
    {
        let out = format!("out{k}");
        let mut child = spawn(t.path(), &["batch", "big.toml", "-o", &out, "--threads", "2"]);
        std::thread::sleep(Duration::from_millis(*wait_ms));
        let hwm = vm_hwm_kib(child.id());
        let st = Command::new("kill").args([*sig, child.id().to_string().as_str()]).status().unwrap();
        assert!(st.success());
        let t0 = Instant::now();
        let status = child.wait().unwrap();
        let err = stderr_of(&mut child);
        assert!(t0.elapsed() < Duration::from_secs(10), "stopped in {:?}", t0.elapsed());
        assert_eq!(status.code(), Some(75), "{sig}: {status:?} {err}");
        assert!(err.contains(&format!("stopped by signal {num}")), "{err}");
        assert!(!t.path().join(&out).exists(), "nothing is created");
        if k == 0 {
            // Before: ~97 MB after 3 s on one thread and growing with the
            // points validated (5.2 GB for 10 million); now ~15 MB.
            let hwm = hwm.expect("the process was running");
            assert!(hwm < 60 * 1024, "peak memory {hwm} KiB while validating");
        }
    }
}

/// Issue 18.18: a whole run and `--shard 0/2` ran at once in one folder and
/// computed points twice. A shard that shares points with one another
/// process runs there now is refused (exit 2, naming it); a disjoint shard
/// runs beside it; every point is stored once.
#[test]
fn overlapping_shards_in_one_folder_are_refused() {
    let t = tempfile::tempdir().unwrap();
    slow_sweep(t.path(), 16);
    let mut first = spawn(t.path(), &["batch", "slow.toml", "-o", "out", "--threads", "1", "--shard", "0/2"]);
    let t0 = Instant::now();
    while part_files(&t.path().join("out")).is_empty() {
        assert!(t0.elapsed() < Duration::from_secs(60), "no part file appeared");
        std::thread::sleep(Duration::from_millis(20));
    }
    for shard in [None, Some("2/4"), Some("0/3")] {
        let mut args = vec!["batch", "slow.toml", "-o", "out", "--threads", "1"];
        if let Some(s) = shard {
            args.extend(["--shard", s]);
        }
        let (code, _, err) = etde(t.path(), &args);
        assert_eq!(code, 2, "{shard:?}: {err}");
        assert!(err.contains("shard 0/2") && err.contains("`--shard`"), "{err}");
    }
    // Shard 1/2 shares no point with 0/2: it runs meanwhile.
    let (code, _, err) =
        etde(t.path(), &["batch", "-q", "slow.toml", "-o", "out", "--threads", "1", "--shard", "1/2"]);
    assert_eq!(code, 0, "{err}");
    let status = first.wait().unwrap();
    assert!(status.success(), "{}", stderr_of(&mut first));
    // Afterwards a whole run finds everything done.
    let (code, _, err) = etde(t.path(), &["batch", "slow.toml", "-o", "out", "--threads", "1"]);
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("0 to run"), "{err}");
    let ids = ids_in_parts(&t.path().join("out"));
    let mut uniq = ids.clone();
    uniq.sort();
    uniq.dedup();
    assert_eq!((ids.len(), uniq.len()), (16, 16), "every point stored once");
}

/// What sbatch makes of the text after `#SBATCH` (its own splitter, in
/// Slurm's `src/sbatch/opt.c`: quotes group, a backslash escapes the next
/// character, an unquoted `#` starts a comment).
fn sbatch_words(line: &str) -> Vec<String> {
    let mut words = Vec::new();
    let mut cur: Option<String> = None;
    let (mut quote, mut escape) = (None::<char>, false);
    for c in line.chars() {
        if escape {
            escape = false;
            cur.get_or_insert_with(String::new).push(c);
            continue;
        }
        match (c, quote) {
            ('\\', _) => escape = true,
            (q, Some(open)) if q == open => quote = None,
            (c, Some(_)) => cur.get_or_insert_with(String::new).push(c),
            ('"' | '\'', None) => {
                quote = Some(c);
                cur.get_or_insert_with(String::new);
            }
            ('#', None) => break,
            (c, None) if c.is_whitespace() => words.extend(cur.take()),
            (c, None) => cur.get_or_insert_with(String::new).push(c),
        }
    }
    words.extend(cur.take());
    words
}

/// Issue 18.19: `#SBATCH --output=` paths with spaces were written
/// unquoted (sbatch split them into several words).
#[test]
fn sbatch_output_paths_with_spaces_are_quoted() {
    let t = tempfile::tempdir().unwrap();
    thresholds_sweep(t.path());
    std::fs::create_dir(t.path().join("my runs")).unwrap();
    let (code, out, err) = etde(
        t.path(),
        &["batch", "sweep.toml", "-o", "my runs/out #1", "--slurm", "--dry-run", "--tasks", "2"],
    );
    assert_eq!(code, 0, "{err}");
    let dir = std::path::absolute(t.path().join("my runs/out #1")).unwrap();
    let logs = dir.join("slurm/logs");
    let lines: Vec<&str> = out.lines().filter(|l| l.starts_with("#SBATCH --output")).collect();
    assert_eq!(lines.len(), 2, "{out}");
    let want = [
        format!("--output={}/task-%A_%a.out", logs.display()),
        format!("--output={}/merge-%j.out", logs.display()),
    ];
    for (line, want) in lines.iter().zip(&want) {
        assert_eq!(sbatch_words(&line["#SBATCH".len()..]), vec![want.clone()], "{line}");
    }
    // The shell part of the script gets the folder as one word too.
    assert!(out.contains(&format!("-o '{}'", dir.display())), "{out}");
    assert!(!t.path().join("my runs/out #1").exists(), "a dry run writes nothing");
}

/// A sweep of `simulate` points: one quick (0.2 s), one slow (~10 s).
fn timeout_sweep(dir: &Path, name: &str, timeout: Option<&str>) -> PathBuf {
    let batch = timeout.map(|t| format!("point_timeout = {t}\n")).unwrap_or_default();
    write(
        dir,
        name,
        &format!(
            r#"command = "simulate"
base = "{EXAMPLES}/simulate_example.toml"
[sweep]
"simulate.periods" = [20000, 20000000]
[batch]
points_per_file = 1
{batch}"#
        ),
    )
}

/// Processes whose command line names `needle` (our children only: the
/// needle is this test's own temporary folder).
fn processes_naming(needle: &str) -> usize {
    let Ok(rd) = std::fs::read_dir("/proc") else { return 0 };
    rd.flatten()
        .filter(|e| e.file_name().to_string_lossy().chars().all(|c| c.is_ascii_digit()))
        .filter(|e| {
            std::fs::read(e.path().join("cmdline"))
                .map(|c| String::from_utf8_lossy(&c).contains(needle))
                .unwrap_or(false)
        })
        .count()
}

/// Issue 18.20: one slow point stalled a sweep. With `[batch]
/// point_timeout` each point runs in its own process, killed past the
/// limit and recorded as failed ("timed out after … s"); the other points
/// are done, bit for bit as in a run without the limit.
#[test]
fn a_point_past_point_timeout_fails_and_the_sweep_goes_on() {
    let t = tempfile::tempdir().unwrap();
    // Out-of-range limits are bad input before anything exists.
    for (k, v) in ["0", "-1", "nan", "inf", "1e300", "\"10\"", "true"].iter().enumerate() {
        timeout_sweep(t.path(), "bad.toml", Some(v));
        let out = format!("bad{k}");
        let (code, _, err) = etde(t.path(), &["batch", "bad.toml", "-o", &out]);
        assert_eq!(code, 2, "point_timeout = {v}: {err}");
        assert!(err.contains("batch.point_timeout") && err.contains("seconds in (0,"), "{err}");
        assert!(!t.path().join(&out).exists());
    }
    // 6 s: the quick point finishes within it even on
    // a loaded 2-core machine (1.4 s alone); the slow one (1.5 minutes) does not.
    timeout_sweep(t.path(), "t.toml", Some("6"));
    let t0 = Instant::now();
    let (code, _, err) = etde(t.path(), &["batch", "t.toml", "-o", "out", "--threads", "2"]);
    let took = t0.elapsed();
    assert_eq!(code, 3, "{err}");
    assert!(err.contains("timed out after 6 s"), "{err}");
    assert!(took < Duration::from_secs(18), "the slow point is stopped at its limit ({took:?})");
    let names = files_in(&t.path().join("out"));
    assert!(names.iter().all(|n| !n.contains(".tmp-") && !n.starts_with(".point-")), "{names:?}");
    let needle = t.path().join("out").to_string_lossy().into_owned();
    assert_eq!(processes_naming(&needle), 0, "the timed-out point's process is gone");
    let (code, out, err) = etde(t.path(), &["merge", "out", "-o", "m.h5"]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("2 points: 1 done, 1 failed, 0 missing"), "{out}");
    assert!(out.contains("simulate.periods = 20000000: timed out after 6 s"), "{out}");
    // The quick point equals the same point run in-process (no limit).
    timeout_sweep(t.path(), "quick.toml", None);
    std::fs::write(
        t.path().join("quick.toml"),
        std::fs::read_to_string(t.path().join("quick.toml")).unwrap().replace(", 20000000", ""),
    )
    .unwrap();
    let (code, _, err) = etde(t.path(), &["batch", "-q", "quick.toml", "-o", "inproc"]);
    assert_eq!(code, 0, "{err}");
    let (code, _, err) = etde(t.path(), &["merge", "-q", "inproc", "-o", "inproc.h5"]);
    assert_eq!(code, 0, "{err}");
    let a = hdf5::File::open(t.path().join("m.h5")).unwrap();
    let b = hdf5::File::open(t.path().join("inproc.h5")).unwrap();
    let mut compared = 0;
    for (name, _) in merged_results(&t.path().join("inproc.h5")) {
        let Some(path) = name.strip_prefix("results/") else { continue };
        if path.ends_with("seconds") {
            continue; // the run's own wall-clock time
        }
        let Ok(dsb) = b.dataset(&format!("results/{path}")) else { continue };
        let dsa = a.dataset(&format!("results/{path}")).unwrap();
        // Stacked results only (not the index scales of their own axes).
        if dsb.shape().first() != Some(&1) || dsa.shape().first() != Some(&2) {
            continue;
        }
        let Ok(mine) = dsb.read_raw::<f64>() else { continue };
        let all: Vec<f64> = dsa.read_raw().unwrap();
        let per = all.len() / 2;
        assert_eq!(per, mine.len(), "{path}");
        assert!(all[..per].iter().zip(&mine).all(|(x, y)| x.to_bits() == y.to_bits()), "{path}");
        compared += 1;
    }
    assert!(compared > 5, "compared {compared} datasets");
}

/// Issue 18.21: part files carried no checksum: changed data bytes merged
/// silently (a p_event of 2.7e272 appeared). Each point's record has a
/// digest; a flipped value in a part file's data region is refused by
/// merge and by a resuming batch (exit 1), naming the file and the point.
#[test]
fn corrupted_part_files_are_refused_by_merge_and_resume() {
    let t = tempfile::tempdir().unwrap();
    thresholds_sweep(t.path());
    let (code, _, err) = etde(t.path(), &["batch", "-q", "sweep.toml", "-o", "out"]);
    assert_eq!(code, 0, "{err}");
    let part = part_files(&t.path().join("out")).remove(1);
    // A value of one point whose 8 bytes occur once in the file.
    let bytes = std::fs::read(&part).unwrap();
    let (at, id) = {
        let f = hdf5::File::open(&part).unwrap();
        let ids: Vec<hdf5::types::VarLenUnicode> = f.dataset("points/id").unwrap().read_raw().unwrap();
        let values: Vec<f64> = f.dataset("data/thresholds/delta/values").unwrap().read_raw().unwrap();
        let per = values.len() / ids.len();
        let (k, pos) = values
            .iter()
            .enumerate()
            .find_map(|(k, x)| {
                let pat = x.to_le_bytes();
                let hits: Vec<usize> =
                    bytes.windows(8).enumerate().filter(|(_, w)| *w == pat).map(|(i, _)| i).collect();
                (hits.len() == 1).then(|| (k, hits[0]))
            })
            .expect("a value with a unique byte pattern");
        (pos, ids[k / per].as_str().to_string())
    };
    let mut bad = bytes.clone();
    bad[at + 6] ^= 0x40; // the exponent: the value changes by a large factor
    std::fs::write(&part, &bad).unwrap();
    let name = part.file_name().unwrap().to_str().unwrap().to_string();
    let (code, _, err) = etde(t.path(), &["merge", "out", "-o", "m.h5"]);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains(&name) && err.contains(&id) && err.contains("checksum"), "{err}");
    assert!(!t.path().join("m.h5").exists());
    let (code, _, err) = etde(t.path(), &["batch", "sweep.toml", "-o", "out"]);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains(&name) && err.contains(&id) && err.contains("checksum"), "{err}");
    // Moved away, its points are computed again and the folder merges.
    std::fs::rename(&part, t.path().join("damaged.h5")).unwrap();
    let (code, _, err) = etde(t.path(), &["batch", "sweep.toml", "-o", "out"]);
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("5 to run"), "{err}");
    let (code, out, err) = etde(t.path(), &["merge", "out", "-o", "m.h5"]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("12 points: 12 done"), "{out}");
}

#[test]
fn batch_points_follow_their_commands_sections_rule_and_name_it() {
    // A point job must pass the same sections rule as `etde <command>`:
    // `[region]` in an evolve base is refused before anything runs, and a
    // majorize point's errors name `majorize`, not `evolve`.
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    write(
        d,
        "base.toml",
        "[system]\nA = 2.0\nnoise_cov = 1.0\n[network]\nbusy = 0.6\npersistence = 1.0\n\
         [thresholds]\nvalues = [1.0]\ndelays = 6\n[region]\np_event_points = 3\n",
    );
    write(
        d,
        "sweep.toml",
        "command = \"evolve\"\nbase = \"base.toml\"\n[sweep]\n\"system.A\" = [1.5, 2.0]\n",
    );
    let (code, _, stderr) = etde(d, &["batch", "sweep.toml", "-o", "out"]);
    assert_eq!(code, 2, "{stderr}");
    assert!(stderr.contains("[region]") || stderr.contains("region"), "{stderr}");
    assert!(!d.join("out").exists(), "nothing created");
    write(
        d,
        "plantless.toml",
        "[network]\nbusy = 0.6\npersistence = 1.0\n[thresholds]\nvalues = [1.0]\ndelays = 6\n",
    );
    write(
        d,
        "sweep2.toml",
        "command = \"majorize\"\nbase = \"plantless.toml\"\n[sweep]\n\"thresholds.delays\" = [4, 6]\n",
    );
    let (code, _, stderr) = etde(d, &["batch", "sweep2.toml", "-o", "out2"]);
    assert_eq!(code, 2, "{stderr}");
    assert!(stderr.contains("majorize") && !stderr.contains("`evolve`"), "{stderr}");
}
