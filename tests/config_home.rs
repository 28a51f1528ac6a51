//! Issue 19, item 2: all job validation in `config` — one `[network]`
//! parser (the same key, the same rule, the same words in every command),
//! one rule for `numerics.max_memory` (an error out of range in every
//! command), `[majorize]`, `[design]`, dotted keys and job reading in
//! `config`, and no engine or model file importing `config`.
//! Every run happens in the test's own temp folder.

mod common;

use common::etde;
use etde::config;

const REGION_JOB: &str = "[system]\nA = 1.5\nnoise_cov = 1.0\n[network]\nnodes = 5\nattempts = 10\n\
                          [region]\np_event_points = 3\npersistence_points = 3\n";

const SIMULATE_JOB: &str = "[system]\nA = 1.5\nnoise_cov = 1.0\nB = 1.0\n[network]\nnodes = 2\n\
                            persistence = 0.4\nattempts = 10\n[thresholds]\nvalues = [1.0]\ndelays = 4\n\
                            [simulate]\nperiods = 200\nwarmup = 10\nreplications = 2\nseed = 7\n";

const EVOLVE_CSMA: &str = "[system]\nA = 1.5\nnoise_cov = 1.0\n[network]\nnodes = 2\npersistence = 0.4\n\
                           attempts = 10\n[thresholds]\nvalues = [1.0]\ndelays = 4\n";

/// `job` with `[numerics] max_memory = bytes`.
fn with_memory(job: &str, bytes: &str) -> String {
    format!("{job}[numerics]\nmax_memory = {bytes}\n")
}

fn refused(command: &str, job: &str) -> String {
    let dir = tempfile::tempdir().expect("temp dir");
    std::fs::write(dir.path().join("job.toml"), job).expect("job written");
    let (code, _, stderr) = etde(dir.path(), &[command, "job.toml", "-q", "-o", "out.h5"]);
    assert_eq!(code, 2, "{command}: {stderr}");
    assert!(!dir.path().join("out.h5").exists(), "{command}: an output despite exit 2");
    stderr
}

// ---- one rule for numerics.max_memory ---------------------------------------

#[test]
fn max_memory_out_of_range_is_an_error_in_region_and_simulate() {
    for bytes in ["1000.0", "1e300"] {
        for (command, job) in [("region", REGION_JOB), ("simulate", SIMULATE_JOB), ("evolve", EVOLVE_CSMA)] {
            let stderr = refused(command, &with_memory(job, bytes));
            assert!(
                stderr.contains("numerics.max_memory") && stderr.contains("[2^20, 2^60]"),
                "{command} with max_memory = {bytes}: {stderr}"
            );
        }
    }
}

#[test]
fn max_memory_in_range_is_the_limit_every_command_checks() {
    // 1 MiB cannot hold the region's planes at 1000 × 1000 points: the
    // limit given is the one applied (not the default).
    let job = REGION_JOB.replace(
        "p_event_points = 3\npersistence_points = 3",
        "p_event_points = 1000\npersistence_points = 1000",
    );
    let stderr = refused("region", &with_memory(&job, "1048576.0"));
    assert!(stderr.contains("region.p_event_points") && stderr.contains("1.0 MiB"), "{stderr}");
    let parsed = config::parse(&with_memory(REGION_JOB, "1048576.0")).expect("a job");
    assert_eq!(config::max_memory(&parsed).ok(), Some(1 << 20));
    let parsed = config::parse(REGION_JOB).expect("a job");
    assert_eq!(config::max_memory(&parsed).ok(), Some(etde::tolerances::default_max_memory()));
}

// ---- one [network] parser ------------------------------------------------------

/// The error of `simulate` and of `evolve` on the same `[network]`.
fn both(network: &str) -> (String, String) {
    let sim = SIMULATE_JOB.replace("nodes = 2\npersistence = 0.4\nattempts = 10\n", network);
    let evo = EVOLVE_CSMA.replace("nodes = 2\npersistence = 0.4\nattempts = 10\n", network);
    let sim =
        config::simulate_job(&config::parse(&sim).expect("a job")).expect_err("simulate refuses").to_string();
    let evo =
        config::evolve_job(&config::parse(&evo).expect("a job")).expect_err("evolve refuses").to_string();
    (sim, evo)
}

#[test]
fn simulate_and_evolve_give_one_rule_for_each_network_key() {
    for (network, says) in [
        ("nodes = 2\npersistence = 0.4\nattempts = 0\n", ["network.attempts", "1..=10000 (R ≥ 1)"]),
        ("nodes = 0\npersistence = 0.4\nattempts = 10\n", ["network.nodes", "1..=100000 (M ≥ 1)"]),
        (
            "nodes = 2\npersistence = [0.4, 0.5]\nattempts = 3\n",
            ["network.persistence", "(network.attempts = 3)"],
        ),
        ("nodes = 2\npersistence = 1.5\nattempts = 3\n", ["network.persistence", "a probability in (0, 1]"]),
        ("nodes = 2\npersistence = [0.4, 0.0]\n", ["network.persistence.2", "a probability in (0, 1]"]),
        ("nodes = 2\npersistence = []\n", ["network.persistence", "at least one value"]),
        ("nodes = 2\nattempts = 10\n", ["network.persistence", "missing"]),
        (
            "nodes = 2\npersistence = 0.4\nmodel = \"aloha\"\n",
            ["network.model", "\"bianchi\", \"exact\" or \"coupled\""],
        ),
    ] {
        let (sim, evo) = both(network);
        for s in says {
            assert!(sim.contains(s), "simulate, {network:?}: {sim}");
            assert!(evo.contains(s), "evolve, {network:?}: {evo}");
        }
    }
}

