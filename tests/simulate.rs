//! The Monte Carlo referee against the density evolution, the exact network
//! model, the public simulation figure, closed forms, and bad input.
#![allow(clippy::needless_range_loop)]

mod common;

use etde::commands::simulate_from_text;
use etde::engine::scalar::solve;
use etde::engine::scalar::EvolutionRequest;
use etde::engine::scalar::{EvolutionParams, EvolutionProblem};
use etde::par::Par;
use etde::progress::Progress;
use nalgebra::DMatrix;

fn within(sim: f64, se: f64, want: f64, k: f64, what: &str) {
    assert!(se.is_finite() && se > 0.0, "{what}: no standard error");
    assert!(
        (sim - want).abs() <= k * se,
        "{what}: simulated {sim} ± {se} vs {want} ({:.1} SE)",
        (sim - want).abs() / se
    );
}

#[test]
fn one_loop_without_contention_matches_the_density_evolution() {
    // M = 1, persistence 0.5, R = 1: an event is delivered with s = 0.5,
    // independent of everything else, exactly the model's assumption.
    let job = "[system]\nA = 1.2\nnoise_cov = 1.0\n[network]\nnodes = 1\npersistence = 0.5\nattempts = 1\n\
               [thresholds]\nvalues = [0.8, 1.2, 1.6]\n\
               [simulate]\nperiods = 100000\nwarmup = 100\nreplications = 16\nseed = 3\n";
    let out = simulate_from_text(job, Par::default()).unwrap();
    // D = 40 so that the idle chain's tail beyond D is negligible.
    let mut th = vec![0.8, 1.2];
    th.resize(40, 1.6);
    let pb = EvolutionProblem { a: 1.2, noise_var: 1.0, thresholds: th, delivery: 0.5 };
    let res =
        solve(&EvolutionRequest::from(&pb).params(EvolutionParams::default()), Par::Seq, &Progress::off())
            .map(|e| e.result)
            .unwrap();
    let ty = &out.result.types[0];
    for d in 0..6 {
        within(ty.p_event[d].value, ty.p_event[d].se, res.p_event[d], 4.0, &format!("p_event d = {}", d + 1));
    }
    // Reliability = π(I,0) of the evolution's chain.
    let idle = etde::engine::markov::idle_distribution(&res.p_event, 0.5);
    within(ty.reliability.value, ty.reliability.se, idle.pi_idle[0], 4.0, "reliability");
    // And the analytic prediction printed beside it agrees (M = 1: both models exact).
    let pr = &out.predictions.as_ref().unwrap()[0];
    assert!((pr.reliability_bianchi - pr.reliability_exact).abs() < 1e-12);
}

#[test]
fn bernoulli_events_reproduce_the_exact_intra_period_model() {
    // i.i.d. Bernoulli(0.8) events on M = 5, R = 10, pα = 0.4: the exact
    // model's 0.6350771752 (public reference table) within a few SE, and not
    // Bianchi's optimistic 0.7056.
    let r = common::reference();
    let want = r["decoupling_check"]["exact_intra_period_reliability"].as_float().unwrap();
    let job = "[system]\nA = 1.5\nnoise_cov = 1.0\n[network]\nnodes = 5\npersistence = 0.4\nattempts = 10\n\
               [policy]\nkind = \"constant\"\np_event = 0.8\n\
               [simulate]\nperiods = 20000\nwarmup = 10\nreplications = 16\nseed = 5\ntrigger = \"bernoulli\"\n";
    let out = simulate_from_text(job, Par::default()).unwrap();
    let rel = out.result.types[0].reliability;
    within(rel.value, rel.se, want, 4.0, "reliability");
    assert!(rel.value < 0.7056 - 0.05);
    let pr = &out.predictions.as_ref().unwrap()[0];
    assert!((pr.reliability_exact - want).abs() < 1e-12);
}

#[test]
fn default_design_matches_the_public_monte_carlo_figure() {
    // The public table's independent simulation: 0.63744, SE 4e-5.
    let r = common::reference();
    let want = r["decoupling_check"]["monte_carlo_reliability"].as_float().unwrap();
    let out = simulate_from_text(etde::config::SIMULATE_EXAMPLE, Par::default()).unwrap();
    let rel = out.result.types[0].reliability;
    let se = (rel.se * rel.se + 4e-5 * 4e-5).sqrt();
    assert!((rel.value - want).abs() <= 4.0 * se, "{} ± {} vs {want}", rel.value, rel.se);
    assert_eq!(out.result.node_reliability.len(), 5);
    assert_eq!(out.result.traces.len(), 5);
    assert_eq!(out.result.traces[0].len(), 20000);
}

