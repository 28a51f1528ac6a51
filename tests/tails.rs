//! Small event probabilities with relative accuracy (the Gaussian-mixture
//! tail of `evolution/tail.rs`), against oracles built from positive sums
//! of erfc tails: nested Gauss–Legendre quadrature for the first delays and
//! a Nyström oracle for threshold tables.

mod common;

use common::gaussian_tail;
use etde::engine::scalar::solve;
use etde::engine::scalar::EvolutionRequest;
use etde::engine::scalar::{EvolutionParams, EvolutionProblem};
use etde::engine::Schedule;
use etde::par::Par;
use etde::progress::Progress;
use etde_kernels::{normal, GaussLegendre, Panels};

fn gl(lo: f64, hi: f64, panels: usize) -> (Vec<f64>, Vec<f64>) {
    let g = GaussLegendre::new(32).unwrap();
    let p = Panels::new(lo, hi, panels, &g).unwrap();
    (p.nodes().to_vec(), p.weights().to_vec())
}

#[test]
fn a_nine_digit_probability_keeps_ten_relative_digits() {
    // A = 0.95, Σw = 0.01, Δ = 8σ, s = 1: p₁ = erfc(8/√2) and
    // p₂ = ∫_{|x|≤Δ} φ₀(x) P(|0.95 x + w| > Δ) dx / q₁ by 200 × 32-node
    // panels (a positive integrand: relative accuracy).
    let (a, q, delta) = (0.95, 0.01, 0.8);
    let r = solve(
        &EvolutionRequest::from(&EvolutionProblem {
            a,
            noise_var: q,
            thresholds: vec![delta; 2],
            delivery: 1.0,
        })
        .params(EvolutionParams::default()),
        Par::Seq,
        &Progress::off(),
    )
    .map(|e| e.result)
    .unwrap();
    let p1 = gaussian_tail(0.0, q, delta);
    let (xs, ws) = gl(-delta, delta, 200);
    let q1: f64 = xs.iter().zip(&ws).map(|(x, w)| w * normal::pdf(*x, q)).sum();
    let p2: f64 =
        xs.iter().zip(&ws).map(|(x, w)| w * normal::pdf(*x, q) * gaussian_tail(a * x, q, delta)).sum::<f64>()
            / q1;
    assert!((r.p_event[0] / p1 - 1.0).abs() < 1e-12, "{:e} vs {p1:e}", r.p_event[0]);
    assert!((r.p_event[1] / p2 - 1.0).abs() < 1e-10, "{:e} vs {p2:e}", r.p_event[1]);
    assert!(r.p_event_relative[0] && r.p_event_relative[1]);
}

#[test]
fn a_probability_of_1e_15_is_not_rounded_to_zero() {
    // A = −0.7, Σw = 1, s = 1, Δ = 8, 0.01, 8: p₃ ≈ 1.24e-15 by nested
    // quadrature (φ₁ from φ₀, then the cut at 0.01, then the tail at 8).
    let (a, q) = (-0.7, 1.0);
    let th = [8.0, 0.01, 8.0];
    let r = solve(
        &EvolutionRequest::from(&EvolutionProblem {
            a,
            noise_var: q,
            thresholds: th.to_vec(),
            delivery: 1.0,
        })
        .params(EvolutionParams::default()),
        Par::Seq,
        &Progress::off(),
    )
    .map(|e| e.result)
    .unwrap();
    let (x1, w1) = gl(-8.0, 8.0, 400);
    let q1: f64 = x1.iter().zip(&w1).map(|(x, w)| w * normal::pdf(*x, q)).sum();
    let phi1 = |x: f64| {
        x1.iter().zip(&w1).map(|(u, w)| w * normal::pdf(*u, q) * normal::pdf(x - a * u, q)).sum::<f64>() / q1
    };
    let (x2, w2) = gl(-0.01, 0.01, 4);
    let q2: f64 = x2.iter().zip(&w2).map(|(x, w)| w * phi1(*x)).sum();
    let p3: f64 =
        x2.iter().zip(&w2).map(|(x, w)| w * phi1(*x) * gaussian_tail(a * x, q, 8.0)).sum::<f64>() / q2;
    assert!(p3 > 1e-15 && p3 < 2e-15);
    assert!((r.p_event[2] / p3 - 1.0).abs() < 1e-10, "{:e} vs {p3:e}", r.p_event[2]);
}

#[test]
fn thresholds_for_targets_down_to_1e_18_match_a_positive_sum_oracle() {
    // A = 0.8, s = 0.7, exponential policy p = 0.9, μ = 0.3, D = 35: the
    // targets fall to 1.5e-18 (before: Δ_d off by 3e-3 from d = 27 on, and
    // D = 35 refused).
    let targets: Vec<f64> = (0..35).map(|d| 0.9 * 0.3f64.powi(d)).collect();
    let r = solve(
        &EvolutionRequest::new(0.8, 1.0, 0.7, Schedule::Targets(<[f64]>::to_vec(&targets)))
            .params(EvolutionParams::default()),
        Par::Seq,
        &Progress::off(),
    )
    .map(|e| e.result)
    .unwrap();
    let (delta_ref, _) = common::nystrom_targets(0.8, 1.0, &targets, 0.7);
    let mut worst: f64 = 0.0;
    for d in 0..35 {
        let rel = (r.thresholds[d] / delta_ref[d] - 1.0).abs();
        worst = worst.max(rel);
        assert!(rel < 1e-10, "d = {}: {} vs {} ({rel:e})", d + 1, r.thresholds[d], delta_ref[d]);
        // Above SMALL_P the root-find is absolute (1e-15), below relative.
        let ach = (r.p_event[d] - targets[d]).abs();
        assert!(
            ach < 1e-15 + 1e-12 * targets[d],
            "d = {}: achieved {:e} vs target {:e}",
            d + 1,
            r.p_event[d],
            targets[d]
        );
    }
    println!("worst relative threshold difference to the oracle: {worst:.1e}");
}

