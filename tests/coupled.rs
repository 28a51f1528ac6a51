//! The coupled network model: the class-resolved evolution (loop side),
//! the counted closure (network side), their fixed point and the verdict.

use etde::engine::scalar::{solve, DensitySelection, EvolutionRequest};
use etde::engine::Schedule;
use etde::par::Par;
use etde::progress::Progress;

fn plain_and_classes(
    a: f64,
    s: f64,
    schedule: Schedule,
) -> (etde::engine::scalar::Evolution, etde::engine::scalar::Evolution) {
    let req = EvolutionRequest::new(a, 1.0, s, schedule).keep(DensitySelection::None);
    let plain = solve(&req, Par::Seq, &Progress::off()).unwrap();
    let classes = solve(&req.clone().by_run(vec![s]), Par::Seq, &Progress::off()).unwrap();
    (plain, classes)
}

#[test]
fn one_delivery_for_every_run_length_is_the_plain_evolution() {
    for (a, s) in [(1.5, 0.6), (0.9, 0.3), (-1.2, 0.8), (0.0, 0.5)] {
        let th = Schedule::Thresholds(vec![0.4, 0.8, 1.1, 1.3, 1.4, 1.4, 1.5, 1.6]);
        let tg = Schedule::Targets(vec![0.5, 0.45, 0.4, 0.4, 0.35, 0.3]);
        for sched in [th, tg] {
            let (p, c) = plain_and_classes(a, s, sched);
            for (d, (x, y)) in p.result.p_event.iter().zip(&c.result.p_event).enumerate() {
                assert!((x - y).abs() < 1e-13, "A = {a}, d = {}: p_event {x} vs {y}", d + 1);
            }
            for (x, y) in p.result.variance_predicted.iter().zip(&c.result.variance_predicted) {
                assert!(((x - y) / x).abs() < 1e-12, "A = {a}: variance {x} vs {y}");
            }
            for (x, y) in p.result.thresholds.iter().zip(&c.result.thresholds) {
                assert!(((x - y) / x).abs() < 1e-12, "A = {a}: threshold {x} vs {y}");
            }
            let t = c.result.classes.clone().unwrap();
            assert!(t.delivery.iter().all(|&d| (d - s).abs() < 1e-15));
        }
    }
}

#[test]
fn a_zero_plant_gives_the_run_length_chain_in_closed_form() {
    // A = 0: every class density is N(0, Σw), so p_{d,k} = P(|w| > Δ_d) and
    // the masses follow the chain on k alone.
    let law = vec![0.9, 0.6, 0.4, 0.3];
    let th = vec![0.5, 0.9, 1.2, 0.7, 1.0, 1.1, 1.3];
    let req = EvolutionRequest::new(0.0, 2.0, 0.5, Schedule::Thresholds(th.clone()))
        .keep(DensitySelection::None)
        .by_run(law.clone());
    let ev = solve(&req, Par::Seq, &Progress::off()).unwrap();
    let t = ev.result.classes.clone().unwrap();
    let tail = |x: f64| libm::erfc(x / (2.0f64 * 2.0).sqrt());
    let mut m = vec![1.0];
    for (d, &delta) in th.iter().enumerate() {
        let p = tail(delta);
        assert!((ev.result.p_event[d] - p).abs() < 1e-14, "d = {}", d + 1);
        let top = law.len() - 1;
        let mut next = vec![0.0; (m.len() + 1).min(top + 1)];
        for (k, &mk) in m.iter().enumerate() {
            next[0] += mk * (1.0 - p);
            next[(k + 1).min(top)] += mk * p * (1.0 - law[k.min(top)]);
        }
        for (k, (x, y)) in t.mass[d + 1].iter().zip(&next).enumerate() {
            assert!((x - y).abs() < 1e-15, "d = {}, k = {k}: {x} vs {y}", d + 1);
        }
        m = next;
        assert!((ev.result.variance_predicted[d + 1] - 2.0).abs() < 1e-14);
    }
}

