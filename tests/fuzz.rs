//! A bounded fuzzer of the CLI (runs in CI, about a minute): job files made
//! from the example jobs by random structural and value mutations (extreme
//! numbers, NaN/inf, wrong types, unknown and missing keys, tables replaced
//! by scalars), each run through `etde` with a time limit and a memory
//! limit. For every case: no panic or abort, exit code in {0, 1, 2}, no
//! temporary file left, and an output file if and only if the exit code is
//! 0. The corpus at the end replays inputs that once failed.

mod common;

use proptest::prelude::*;
use proptest::test_runner::{Config, TestCaseError, TestRunner};
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const EXAMPLES: [(&str, &str); 6] = [
    ("evolve", "majorization_example.toml"),
    ("evolve", "stable_plant.toml"),
    ("thresholds", "threshold_example.toml"),
    ("majorize", "majorize_example.toml"),
    ("region", "region_example.toml"),
    ("simulate", "simulate_example.toml"),
];

/// Replacement values: extremes, non-finite, wrong types.
fn values() -> Vec<toml::Value> {
    use toml::Value as V;
    vec![
        V::Float(0.0),
        V::Float(-1.0),
        V::Float(1e300),
        V::Float(-1e300),
        V::Float(1e-300),
        V::Float(5e-324),
        V::Float(f64::NAN),
        V::Float(f64::INFINITY),
        V::Float(f64::NEG_INFINITY),
        V::Float(0.5),
        V::Float(1.0),
        V::Float(2.0),
        V::Integer(0),
        V::Integer(-7),
        V::Integer(1 << 40),
        V::Integer(i64::MAX),
        V::Integer(3),
        V::String("auto".into()),
        V::String("x".into()),
        V::Boolean(true),
        V::Array(vec![]),
        V::Array(vec![V::Float(1.0), V::Float(-2.0)]),
        V::Array(vec![V::Array(vec![V::Float(1.0), V::Float(0.5)]), V::Array(vec![V::Float(0.0)])]),
        V::Array(vec![
            V::Array(vec![V::Float(1.1), V::Float(0.4)]),
            V::Array(vec![V::Float(-0.2), V::Float(0.9)]),
        ]),
    ]
}

/// Every (table, key) path of a job's leaves, and its tables.
fn paths(t: &toml::Table) -> (Vec<(String, String)>, Vec<String>) {
    let (mut leaves, mut tables) = (Vec::new(), Vec::new());
    for (k, v) in t {
        match v {
            toml::Value::Table(inner) => {
                tables.push(k.clone());
                for kk in inner.keys() {
                    leaves.push((k.clone(), kk.clone()));
                }
            }
            _ => leaves.push((String::new(), k.clone())),
        }
    }
    (leaves, tables)
}

#[derive(Debug, Clone)]
enum Mutation {
    Replace(usize, usize),
    Remove(usize),
    Unknown(usize),
    TableToScalar(usize, usize),
    Delays(usize),
}

fn mutate(base: &toml::Table, muts: &[Mutation]) -> String {
    let vals = values();
    let mut t = base.clone();
    for m in muts {
        let (leaves, tables) = paths(&t);
        match *m {
            Mutation::Replace(i, v) if !leaves.is_empty() => {
                let (tab, key) = &leaves[i % leaves.len()];
                let val = vals[v % vals.len()].clone();
                if tab.is_empty() {
                    t.insert(key.clone(), val);
                } else if let Some(toml::Value::Table(inner)) = t.get_mut(tab) {
                    inner.insert(key.clone(), val);
                }
            }
            Mutation::Remove(i) if !leaves.is_empty() => {
                let (tab, key) = &leaves[i % leaves.len()];
                if tab.is_empty() {
                    t.remove(key);
                } else if let Some(toml::Value::Table(inner)) = t.get_mut(tab) {
                    inner.remove(key);
                }
            }
            Mutation::Unknown(i) => {
                let name = ["bogus", "Delta", "nodes", "seed", "densities"][i % 5].to_string();
                match tables.get(i % tables.len().max(1)) {
                    Some(tab) => {
                        if let Some(toml::Value::Table(inner)) = t.get_mut(tab) {
                            inner.insert(name, toml::Value::Integer(1));
                        }
                    }
                    None => {
                        t.insert(name, toml::Value::Integer(1));
                    }
                }
            }
            Mutation::TableToScalar(i, v) if !tables.is_empty() => {
                t.insert(tables[i % tables.len()].clone(), vals[v % vals.len()].clone());
            }
            Mutation::Delays(i) => {
                let d =
                    [toml::Value::String("auto".into()), toml::Value::Integer(1), toml::Value::Integer(40)];
                if let Some(toml::Value::Table(inner)) = t.get_mut("thresholds") {
                    inner.insert("delays".into(), d[i % 3].clone());
                }
            }
            _ => {}
        }
    }
    toml::to_string(&t).unwrap_or_default()
}

fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        4 => (any::<usize>(), any::<usize>()).prop_map(|(i, v)| Mutation::Replace(i, v)),
        1 => any::<usize>().prop_map(Mutation::Remove),
        1 => any::<usize>().prop_map(Mutation::Unknown),
        1 => (any::<usize>(), any::<usize>()).prop_map(|(i, v)| Mutation::TableToScalar(i, v)),
        1 => any::<usize>().prop_map(Mutation::Delays),
    ]
}

/// Run one job; `Err` describes a broken guarantee.
fn check(dir: &Path, command: &str, text: &str) -> Result<i32, String> {
    check_with(dir, command, &[], text).map(|(code, _)| code)
}

/// Run one job with extra arguments; the exit code and stderr, or `Err`
/// describing a broken guarantee.
fn check_with(dir: &Path, command: &str, args: &[&str], text: &str) -> Result<(i32, String), String> {
    for e in std::fs::read_dir(dir).unwrap().flatten() {
        let _ = std::fs::remove_file(e.path());
    }
    std::fs::write(dir.join("job.toml"), text).unwrap();
    // 4 GiB of address space and 60 s: a run past either is a failure.
    let mut child = Command::new("sh")
        .arg("-c")
        .arg(format!(
            "ulimit -v 4194304; exec \"{}\" {command} job.toml -o out.h5 -q {}",
            env!("CARGO_BIN_EXE_etde"),
            args.join(" ")
        ))
        .current_dir(dir)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let t0 = Instant::now();
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        if t0.elapsed() > Duration::from_secs(60) {
            let _ = child.kill();
            let _ = child.wait();
            return Err(format!("no answer within 60 s for\n{text}"));
        }
        std::thread::sleep(Duration::from_millis(5));
    };
    let mut stderr = String::new();
    use std::io::Read;
    child.stderr.take().unwrap().read_to_string(&mut stderr).unwrap();
    let code =
        status.code().ok_or_else(|| format!("killed by a signal ({status:?}) for\n{text}\n{stderr}"))?;
    if !matches!(code, 0..=2) || stderr.contains("panicked") {
        return Err(format!("exit {code} for\n{text}\n{stderr}"));
    }
    let names: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    if names.iter().any(|n| n.contains(".tmp-")) {
        return Err(format!("temporary file left ({names:?}) for\n{text}"));
    }
    let wrote = names.iter().any(|n| n == "out.h5");
    if wrote != (code == 0) {
        return Err(format!("exit {code} but output written = {wrote} for\n{text}\n{stderr}"));
    }
    if wrote {
        let silent = common::unflagged_non_finite(&dir.join("out.h5"));
        if !silent.is_empty() {
            return Err(format!("non-finite values with no `non_finite` attribute: {silent:?} for\n{text}"));
        }
    }
    Ok((code, stderr))
}

fn config_algorithm() -> proptest::test_runner::RngAlgorithm {
    proptest::test_runner::RngAlgorithm::ChaCha
}