#[test]
fn always_delivered_loops_have_closed_form_errors() {
    // Tiny thresholds, one node, persistence 1: every period is delivered,
    // so x̂^c = x (zero estimation error) and the predicted error is w:
    // E‖x − x̂^s‖² = tr Σw. Scalar and vector paths.
    for (sys, trace) in [
        ("A = 1.3\nnoise_cov = 2.0\n", 2.0),
        ("A = [[1.1, 0.4], [-0.2, 0.9]]\nnoise_cov = [[1.0, 0.3], [0.3, 0.5]]\nB = [[1.0], [0.5]]\n", 1.5),
    ] {
        let job = format!(
            "[system]\n{sys}[network]\nnodes = 1\npersistence = 1.0\nattempts = 1\n[thresholds]\nvalues = [1e-9]\n\
             [simulate]\nperiods = 20000\nwarmup = 10\nreplications = 8\nseed = 1\n"
        );
        let out = simulate_from_text(&job, Par::default()).unwrap();
        let ty = &out.result.types[0];
        assert!((ty.reliability.value - 1.0).abs() < 1e-15);
        assert!(ty.est2.value.abs() < 1e-20);
        within(ty.pred2.value, ty.pred2.se, trace, 4.0, "prediction error");
    }
}

#[test]
fn dare_gain_matches_the_scalar_closed_form() {
    // P = [−((1 − A²)R − QB²) + √(((1 − A²)R − QB²)² + 4B²QR)] / (2B²), L = BPA/(R + B²P).
    for &(a, b, q, r) in &[(1.5, 1.0, 1.0, 1.0), (0.7, 2.0, 3.0, 0.5), (-2.0, 0.5, 1.0, 2.0)] {
        let c: f64 = (1.0 - a * a) * r - q * b * b;
        let p = (-c + (c * c + 4.0 * b * b * q * r).sqrt()) / (2.0 * b * b);
        let l = b * p * a / (r + b * b * p);
        let m = |v: f64| DMatrix::from_element(1, 1, v);
        let (pp, ll) = etde::simulate::dare::lq_gain(&m(a), &m(b), &m(q), &m(r)).unwrap();
        assert!((pp[(0, 0)] - p).abs() < 1e-10 * p, "P {} vs {p}", pp[(0, 0)]);
        assert!((ll[(0, 0)] - l).abs() < 1e-10 * l.abs(), "L {} vs {l}", ll[(0, 0)]);
    }
}

#[test]
fn same_bits_with_one_and_two_threads() {
    let job = "[system]\nA = 1.0\nnoise_cov = 1.0\n[network]\nnodes = 4\npersistence = 0.4\nattempts = 10\n\
               [thresholds]\nvalues = [0.25]\n[simulate]\nperiods = 3000\nwarmup = 100\nreplications = 12\nseed = 9\ntraces = 2\n";
    let one = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
    let two = rayon::ThreadPoolBuilder::new().num_threads(2).build().unwrap();
    let a = one.install(|| simulate_from_text(job, Par::default())).unwrap();
    let b = two.install(|| simulate_from_text(job, Par::default())).unwrap();
    let s = simulate_from_text(job, Par::Seq).unwrap();
    for o in [&b, &s] {
        for (x, y) in a.result.node_reliability.iter().zip(&o.result.node_reliability) {
            assert_eq!(x.value.to_bits(), y.value.to_bits());
            assert_eq!(x.se.to_bits(), y.se.to_bits());
        }
        assert_eq!(a.result.types[0].count, o.result.types[0].count);
        assert_eq!(a.result.types[0].state2.value.to_bits(), o.result.types[0].state2.value.to_bits());
        assert_eq!(a.result.traces, o.result.traces);
    }
}

#[test]
fn bad_simulation_input_is_rejected() {
    let base = "[system]\nA = 1.0\nnoise_cov = 1.0\n[network]\nnodes = 2\npersistence = 0.4\nattempts = 2\n";
    for (extra, word) in [
        ("[thresholds]\nvalues = [0.3]\n[simulate]\nperiods = 0\n", "simulate.periods"),
        ("[thresholds]\nvalues = [0.3]\n[simulate]\nperiods = 100\nwarmup = 100\n", "simulate.warmup"),
        ("[simulate]\nperiods = 100\nwarmup = 10\n", "thresholds"),
        ("[thresholds]\nvalues = [0.3]\n[simulate]\nperiods = 100\nwarmup = 10\ntrigger = \"sometimes\"\n", "simulate.trigger"),
        ("[thresholds]\nvalues = [0.3]\n[simulate]\nperiods = 100\nwarmup = 10\ntraces = 3\n", "simulate.traces"),
        ("[thresholds]\nvalues = [0.3]\n[simulate]\nperiods = 100\nwarmup = 10\nthresholds_file = \"/no/such.h5\"\n", "simulate.thresholds_file"),
        ("[thresholds]\nvalues = [0.3]\n", "simulate"),
    ] {
        let err = simulate_from_text(&format!("{base}{extra}"), Par::Seq).unwrap_err().to_string();
        assert!(err.contains(word), "{word:?} not in: {err}");
    }
    let err = simulate_from_text(
        "[system]\nA = [[1.0, 0.0], [0.0, 1.0]]\nnoise_cov = [[1.0, 2.0], [2.0, 1.0]]\n[network]\nnodes = 1\npersistence = 1.0\n\
         [thresholds]\nvalues = [1.0]\n[simulate]\nperiods = 10\nwarmup = 1\n",
        Par::Seq,
    )
    .unwrap_err()
    .to_string();
    assert!(err.contains("system.noise_cov") && err.contains("positive definite"), "{err}");
}