/// One network of the validation set.
struct Network {
    name: String,
    job: String,
    targets: Vec<f64>,
}

/// `data/validation/coupled_networks.toml`.
fn validation_set() -> Vec<Network> {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("data/validation/coupled_networks.toml");
    let table: toml::Table = std::fs::read_to_string(path).unwrap().parse().unwrap();
    table["network"]
        .as_array()
        .unwrap()
        .iter()
        .map(|n| Network {
            name: n["name"].as_str().unwrap().to_string(),
            job: n["job"].as_str().unwrap().to_string(),
            targets: match n.get("target") {
                Some(toml::Value::Float(p)) => vec![*p],
                Some(toml::Value::Array(a)) => a.iter().map(|v| v.as_float().unwrap()).collect(),
                _ => Vec::new(),
            },
        })
        .collect()
}

/// The verdict's bounds and λ* per loop type from `etde thresholds` (or
/// `etde evolve` for given thresholds).
fn verdicts(job: &str) -> Vec<(String, f64, f64, f64, f64)> {
    let reports: Vec<etde::model::stability::StabilityReport> = if job.contains("values = ") {
        etde::commands::evolve_from_text(job).unwrap().loops.into_iter().map(|l| l.stability).collect()
    } else {
        etde::commands::thresholds_from_text(job).unwrap().loops.into_iter().map(|l| l.stability).collect()
    };
    reports
        .iter()
        .map(|r| {
            (
                r.real.level.code().to_string(),
                r.real.failure_run_rate,
                r.certificate.worst.delivery,
                r.real.floor.delivery,
                r.real.tail_index,
            )
        })
        .collect()
}

/// The validation set, short: every verdict between its bounds, and the
/// accuracy lines of the coupled model against `etde simulate` (1e6
/// periods per network; docs/validation.md has the long runs).
#[test]
fn the_coupled_model_meets_its_accuracy_lines_on_the_validation_set() {
    let set = validation_set();
    assert!(set.len() >= 12, "{} networks", set.len());
    let mut report = Vec::new();
    for net in &set {
        let short = net.job.replace("periods = 100000", "periods = 25000");
        let verdicts = verdicts(&net.job);
        for (level, lambda, s_worst, s_floor, _) in &verdicts {
            if lambda.is_finite() {
                assert!(
                    1.0 - s_floor <= lambda + 1e-9 && *lambda <= 1.0 - s_worst + 1e-9,
                    "{}: lambda* = {lambda} outside [1 - s_floor, 1 - s_worst] = [{}, {}]",
                    net.name,
                    1.0 - s_floor,
                    1.0 - s_worst
                );
            }
            assert!(level != "undecided", "{}: undecided", net.name);
        }
        let unstable = verdicts.iter().any(|v| v.0.starts_with("unstable"));
        let sim = match etde::commands::simulate_from_text(&short, etde::par::Par::default()) {
            Ok(s) => s,
            Err(e) => {
                // A diverging simulation is what an unstable verdict predicts.
                assert!(unstable, "{}: {e}", net.name);
                report.push(format!("{}: unstable, the simulation diverges", net.name));
                continue;
            }
        };
        for (k, ty) in sim.result.types.iter().enumerate() {
            let (level, _, _, _, kappa) = &verdicts[k];
            let pr = &sim.predictions.as_ref().unwrap()[k];
            let c = pr.coupled.as_ref().unwrap_or_else(|| panic!("{}: no coupled prediction", net.name));
            let (v, se) = (ty.pred2.value, ty.pred2.se);
            let settled = ty.settling.pred2.settled;
            if level.starts_with("unstable") {
                let hill = ty.settling.tail.map_or(f64::NAN, |t| t.value);
                assert!(
                    !settled || hill < 2.5,
                    "{}: unstable by the model, yet settled (tail index {hill})",
                    net.name
                );
                report.push(format!(
                    "{} loop {}: {level}, simulation settled: {settled}, Hill {hill:.2}",
                    net.name,
                    k + 1
                ));
                continue;
            }
            let cv = c.variance.unwrap_or(f64::NAN);
            let err = (cv - v).abs();
            let band = if *kappa > 4.0 { 0.02 } else { 0.15 };
            assert!(settled, "{} loop {}: {level} but the simulation does not settle", net.name, k + 1);
            assert!(
                err <= (band * v).max(3.0 * se),
                "{} loop {}: coupled {cv} vs simulated {v} ± {se} (kappa {kappa})",
                net.name,
                k + 1
            );
            let me = c.variance_model_error.unwrap_or(0.0);
            assert!(
                err <= me + 3.0 * se,
                "{} loop {}: |{cv} - {v}| = {err} beyond its model error {me} + 3 se",
                net.name,
                k + 1
            );
            if *kappa > 4.0 {
                if let Some(&target) = net.targets.get(k).or(net.targets.first()) {
                    for (d, (p, n)) in ty.p_event.iter().zip(&ty.count).enumerate() {
                        if *n >= 20_000 {
                            assert!(
                                (p.value - target).abs() <= 0.01 + 3.0 * p.se,
                                "{} loop {}, d = {}: simulated p_event {} ± {} vs target {target}",
                                net.name,
                                k + 1,
                                d + 1,
                                p.value,
                                p.se
                            );
                        }
                    }
                }
            }
            report.push(format!(
                "{} loop {}: {level} (kappa {kappa:.2}): simulated {v:.4} ± {se:.4}, coupled {cv:.4} ± {me:.1e} ({:+.2} %), exact {:+.1} %, Bianchi {:+.1} %",
                net.name,
                k + 1,
                100.0 * (cv / v - 1.0),
                100.0 * (pr.variance_exact.unwrap_or(f64::NAN) / v - 1.0),
                100.0 * (pr.variance_bianchi.unwrap_or(f64::NAN) / v - 1.0),
            ));
        }
    }
    eprintln!("{}", report.join("\n"));
}

