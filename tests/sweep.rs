//! Long accuracy sweep (ignored by default; run with
//! `cargo test --release --test sweep -- --ignored`): the engine at default
//! settings against the independent Nyström oracle of `tests/common` on a
//! grid of plants, thresholds and delivery probabilities.
#![allow(clippy::needless_range_loop)]

mod common;

use etde::engine::scalar::solve;
use etde::engine::scalar::Estimate;
use etde::engine::scalar::EvolutionRequest;
use etde::engine::scalar::{EvolutionParams, EvolutionProblem};
use etde::par::Par;
use etde::progress::Progress;

#[test]
#[ignore = "about 20 s; run with --ignored"]
fn default_settings_reach_1e_10_across_a_parameter_sweep() {
    let mut worst: f64 = 0.0;
    let mut n = 0;
    for &a in &[-1.8, -1.1, -0.5, 0.3, 0.9, 1.0, 1.4, 2.1] {
        for &(d1, d2) in &[(0.1, 0.4), (1.0, 1.0), (2.5, 0.7)] {
            for &s in &[0.2, 0.9] {
                let deltas = [d1, d2, d2, 0.5 * (d1 + d2)];
                let pb = EvolutionProblem { a, noise_var: 0.8, thresholds: deltas.to_vec(), delivery: s };
                let (res, est) = solve(
                    &EvolutionRequest::from(&pb)
                        .params(EvolutionParams::default())
                        .estimate(Estimate::Refined),
                    Par::default(),
                    &Progress::off(),
                )
                .map(|e| (e.result, e.estimate.expect("estimate")))
                .unwrap();
                let (p_ref, v_ref) = common::nystrom(a, 0.8, &deltas, s, 16.0);
                for d in 0..deltas.len() {
                    let err = (res.p_event[d] - p_ref[d]).abs();
                    worst = worst.max(err);
                    assert!(err <= 1e-10, "A={a} Δ={deltas:?} s={s} d={}: {err:e}", d + 1);
                    assert!(est.p_event[d] <= 1e-10);
                }
                for d in 0..=deltas.len() {
                    let rel = ((res.variance_predicted[d] - v_ref[d]) / v_ref[d]).abs();
                    worst = worst.max(rel);
                    assert!(rel <= 1e-10, "A={a} Δ={deltas:?} s={s} d={d}: rel {rel:e}");
                }
                n += 1;
            }
        }
    }
    println!("{n} cases, worst error {worst:e}");
}
