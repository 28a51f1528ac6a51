//! `etde thresholds` and the network-coupled `etde evolve`.
#![allow(clippy::needless_range_loop)]

mod common;

use etde::commands::{evolve_from_text, thresholds_from_text};
use etde::engine::markov::idle_distribution;
use etde::engine::scalar::solve;
use etde::engine::scalar::EvolutionRequest;
use etde::engine::scalar::{EvolutionParams, EvolutionProblem};
use etde::engine::Schedule;
use etde::model::network::{Csma, NetworkModel};
use etde::par::Par;
use etde::progress::Progress;
use std::path::Path;
use std::process::Command;

#[test]
fn default_design_hits_targets_and_the_papers_reliability() {
    let r = common::reference();
    let t = &r["constant_policy_network"];
    let out = thresholds_from_text(etde::config::THRESHOLD_EXAMPLE).unwrap();
    let lt = &out.loops[0];
    assert_eq!(lt.result.thresholds.len(), 12);
    for d in 0..12 {
        assert!((lt.result.p_event[d] - 0.8).abs() <= 1e-10, "d={}: {}", d + 1, lt.result.p_event[d]);
        assert!(lt.delta_error[d] <= 1e-10);
    }
    let s = lt.delivery;
    assert!((s - t["delivery"].as_float().unwrap()).abs() < 1e-13);
    assert!((lt.idle.pi_idle[0] - t["reliability"].as_float().unwrap()).abs() < 1e-13);
    // Constant policy closed forms: π(I,0) = pγ s and π(I,d) = pγ s (1 − pγ s)^d.
    for d in 0..=12 {
        let closed = 0.8 * s * (1.0 - 0.8 * s).powi(d as i32);
        assert!((lt.idle.pi_idle[d] - closed).abs() < 1e-13, "d={d}");
    }
    // The general path (π from the chain, τ = π(I,0)/s) gives the closed form τ = pγ.
    let general = idle_distribution(&[0.8; 12], s).pi_idle[0] / s;
    let constant = etde::model::joint::LoopType {
        a: 1.5,
        noise_var: 1.0,
        schedule: Schedule::Targets(vec![0.8; 12]),
        count: 5,
        auto: false,
    };
    let closed =
        etde::model::joint::event_rate(&constant, s, &EvolutionParams::default(), &Progress::off()).unwrap();
    assert!((general - closed).abs() < 1e-13 && (closed - 0.8).abs() < 1e-15, "{general} vs {closed}");
    // Thresholds are increasing towards a limit for this unstable plant.
    for d in 1..12 {
        assert!(lt.result.thresholds[d] > lt.result.thresholds[d - 1]);
    }
}

#[test]
fn synthesized_thresholds_fed_back_into_evolve_reproduce_their_targets() {
    let job = "[system]\nA = -1.3\nnoise_cov = 0.6\n[network]\ndelivery = 0.55\n\
               [policy]\nkind = \"additive\"\np_event = 0.3\neta = 0.4\n[thresholds]\ndelays = 8\n";
    let out = thresholds_from_text(job).unwrap();
    let lt = &out.loops[0];
    let pb = EvolutionProblem {
        a: -1.3,
        noise_var: 0.6,
        thresholds: lt.result.thresholds.clone(),
        delivery: 0.55,
    };
    let res =
        solve(&EvolutionRequest::from(&pb).params(EvolutionParams::default()), Par::Seq, &Progress::off())
            .map(|e| e.result)
            .unwrap();
    let targets = &out.job.loops[0].targets;
    assert!((targets[1] - 0.7).abs() < 1e-15 && (targets[2] - 0.86).abs() < 1e-15);
    for d in 0..8 {
        assert!((res.p_event[d] - targets[d]).abs() <= 1e-10, "d={}", d + 1);
    }
}

#[test]
fn policies_give_their_targets_and_reject_values_outside_the_unit_interval() {
    let base = "[system]\nA = 1.2\nnoise_cov = 1.0\n[network]\ndelivery = 0.5\n[thresholds]\ndelays = 5\n";
    let out =
        thresholds_from_text(&format!("{base}[policy]\nkind = \"exponential\"\np_event = 0.9\nmu = 0.5\n"))
            .unwrap();
    for d in 0..5 {
        assert!((out.loops[0].result.p_event[d] - 0.9 * 0.5f64.powi(d as i32)).abs() < 1e-10);
    }
    let out = thresholds_from_text(&format!("{base}[policy]\nkind = \"table\"\np_event = [0.2, 0.5, 0.7]\n"))
        .unwrap();
    assert!((out.loops[0].result.p_event[4] - 0.7).abs() < 1e-10);
    let err =
        thresholds_from_text(&format!("{base}[policy]\nkind = \"additive\"\np_event = 0.6\neta = 0.5\n"))
            .unwrap_err()
            .to_string();
    assert!(err.contains("(0, 1)") && err.contains("d = 2"), "{err}");
    let err = thresholds_from_text(&format!("{base}[policy]\nkind = \"constant\"\np_event = 1.0\n"))
        .unwrap_err()
        .to_string();
    assert!(err.contains("policy") && err.contains("(0, 1)"), "{err}");
}