#[test]
fn fuzzed_job_files_keep_the_cli_guarantees() {
    let root = env!("CARGO_MANIFEST_DIR");
    let bases: Vec<(&str, toml::Table)> = EXAMPLES
        .iter()
        .map(|(c, f)| (*c, std::fs::read_to_string(format!("{root}/data/{f}")).unwrap().parse().unwrap()))
        .collect();
    let dir = tempfile::tempdir().unwrap();
    let budget = Instant::now();
    // Deterministic in CI; ETDE_FUZZ_CASES=N ETDE_FUZZ_RANDOM=1 explores further.
    let cases = std::env::var("ETDE_FUZZ_CASES").ok().and_then(|v| v.parse().ok()).unwrap_or(400);
    let config = Config { cases, failure_persistence: None, max_shrink_iters: 0, ..Config::default() };
    let mut runner = if std::env::var_os("ETDE_FUZZ_RANDOM").is_some() {
        TestRunner::new(config)
    } else {
        TestRunner::new_with_rng(
            config,
            proptest::test_runner::TestRng::deterministic_rng(config_algorithm()),
        )
    };
    let codes = std::cell::RefCell::new([0usize; 3]);
    let strategy = (0..bases.len(), proptest::collection::vec(mutation(), 1..4));
    let result = runner.run(&strategy, |(b, muts)| {
        let (command, base) = &bases[b];
        let text = mutate(base, &muts);
        let code = check(dir.path(), command, &text).map_err(TestCaseError::fail)?;
        codes.borrow_mut()[code as usize] += 1;
        Ok(())
    });
    if let Err(e) = result {
        panic!("{e}");
    }
    let codes = codes.into_inner();
    println!("exit codes 0/1/2: {codes:?} in {:.1} s", budget.elapsed().as_secs_f64());
    assert!(codes[2] > 0 && codes[0] > 0, "the mutations reach both valid and invalid jobs: {codes:?}");
}

/// One corpus case: a job file in `tests/corpus/` whose first lines say how
/// to run it and what must happen:
///
/// ```text
/// # command: evolve
/// # args: --plot            (optional; extra CLI arguments)
/// # exit: 2
/// # stderr: max_memory      (optional; a phrase the message must contain)
/// # stdout: stable          (optional; a phrase the summary must contain)
/// # not-stdout: +- inf      (optional; a phrase it must not contain)
/// # why: issue 18.1 — …     (where the case came from)
/// ```
struct Case {
    name: String,
    command: String,
    args: Vec<String>,
    exit: i32,
    stderr: Vec<String>,
    stdout: Vec<String>,
    not_stdout: Vec<String>,
    text: String,
}

/// The printed summary of `command` on `text` (run without `-q`).
fn stdout_of(dir: &Path, command: &str, args: &[&str], text: &str) -> String {
    std::fs::write(dir.join("job.toml"), text).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_etde"))
        .args([command, "job.toml", "-o", "summary.h5"])
        .args(args)
        .current_dir(dir)
        .output()
        .unwrap();
    String::from_utf8_lossy(&out.stdout).into_owned()
}

fn corpus() -> Vec<Case> {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/corpus");
    let mut names: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    names.sort();
    names
        .into_iter()
        .map(|path| {
            let text = std::fs::read_to_string(&path).unwrap();
            let name = path.file_name().unwrap().to_string_lossy().into_owned();
            let field = |key: &str| -> Vec<String> {
                text.lines()
                    .take_while(|l| l.starts_with('#'))
                    .filter_map(|l| l.trim_start_matches('#').trim().strip_prefix(key))
                    .filter_map(|rest| rest.strip_prefix(':'))
                    .map(|v| v.trim().to_string())
                    .collect()
            };
            let one = |key: &str| {
                field(key).pop().unwrap_or_else(|| panic!("{name}: the header has no `# {key}:` line"))
            };
            Case {
                command: one("command"),
                args: field("args").iter().flat_map(|a| a.split_whitespace().map(String::from)).collect(),
                exit: one("exit").parse().unwrap_or_else(|_| panic!("{name}: `# exit:` is not a number")),
                stderr: field("stderr"),
                stdout: field("stdout"),
                not_stdout: field("not-stdout"),
                name,
                text,
            }
        })
        .collect()
}