#[test]
fn thresholds_can_come_from_a_thresholds_output_file() {
    let dir = tempfile::tempdir().unwrap();
    let st = std::process::Command::new(env!("CARGO_BIN_EXE_etde"))
        .args(["thresholds", "-q", "-o", "design.h5"])
        .current_dir(dir.path())
        .status()
        .unwrap();
    assert!(st.success());
    let path = dir.path().join("design.h5");
    let job = format!(
        "[system]\nA = 1.5\nnoise_cov = 1.0\n[network]\nnodes = 5\npersistence = 0.4\nattempts = 10\n\
         [simulate]\nperiods = 2000\nwarmup = 100\nreplications = 8\nseed = 2\nthresholds_file = \"{}\"\n",
        path.display()
    );
    let out = simulate_from_text(&job, Par::default()).unwrap();
    assert_eq!(out.thresholds[0].len(), 12);
    // Delta_1 of the default job (p_event = 0.8, phi_0 = N(0, 1)) in closed
    // form: P(|x| > Delta) = 0.8 at Delta = Phi^-1(0.6) = 0.2533471031357998
    // (Python's statistics.NormalDist().inv_cdf(0.6)).
    assert!((out.thresholds[0][0] - 0.2533471031357998).abs() < 1e-9);
}

#[test]
fn cli_default_writes_the_simulation_datasets() {
    let dir = tempfile::tempdir().unwrap();
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_etde"))
        .args(["simulate"])
        .current_dir(dir.path())
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let stdout = String::from_utf8_lossy(&o.stdout);
    // The job's model (Bianchi, the default) named, every model beside the simulation.
    assert!(
        stdout.contains("models (the job's: Bianchi): Bianchi 0.70563")
            && stdout.contains("exact intra-period 0.63")
            && stdout.contains("coupled 0.63"),
        "{stdout}"
    );
    // The paper's design is certified: its moments settle, and are printed as numbers.
    assert!(!stdout.contains("does not settle"), "{stdout}");
    let f = hdf5::File::open(dir.path().join("simulate_example.h5")).unwrap();
    for (name, shape) in [
        ("simulation/reliability", vec![5]),
        ("simulation/reliability_se", vec![5]),
        ("simulation/p_event", vec![60]),
        ("simulation/p_event_se", vec![60]),
        ("simulation/count", vec![60]),
        ("simulation/traces", vec![5, 20000]),
        ("thresholds/delta", vec![12]),
        ("simulation/prediction_error_second_moment_settled", vec![1]),
        ("simulation/settling/prediction_error_second_moment_running_mean", vec![4]),
    ] {
        assert_eq!(f.dataset(name).unwrap_or_else(|_| panic!("{name}")).shape(), shape, "{name}");
    }
    assert!(f.dataset("simulation/state_second_moment_se").is_ok());
}

#[test]
fn large_networks_use_per_attempt_draws_with_the_same_law() {
    // Above the subset-table limit (1024 nodes) each attempt is drawn on its
    // own; the reliability must still match the exact model.
    let m = 1100;
    let job = format!(
        "[system]\nA = 0.5\nnoise_cov = 1.0\n[network]\nnodes = {m}\npersistence = 0.5\nattempts = 3\n\
         [policy]\nkind = \"constant\"\np_event = 0.002\n\
         [simulate]\nperiods = 3000\nwarmup = 10\nreplications = 8\nseed = 4\ntrigger = \"bernoulli\"\n"
    );
    let out = simulate_from_text(&job, Par::default()).unwrap();
    let rel = out.result.types[0].reliability;
    let pr = &out.predictions.as_ref().unwrap()[0];
    within(rel.value, rel.se, pr.reliability_exact, 4.0, "reliability (per-attempt path)");
}