#[test]
fn heterogeneous_exact_network_is_a_consistent_fixed_point() {
    let job = "[network]\npersistence = 0.5\nattempts = 4\nmodel = \"exact\"\n\
               [[systems]]\nA = 1.5\nnoise_cov = 1.0\npolicy = { kind = \"constant\", p_event = 0.9 }\n\
               [[systems]]\nA = 0.8\nnoise_cov = 2.0\npolicy = { kind = \"exponential\", p_event = 0.5, mu = 0.8 }\n\
               [[systems]]\nA = -1.1\nnoise_cov = 0.5\npolicy = { kind = \"constant\", p_event = 0.3 }\n\
               [thresholds]\ndelays = 6\n";
    let out = thresholds_from_text(job).unwrap();
    let j = out.joint.as_ref().unwrap();
    assert_eq!(j.report.reason, etde::model::fixed_point::StopReason::Converged);
    // Independent check: τ_j from π(I,·) at the solved s_j, then the exact model.
    let tau: Vec<f64> = out
        .loops
        .iter()
        .zip(&out.job.loops)
        .map(|(l, spec)| {
            let idle = idle_distribution(&spec.targets, l.delivery);
            idle.pi_idle[0] / l.delivery
        })
        .collect();
    let st = Csma { persistence: vec![0.5; 4], model: NetworkModel::Exact }.state(&tau);
    for k in 0..3 {
        assert!((st.delivery[k] - out.loops[k].delivery).abs() < 1e-12, "loop {k}");
        for d in 0..6 {
            assert!((out.loops[k].result.p_event[d] - out.job.loops[k].targets[d]).abs() < 1e-10);
        }
    }
    assert!((out.loops[0].delivery - out.loops[2].delivery).abs() > 1e-3);
}

#[test]
fn network_coupled_evolve_is_a_consistent_fixed_point() {
    for model in ["bianchi", "exact"] {
        let job = format!(
            "[system]\nA = 1.0\nnoise_cov = 1.0\n[network]\nnodes = 6\npersistence = 0.4\nattempts = 10\nmodel = \"{model}\"\n\
             [thresholds]\nvalues = [0.25]\ndelays = 40\n"
        );
        let out = evolve_from_text(&job).unwrap();
        let j = out.joint.as_ref().unwrap();
        assert_eq!(j.report.reason, etde::model::fixed_point::StopReason::Converged);
        let s = out.loops[0].problem.delivery;
        let tau = out.loops[0].idle.pi_idle[0] / s;
        let m = if model == "exact" { NetworkModel::Exact } else { NetworkModel::Bianchi };
        let st = Csma { persistence: vec![0.4; 10], model: m }.state(&[tau; 6]);
        assert!((st.delivery[0] - s).abs() < 1e-12, "{model}: {} vs {s}", st.delivery[0]);
    }
}

fn etde(dir: &Path, args: &[&str]) -> (i32, String) {
    let o = Command::new(env!("CARGO_BIN_EXE_etde")).args(args).current_dir(dir).output().unwrap();
    (o.status.code().unwrap_or(-1), String::from_utf8_lossy(&o.stderr).into_owned())
}

#[test]
fn cli_writes_hdf5_and_csv_and_loop_groups() {
    let dir = tempfile::tempdir().unwrap();
    let (code, err) = etde(dir.path(), &["thresholds"]);
    assert_eq!(code, 0, "{err}");
    let f = hdf5::File::open(dir.path().join("threshold_example.h5")).unwrap();
    for name in [
        "thresholds/delta",
        "thresholds/p_event",
        "network/delivery",
        "network/busy",
        "network/reliability",
        "markov/pi_idle",
    ] {
        assert!(f.dataset(name).is_ok(), "{name}");
    }
    assert_eq!(f.dataset("network/busy_per_attempt").unwrap().shape(), vec![1, 10]);
    let csv = std::fs::read_to_string(dir.path().join("threshold_example.csv")).unwrap();
    assert_eq!(csv.lines().count(), 13);
    std::fs::write(
        dir.path().join("het.toml"),
        "[network]\npersistence = 0.4\nattempts = 3\n[policy]\nkind = \"constant\"\np_event = 0.6\n\
         [[systems]]\nA = 1.2\nnoise_cov = 1.0\n[[systems]]\nA = 0.5\nnoise_cov = 3.0\n",
    )
    .unwrap();
    let (code, err) = etde(dir.path(), &["thresholds", "het.toml", "-q"]);
    assert_eq!(code, 0, "{err}");
    let f = hdf5::File::open(dir.path().join("het.h5")).unwrap();
    assert_eq!(f.dataset("loop_2/thresholds/delta").unwrap().shape(), vec![12]);
    assert_eq!(f.dataset("network/delivery").unwrap().shape(), vec![2]);
}