#[test]
fn nodes_of_a_heterogeneous_network_count_the_loops_in_every_command() {
    let systems = "[[systems]]\nA = 1.5\nnoise_cov = 1.0\nB = 1.0\ncount = 2\n\
                   [[systems]]\nA = 0.5\nnoise_cov = 1.0\nB = 1.0\n";
    let net = "[network]\nnodes = 2\npersistence = 0.4\nattempts = 10\n";
    let rest = "[thresholds]\nvalues = [1.0]\ndelays = 4\n";
    let sim = format!("{systems}{net}{rest}[simulate]\nperiods = 200\nwarmup = 10\nreplications = 2\n");
    let evo = format!("{systems}{net}{rest}");
    let sim = config::simulate_job(&config::parse(&sim).expect("a job")).expect_err("3 loops").to_string();
    let evo = config::evolve_job(&config::parse(&evo).expect("a job")).expect_err("3 loops").to_string();
    for e in [sim, evo] {
        assert!(
            e.contains("network.nodes") && e.contains("the number of [[systems]] loops (3, counts included)"),
            "{e}"
        );
    }
}

#[test]
fn each_command_reads_its_subset_of_network_keys() {
    // simulate: delivery = s is the check mode beside the CSMA keys (no
    // persistence needed), busy is refused.
    let check = SIMULATE_JOB.replace("persistence = 0.4\nattempts = 10\n", "delivery = 0.5\n");
    let job = config::simulate_job(&config::parse(&check).expect("a job")).expect("the check mode");
    assert_eq!(job.fixed_delivery, Some(0.5));
    assert_eq!(job.persistence, vec![1.0]);
    assert_eq!(job.nodes(), 2);
    let busy = SIMULATE_JOB.replace("attempts = 10\n", "attempts = 10\nbusy = 0.3\n");
    let e = config::simulate_job(&config::parse(&busy).expect("a job")).expect_err("busy").to_string();
    assert!(e.contains("network.busy") && e.contains("not used by `simulate`"), "{e}");
    // evolve: busy = p with persistence is a fixed network; nodes beside a
    // fixed delivery are refused.
    let fixed = EVOLVE_CSMA
        .replace("nodes = 2\npersistence = 0.4\nattempts = 10\n", "busy = 0.5\npersistence = 0.4\n");
    let job = config::evolve_job(&config::parse(&fixed).expect("a job")).expect("a fixed network");
    match job.network {
        config::NetworkChoice::Fixed { delivery, .. } => {
            assert!((delivery - 0.2).abs() < 1e-15, "{delivery}")
        }
        other => panic!("a fixed network expected: {other:?}"),
    }
    let both = EVOLVE_CSMA.replace("persistence = 0.4\nattempts = 10\n", "delivery = 0.5\n");
    let e = config::evolve_job(&config::parse(&both).expect("a job")).expect_err("nodes").to_string();
    assert!(e.contains("network.nodes") && e.contains("fixed"), "{e}");
    // region: persistence is swept, attempts default to 1.
    let swept = REGION_JOB.replace("attempts = 10\n", "attempts = 10\npersistence = 0.4\n");
    let e = config::region_job(&config::parse(&swept).expect("a job")).expect_err("persistence").to_string();
    assert!(e.contains("network.persistence") && e.contains("not used by `region`"), "{e}");
    let one = REGION_JOB.replace("attempts = 10\n", "");
    let pb = config::region_job(&config::parse(&one).expect("a job")).expect("R = 1");
    assert_eq!((pb.nodes, pb.attempts), (5, 1));
}

// ---- [majorize], [design], dotted keys and job files in config -------------------

#[test]
fn majorize_design_dotted_keys_and_job_files_live_in_config() {
    let parsed = config::parse("[majorize]\nradius_points = 2\n").expect("a job");
    let e = config::majorize_params(&parsed).expect_err("too few").to_string();
    assert!(e.contains("majorize.radius_points"), "{e}");
    let mut t: toml::Table = "[[systems]]\nA = 1.0\n".parse().expect("toml");
    config::dotted::set_dotted(&mut t, "systems.1.A", toml::Value::Float(2.0)).expect("set");
    assert_eq!(t["systems"][0]["A"].as_float(), Some(2.0));
    assert!(config::dotted::has_dotted(&t, "systems.1.A"));
    let job: toml::Table = "[system]\nA = 1.5\nnoise_cov = 1.0\n[network]\nnodes = 5\npersistence = 0.4\n\
                            attempts = 10\n[policy]\nkind = \"constant\"\np_event = 0.8\n[design]\nscan = 1\n"
        .parse()
        .expect("toml");
    let e = config::DesignProblem::new(&job).expect_err("scan = 1").to_string();
    assert!(e.contains("design.scan") && e.contains("2..=200"), "{e}");
    let dir = tempfile::tempdir().expect("temp dir");
    let e = config::read_job(dir.path()).expect_err("a folder").to_string();
    assert!(e.contains("a regular file"), "{e}");
}

// ---- layers: engines and models do not import config -----------------------------

fn rust_files(dir: &std::path::Path, out: &mut Vec<std::path::PathBuf>) {
    for e in std::fs::read_dir(dir).expect("a source folder").flatten() {
        let p = e.path();
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

#[test]
fn no_file_below_config_imports_config() {
    let src = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = vec![src.join("limits.rs"), src.join("tolerances.rs")];
    for dir in ["engine", "model", "simulate"] {
        rust_files(&src.join(dir), &mut files);
    }
    let offenders: Vec<String> = files
        .iter()
        .filter(|f| std::fs::read_to_string(f).expect("a source file").contains("crate::config"))
        .map(|f| f.display().to_string())
        .collect();
    assert!(offenders.is_empty(), "files below config that import it: {offenders:?}");
}