#[test]
fn the_mixture_and_the_grid_agree_where_both_are_accurate() {
    // Probabilities just below and just above SMALL_P (1e-4), where the
    // grid's absolute accuracy is still ~1e-12 relative: both paths against
    // the Nyström oracle.
    let mut seen = [false; 2];
    for delta in [4.6, 5.0, 5.4, 5.8, 6.2] {
        let th = [1.0, 1.5, delta];
        let r = solve(
            &EvolutionRequest::from(&EvolutionProblem {
                a: 0.8,
                noise_var: 1.0,
                thresholds: th.to_vec(),
                delivery: 0.6,
            })
            .params(EvolutionParams::default()),
            Par::Seq,
            &Progress::off(),
        )
        .map(|e| e.result)
        .unwrap();
        let (p_ref, _) = common::nystrom(0.8, 1.0, &th, 0.6, 16.0);
        let p = r.p_event[2];
        println!("Δ = {delta}: p = {p:e}");
        if !(1e-6..1e-2).contains(&p) {
            continue;
        }
        seen[usize::from(r.p_event_relative[2])] = true;
        assert!((p / p_ref[2] - 1.0).abs() < 1e-9, "Δ = {delta}: {p:e} vs {:e}", p_ref[2]);
    }
    assert!(seen[0] && seen[1], "both paths exercised: {seen:?}");
}

fn constant_target_job(p: f64, delays: usize) -> String {
    format!(
        "[system]\nA = 1.5\nnoise_cov = 1.0\n[network]\ndelivery = 0.9\n[policy]\nkind = \"constant\"\n\
         p_event = {p:e}\n[thresholds]\ndelays = {delays}\n"
    )
}

#[test]
fn targets_down_to_1e_300_meet_their_target_and_the_idle_chain_keeps_them() {
    // 18.6: the tail ratio 1 − p s rounds to 1 below 1e-16 ("no steady
    // state" at 1e-18), and a target of 1e-30 was met with 1.3e-15.
    for (p, d) in [(1e-18, 2), (1e-30, 3), (1e-100, 3), (1e-300, 2)] {
        let out = etde::commands::thresholds_from_text(&constant_target_job(p, d)).unwrap();
        let l = &out.loops[0];
        for (k, &pe) in l.result.p_event.iter().enumerate() {
            assert!(((pe - p) / p).abs() < 1e-9, "p = {p:e}, d = {}: p_event {pe:e}", k + 1);
        }
        let s = 0.9;
        // Constant p: π(I,0) = ε/(1 − Σ…) ≈ ε = p_γ,D s to rounding for ε ≪ 1
        // (1 − ε rounds to 1); ε within 1e-9 of p s by the target check.
        let eps = l.result.p_event.last().unwrap() * s;
        let rel = (l.idle.pi_idle[0] - eps).abs() / eps;
        assert!(rel < 1e-14, "p = {p:e}: pi(I,0) = {:e} vs {eps:e} ({rel:e})", l.idle.pi_idle[0]);
        assert!(((l.idle.pi_idle[0] - p * s) / (p * s)).abs() < 1e-9);
        // The thresholds against the Nyström oracle (positive erfc sums).
        let (deltas, probs) = common::nystrom_targets(1.5, 1.0, &vec![p; d], s);
        for k in 0..d {
            assert!(((probs[k] - p) / p).abs() < 1e-9, "oracle meets its own target");
            let rel = ((l.result.thresholds[k] - deltas[k]) / deltas[k]).abs();
            assert!(
                rel < 1e-9,
                "p = {p:e}, d = {}: Δ {} vs oracle {} ({rel:e})",
                k + 1,
                l.result.thresholds[k],
                deltas[k]
            );
        }
    }
}

#[test]
fn targets_the_engine_cannot_resolve_are_refused_with_the_reason() {
    // 1e-300 over 40 delays: the mixture's budget runs out after a few
    // delays; the run must say so, not return a threshold that misses.
    match etde::commands::thresholds_from_text(&constant_target_job(1e-300, 40)) {
        Err(etde::error::EtdeError::Numerics(msg)) => {
            assert!(msg.contains("relative accuracy") && msg.contains("thresholds.delays"), "{msg}")
        }
        Err(e) => panic!("wrong error: {e}"),
        Ok(out) => {
            let pe = &out.loops[0].result.p_event;
            assert!(
                pe.iter().all(|q| ((q - 1e-300) / 1e-300).abs() < 1e-9),
                "a result must meet every target"
            );
        }
    }
}
