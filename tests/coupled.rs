//! The coupled network model: the class-resolved evolution (loop side),
//! the counted closure (network side), their fixed point and the verdict.

use etde::engine::scalar::{solve, DensitySelection, EvolutionRequest};
use etde::engine::{Horizon, Schedule};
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