#[test]
fn corpus_of_inputs_that_once_failed() {
    let cases = corpus();
    assert!(cases.len() >= 11, "the corpus is read ({} cases)", cases.len());
    let dir = tempfile::tempdir().unwrap();
    let mut failures = Vec::new();
    for case in cases {
        let args: Vec<&str> = case.args.iter().map(String::as_str).collect();
        match check_with(dir.path(), &case.command, &args, &case.text) {
            Err(e) => failures.push(format!("{}: {e}", case.name)),
            Ok((code, stderr)) => {
                if code != case.exit {
                    failures.push(format!("{} (got exit {code}, want {}):\n{stderr}", case.name, case.exit));
                }
                for phrase in &case.stderr {
                    if !stderr.contains(phrase.as_str()) {
                        failures.push(format!("{}: stderr lacks {phrase:?}:\n{stderr}", case.name));
                    }
                }
                if !case.stdout.is_empty() || !case.not_stdout.is_empty() {
                    let stdout = stdout_of(dir.path(), &case.command, &args, &case.text);
                    for phrase in &case.stdout {
                        if !stdout.contains(phrase.as_str()) {
                            failures.push(format!("{}: stdout lacks {phrase:?}:\n{stdout}", case.name));
                        }
                    }
                    for phrase in &case.not_stdout {
                        if stdout.contains(phrase.as_str()) {
                            failures.push(format!("{}: stdout has {phrase:?}:\n{stdout}", case.name));
                        }
                    }
                }
            }
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n\n"));
}

/// Issue 29.1's class, swept: rate targets drawn across the far-threshold
/// regime of `A = ±1.2`, `s = 0.7` (thresholds from 5e3 to 1e11; in CI four
/// fixed draws, `ETDE_FUZZ_RANDOM=1` new ones). `etde rate` meets every
/// target to 1e-10 relative and `etde thresholds` (`kind = "rate"`) finds
/// the same threshold for each.
#[test]
fn rate_targets_across_the_far_regime_are_met_by_both_commands() {
    let mut seed: u64 = if std::env::var_os("ETDE_FUZZ_RANDOM").is_some() {
        std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).unwrap().as_nanos() as u64
    } else {
        0x29_01
    };
    let mut uniform = || {
        // SplitMix64: a fixed stream of draws in [0, 1).
        seed = seed.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = seed;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        (z ^ (z >> 31)) as f64 / 2f64.powi(64)
    };
    let rates: Vec<f64> = (0..4).map(|_| 0.0101 + 0.0199 * uniform()).collect();
    let a = if uniform() < 0.5 { 1.2 } else { -1.2 };
    let dir = tempfile::tempdir().unwrap();
    let list = rates.iter().map(|r| format!("{r:e}")).collect::<Vec<_>>().join(", ");
    let job = format!(
        "[system]\nA = {a}\nnoise_cov = 1.0\n[network]\ndelivery = 0.7\n[rates]\nvalues = [{list}]\n"
    );
    let (code, err) = check_with(dir.path(), "rate", &[], &job).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(code, 0, "rates {rates:?} at A = {a}:\n{err}");
    let f = hdf5::File::open(dir.path().join("out.h5")).unwrap();
    let got: Vec<f64> = f.dataset("rate/event_rate").unwrap().read_raw().unwrap();
    let k: Vec<f64> = f.dataset("rate/delta").unwrap().read_raw().unwrap();
    drop(f);
    for (i, &r) in rates.iter().enumerate() {
        assert!((got[i] - r).abs() <= 1e-10 * r, "etde rate: {:e} for the target {r:e} at A = {a}", got[i]);
    }
    for i in [0, 3] {
        let job = format!(
            "[system]\nA = {a}\nnoise_cov = 1.0\n[network]\ndelivery = 0.7\n[policy]\nkind = \"rate\"\nrate = {:e}\n",
            rates[i]
        );
        let (code, err) = check_with(dir.path(), "thresholds", &[], &job).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(code, 0, "thresholds at rate {:e}, A = {a}:\n{err}", rates[i]);
        let f = hdf5::File::open(dir.path().join("out.h5")).unwrap();
        let delta: Vec<f64> = f.dataset("thresholds/delta").unwrap().read_raw().unwrap();
        assert!(
            (delta[0] - k[i]).abs() <= 1e-9 * k[i],
            "rate {:e}: thresholds gives {:e}, etde rate {:e}",
            rates[i],
            delta[0],
            k[i]
        );
    }
}
