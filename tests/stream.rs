//! The Monte Carlo's random stream changed (four xoshiro256++ lanes per
//! replication, normals by a batched ziggurat, the delivered set drawn
//! whole): every data/ example that simulates gives the statistics of the
//! previous stream within their standard errors. The previous figures are
//! data/reference/previous_stream.toml, written by
//! data/reference/previous_stream.py from etde at commit 6866438 (an
//! independent sampler: `rand_distr`'s ziggurat one draw at a time on one
//! stream, the delivered count and each delivered node by its own uniform).

use etde::commands::simulate_from_text;
use etde::par::Par;
use std::path::Path;

/// Standard errors (combined) allowed between the two streams. Per figure
/// the chance of a larger distance is 6e-7 for normal errors and about 2e-3
/// for a t with 7 degrees of freedom (the 8-replication example). Both runs
/// are seeded, so the test is deterministic: a failure is a stream (or a
/// reference) to look at, not noise to rerun.
const Z: f64 = 5.0;

/// Counts below which a delay bin's event probability (or a run length's
/// delivery) is not compared.
const MIN_COUNT: i64 = 1000;

/// The job of an example, as previous_stream.py ran it.
fn job(root: &Path, name: &str) -> String {
    match name.strip_prefix("validation/") {
        Some(net) => {
            let set: toml::Table =
                std::fs::read_to_string(root.join("data/validation/coupled_networks.toml"))
                    .unwrap()
                    .parse()
                    .unwrap();
            let n =
                set["network"].as_array().unwrap().iter().find(|n| n["name"].as_str() == Some(net)).unwrap();
            n["job"].as_str().unwrap().replace("periods = 100000", "periods = 25000")
        }
        None => std::fs::read_to_string(root.join(format!("data/{name}.toml"))).unwrap(),
    }
}

/// `[value, se, …]` of a reference entry.
fn pair(v: &toml::Value) -> (f64, f64) {
    let a = v.as_array().unwrap();
    (a[0].as_float().unwrap(), a[1].as_float().unwrap())
}

/// How many combined standard errors apart; `what` names the figure.
fn apart(old: (f64, f64), new: (f64, f64), what: &str, worst: &mut (f64, String)) {
    let se = old.1.hypot(new.1);
    assert!(se > 0.0 || (old.0 - new.0).abs() <= 1e-12, "{what}: no standard error");
    let z = if se > 0.0 { (old.0 - new.0).abs() / se } else { 0.0 };
    assert!(z <= Z, "{what}: previous stream {} ± {}, today {} ± {} ({z:.1} SE)", old.0, old.1, new.0, new.1);
    if z > worst.0 {
        *worst = (z, what.to_string());
    }
}

#[test]
fn every_example_gives_the_previous_streams_statistics_within_their_errors() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let reference: toml::Table =
        std::fs::read_to_string(root.join("data/reference/previous_stream.toml")).unwrap().parse().unwrap();
    let examples = reference["example"].as_array().unwrap();
    assert!(examples.len() >= 18, "{} examples", examples.len());
    let (mut compared, mut worst) = (0, (0.0, String::new()));
    for ex in examples {
        let name = ex["name"].as_str().unwrap();
        let result = simulate_from_text(&job(root, name), Par::Rayon);
        if ex.get("diverges").and_then(toml::Value::as_bool) == Some(true) {
            assert!(result.is_err(), "{name}: the previous stream diverged, today's did not");
            continue;
        }
        let out = result.unwrap_or_else(|e| panic!("{name}: {e}"));
        let r = &out.result;
        let rel = ex["reliability"].as_array().unwrap();
        assert_eq!(rel.len(), r.node_reliability.len(), "{name}: nodes");
        for (i, (old, new)) in rel.iter().zip(&r.node_reliability).enumerate() {
            apart(pair(old), (new.value, new.se), &format!("{name} node {} reliability", i + 1), &mut worst);
            compared += 1;
        }
        let loops = ex["loop"].as_array().unwrap();
        assert_eq!(loops.len(), r.types.len(), "{name}: loop types");
        for (k, (old, ty)) in loops.iter().zip(&r.types).enumerate() {
            for (key, est, settle) in [
                ("state_second_moment", &ty.state2, &ty.settling.state2),
                ("estimation_error_second_moment", &ty.est2, &ty.settling.est2),
                ("prediction_error_second_moment", &ty.pred2, &ty.settling.pred2),
            ] {
                let settled = old[key].as_array().unwrap()[2].as_bool().unwrap();
                // The verdicts agree for these examples (the unsettled ones are
                // heavy-tailed under any stream); a flip would need a look.
                assert_eq!(settled, settle.settled, "{name} loop {} {key}: settled", k + 1);
                if settled {
                    apart(
                        pair(&old[key]),
                        (est.value, est.se),
                        &format!("{name} loop {} {key}", k + 1),
                        &mut worst,
                    );
                    compared += 1;
                }
            }
            // Per delay bin (d = 1..4) and per failure run (k = 0..3), with
            // the counts behind each.
            for (key, estimates, counts, label) in [
                ("p_event", &ty.p_event, &ty.count, "p_event d ="),
                ("delivery_by_run", &ty.delivery_by_run, &ty.events_by_run, "delivery after failed runs k ="),
            ] {
                for (j, old) in old[key].as_array().unwrap().iter().enumerate() {
                    let count = old.as_array().unwrap()[2].as_integer().unwrap();
                    if count >= MIN_COUNT && (counts[j] as i64) >= MIN_COUNT {
                        let new = &estimates[j];
                        let bin = if key == "p_event" { j + 1 } else { j };
                        apart(
                            pair(old),
                            (new.value, new.se),
                            &format!("{name} loop {} {label} {bin}", k + 1),
                            &mut worst,
                        );
                        compared += 1;
                    }
                }
            }
        }
    }
    assert!(compared >= 200, "only {compared} figures compared");
    eprintln!("{compared} figures compared; the farthest apart: {} at {:.2} SE", worst.1, worst.0);
}