const BAD: &[(&str, &str)] = &[
    ("[system]\nA = 1.5\nnoise_cov = 1.0\n[network]\nnodes = 0\npersistence = 0.4\nattempts = 10\n[policy]\nkind = \"constant\"\np_event = 0.8\n", "network.nodes"),
    ("[system]\nA = 1.5\nnoise_cov = 1.0\n[network]\nnodes = 5\npersistence = 0.4\nattempts = 0\n[policy]\nkind = \"constant\"\np_event = 0.8\n", "network.attempts"),
    ("[system]\nA = 1.5\nnoise_cov = 1.0\n[network]\nnodes = 5\npersistence = 1.4\nattempts = 10\n[policy]\nkind = \"constant\"\np_event = 0.8\n", "network.persistence"),
    ("[system]\nA = 1.5\nnoise_cov = 1.0\n[network]\nnodes = 5\npersistence = [0.4, 0.5]\nattempts = 3\n[policy]\nkind = \"constant\"\np_event = 0.8\n", "one value per attempt"),
    ("[system]\nA = 1.5\nnoise_cov = 1.0\n[network]\nbusy = 1.0\npersistence = 0.4\n[policy]\nkind = \"constant\"\np_event = 0.8\n", "network.busy"),
    ("[system]\nA = 1.5\nnoise_cov = 1.0\n[network]\nbusy = 0.3\ndelivery = 0.5\n[policy]\nkind = \"constant\"\np_event = 0.8\n", "not both"),
    ("[system]\nA = 1.5\nnoise_cov = 1.0\n[network]\nnodes = 5\npersistence = 0.4\nmodel = \"aloha\"\n[policy]\nkind = \"constant\"\np_event = 0.8\n", "network.model"),
    ("[system]\nA = 1.5\nnoise_cov = 1.0\n[network]\nnodes = 5\npersistence = 0.4\n[policy]\nkind = \"steady\"\np_event = 0.8\n", "policy.kind"),
    ("[system]\nA = 1.5\nnoise_cov = 1.0\n[network]\nnodes = 5\npersistence = 0.4\n[policy]\nkind = \"constant\"\np_event = 0.0\n", "(0, 1)"),
    ("[network]\nnodes = 3\npersistence = 0.4\n[policy]\nkind = \"constant\"\np_event = 0.5\n[[systems]]\nA = 1.0\nnoise_cov = 1.0\n[[systems]]\nA = 1.0\nnoise_cov = 1.0\n", "number of [[systems]]"),
    ("[system]\nA = 1.5\nnoise_cov = 1.0\n[network]\nnodes = 5\npersistence = 0.4\n", "policy"),
];

#[test]
fn bad_network_and_policy_input_is_rejected_and_nothing_is_written() {
    for (i, (text, word)) in BAD.iter().enumerate() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join("job.toml"), text).unwrap();
        let (code, err) = etde(dir.path(), &["thresholds", "job.toml"]);
        assert_eq!(code, 2, "case {i}: {err}");
        assert!(err.contains(word), "case {i}: {word:?} not in {err}");
        let files: Vec<_> = std::fs::read_dir(dir.path()).unwrap().collect();
        assert_eq!(files.len(), 1, "case {i}: something was written");
    }
}

#[test]
fn heterogeneous_network_coupled_evolve_is_a_consistent_fixed_point() {
    let job = "[network]\npersistence = [0.3, 0.5, 0.7]\nmodel = \"bianchi\"\n\
               [[systems]]\nA = 1.2\nnoise_cov = 1.0\nthresholds = { values = [0.5, 1.0], delays = 10 }\n\
               [[systems]]\nA = -0.7\nnoise_cov = 2.0\nthresholds = { values = [2.0], delays = 6 }\n";
    let out = evolve_from_text(job).unwrap();
    assert_eq!(out.joint.as_ref().unwrap().report.reason, etde::model::fixed_point::StopReason::Converged);
    let tau: Vec<f64> = out.loops.iter().map(|l| l.idle.pi_idle[0] / l.problem.delivery).collect();
    let st = Csma { persistence: vec![0.3, 0.5, 0.7], model: NetworkModel::Bianchi }.state(&tau);
    for k in 0..2 {
        assert!((st.delivery[k] - out.loops[k].problem.delivery).abs() < 1e-12, "loop {k}");
    }
    assert_eq!(out.loops[0].result.p_event.len(), 10);
    assert_eq!(out.loops[1].result.p_event.len(), 6);
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("h.toml"), job).unwrap();
    let (code, err) = etde(dir.path(), &["evolve", "h.toml", "-q"]);
    assert_eq!(code, 0, "{err}");
    let f = hdf5::File::open(dir.path().join("h.h5")).unwrap();
    assert_eq!(f.dataset("loop_1/evolution/p_event").unwrap().shape(), vec![10]);
    assert_eq!(f.dataset("loop_2/markov/pi_idle").unwrap().shape(), vec![7]);
    assert_eq!(f.dataset("network/delivery").unwrap().shape(), vec![2]);
    assert_eq!(f.dataset("network/busy_per_attempt").unwrap().shape(), vec![2, 3]);
}