/// `etde region` under the coupled model, against the real network: at
/// each point of a 2 × 2 map (A = 1.5, M = 5, R = 10) the simulated
/// network (8 × 1e5 periods, its thresholds designed by `etde thresholds`
/// under the same model) gives π(I,0) within the map's model error plus
/// 3 SE, and λ̂'s 95 % interval widened by λ*'s model error covers the
/// map's λ*; the map's point is the `thresholds` command's figure; a
/// p_event = 1 row (every loop always contends, contention fresh each
/// period) is the exact intra-period model's closed form.
#[test]
fn the_coupled_region_is_the_real_network_at_its_points() {
    use etde::commands::{Context, JobCommand, Options, Region};
    let plant = "[system]\nA = 1.5\nnoise_cov = 1.0\n";
    let map = |model: &str, p: [f64; 2]| {
        let job = format!(
            "{plant}[network]\nnodes = 5\nattempts = 10\nmodel = \"{model}\"\n[region]\np_event_points = 2\n\
             persistence_points = 2\np_event_range = [{}, {}]\npersistence_range = [0.2, 0.4]\n",
            p[0], p[1]
        );
        Region.run_text(&job, &Options::default(), Context::quiet()).unwrap()
    };
    let run = map("coupled", [0.5, 0.8]);
    let (pb, r) = (&run.problem, &run.result);
    let c = r.coupled.as_ref().expect("coupled maps");
    assert!(c.failed.iter().flatten().all(|&f| f == 0), "{:?}", c.first_failure);
    // The certificate is a proof for any bounded thresholds: the computed
    // mask must hold wherever it does.
    for (cell, (&cert, &stable)) in r.certified[0].iter().zip(&r.stable[0]).enumerate() {
        assert!(cert == 0 || stable == 1, "cell {cell}: certified but not stable by the coupled model");
    }
    for (cell, (&rel, &lambda)) in r.reliability.iter().zip(&c.failure_run_rate[0]).enumerate() {
        let (p, pa) = (pb.p_event[cell / 2], pb.persistence[cell % 2]);
        let job = format!(
            "{plant}[network]\nnodes = 5\nattempts = 10\npersistence = {pa}\nmodel = \"coupled\"\n[policy]\n\
             kind = \"constant\"\np_event = {p}\n[simulate]\nperiods = 100000\nwarmup = 1000\nreplications = 8\n\
             seed = 5\n"
        );
        let th = etde::commands::thresholds_from_text(&job).unwrap();
        let own = th.loops[0].result.idle(th.joint.as_ref().unwrap().delivery[0]).pi_idle[0];
        assert!((own - rel).abs() <= 1e-9 * rel, "({p}, {pa}): map {rel} vs thresholds {own}");
        let sim = etde::commands::simulate_from_text(&job, etde::par::Par::default()).unwrap();
        let ty = &sim.result.types[0];
        let me = c.reliability_model_error[cell];
        let err = (ty.reliability.value - rel).abs();
        assert!(
            err <= me + 3.0 * ty.reliability.se,
            "({p}, {pa}): map pi(I,0) {rel} vs simulated {} ± {} (model error {me})",
            ty.reliability.value,
            ty.reliability.se
        );
        let run_rate = ty.failure_run_rate.as_ref().expect("failure runs observed");
        let widen = c.failure_run_rate_model_error[0][cell];
        assert!(
            run_rate.interval.0 - widen <= lambda && lambda <= run_rate.interval.1 + widen,
            "({p}, {pa}): map lambda* {lambda} outside the simulated {:?} widened by {widen}",
            run_rate.interval
        );
    }
    let always = map("coupled", [1.0, 1.0]);
    let exact = map("exact", [1.0, 1.0]);
    for (a, b) in always.result.reliability.iter().zip(&exact.result.reliability) {
        assert!((a - b).abs() <= 1e-15, "p_event = 1: coupled {a} vs exact {b}");
    }
    let c = always.result.coupled.as_ref().unwrap();
    for (l, s) in c.failure_run_rate[0].iter().zip(&exact.result.delivery) {
        assert!((l - (1.0 - s)).abs() <= 1e-15);
    }
}

/// A point the coupled model cannot compute (A = 2, p_event = 0.01: the
/// thresholds for 12 delays run off any grid) is NaN and flagged, the
/// others are kept; a map of which no point can be computed is the first
/// point's error.
#[test]
fn a_coupled_region_point_that_cannot_be_computed_is_flagged_not_fatal() {
    use etde::commands::{Context, JobCommand, Options, Region};
    let job = |range: &str| {
        format!(
            "[system]\nA = 2.0\nnoise_cov = 1.0\n[network]\nnodes = 5\nattempts = 10\nmodel = \"coupled\"\n\
             [region]\np_event_points = 2\npersistence_points = 1\np_event_range = {range}\n\
             persistence_range = [0.3, 0.3]\n"
        )
    };
    let run = Region.run_text(&job("[0.01, 0.5]"), &Options::default(), Context::quiet()).unwrap();
    let c = run.result.coupled.as_ref().unwrap();
    assert_eq!(c.failed[0], vec![1, 0]);
    assert!(run.result.reliability[0].is_nan() && c.failure_run_rate[0][0].is_nan());
    assert!(run.result.reliability[1] > 0.0 && run.result.reliability[1] < 0.5);
    assert_eq!(run.result.stable[0][0], 0);
    assert!(
        c.first_failure.as_deref().is_some_and(|w| w.contains("target p_event")),
        "{:?}",
        c.first_failure
    );
    let err = Region.run_text(&job("[0.01, 0.01]"), &Options::default(), Context::quiet()).unwrap_err();
    assert!(err.to_string().contains("target p_event"), "{err}");
}
