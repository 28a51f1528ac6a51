//! Long horizons (issue: unlimited horizons and horizon-aware estimates):
//! windowed grids against an independent windowed Nyström oracle and
//! against full grids, horizons of 10⁴, `delays = "auto"` with horizon
//! error estimates checked against much longer horizons, asymptotic
//! Theorem 1 verdicts, bounded work and the network at scale.
#![allow(clippy::needless_range_loop)]

mod common;

use etde::engine::markov::idle_distribution;
use etde::engine::scalar::solve;
use etde::engine::scalar::Estimate;
use etde::engine::scalar::EvolutionRequest;
use etde::engine::scalar::{DensitySelection, EvolutionParams, EvolutionProblem, HorizonMonitor};
use etde::engine::Horizon;
use etde::par::Par;
use etde::progress::Progress;

fn problem(a: f64, delta: f64, s: f64, d: usize) -> EvolutionProblem {
    EvolutionProblem { a, noise_var: 1.0, thresholds: vec![delta; d], delivery: s }
}

/// Small windows so that windowing starts after two or three steps.
fn small_window() -> EvolutionParams {
    EvolutionParams { window_points: 256, ..Default::default() }
}

#[test]
fn windowed_grids_match_the_windowed_nystrom_oracle_over_60_delays() {
    // (A, Δ, s): spreading with p -> 1, a negative plant, and s = 1 where the
    // density stays concentrated.
    for &(a, delta, s) in &[(2.0f64, 1.0, 0.4), (-1.5, 0.7, 0.9), (3.0, 0.5, 1.0), (1.3, 2.0, 0.6)] {
        let d = 60;
        let x_max: f64 = 14.0 / (a.abs() - 1.0).min(1.0) + delta;
        let (p_ref, v_ref) = common::nystrom_window(a, 1.0, delta, s, d, x_max);
        let res = common::evolved(
            EvolutionRequest::from(&problem(a, delta, s, d))
                .params(small_window())
                .keep(DensitySelection::None),
        );
        assert!(res.steps.iter().filter(|st| st.windowed).count() >= 40, "A = {a}: windowing used");
        let mut worst: f64 = 0.0;
        for k in 0..d {
            let err = (res.p_event[k] - p_ref[k]).abs();
            assert!(
                err < 1e-12,
                "A={a} Δ={delta} s={s} d={}: p {} vs {} ({err:e})",
                k + 1,
                res.p_event[k],
                p_ref[k]
            );
            worst = worst.max(err);
        }
        for k in 0..=d {
            let rel = ((res.variance_predicted[k] - v_ref[k]) / v_ref[k]).abs();
            assert!(rel < 1e-11, "A={a} d={k}: variance rel {rel:e}");
            worst = worst.max(rel);
        }
        println!("A = {a}, Δ = {delta}, s = {s}: worst difference to the oracle {worst:.1e}");
    }
}

#[test]
fn windowed_and_full_grids_agree_to_rounding() {
    // A = 2, D = 12: the full grid reaches 5e5 points; the window holds 864.
    let pb = problem(2.0, 1.0, 0.4, 12);
    let full = EvolutionParams { window_points: 1 << 22, max_points: 1 << 27, ..Default::default() };
    let f = common::evolved(EvolutionRequest::from(&pb).params(full).keep(DensitySelection::None));
    let w = common::evolved(EvolutionRequest::from(&pb).params(small_window()).keep(DensitySelection::None));
    assert!(f.steps.iter().all(|s| !s.windowed) && w.steps.iter().filter(|s| s.windowed).count() >= 9);
    assert!(*f.grid_points.last().unwrap() > 100 * *w.grid_points.last().unwrap());
    for k in 0..12 {
        assert!((f.p_event[k] - w.p_event[k]).abs() < 1e-15, "d={}", k + 1);
        let rel =
            ((f.variance_predicted[k + 1] - w.variance_predicted[k + 1]) / f.variance_predicted[k + 1]).abs();
        assert!(rel < 1e-15, "d={}: {rel:e}", k + 1);
    }
}

#[test]
fn a_horizon_of_ten_thousand_delays_stays_bounded() {
    // |A| > 1 over D = 10⁴ delays: grids stop growing at the window, the
    // densities are not kept, and the event probabilities settle.
    let res = common::evolved(
        EvolutionRequest::from(&problem(-1.5, 1.0, 0.9, 10_000))
            .params(small_window())
            .keep(DensitySelection::None),
    );
    assert!(*res.grid_points.iter().max().unwrap() <= 2048, "{:?}", res.grid_points.iter().max());
    assert!(res.densities.is_empty());
    let (p1, p2) = (res.p_event[9_998], res.p_event[9_999]);
    assert!((p1 - p2).abs() < 1e-15 && p2 > 0.0 && p2 < 1.0, "{p1} {p2}");
    assert!(res.variance_predicted.iter().all(|v| v.is_finite() && *v > 0.0));
    // The same limit a much shorter run settles to (D = 200).
    let short = common::evolved(
        EvolutionRequest::from(&problem(-1.5, 1.0, 0.9, 200))
            .params(small_window())
            .keep(DensitySelection::None),
    );
    assert!((short.p_event[199] - p2).abs() < 1e-14);
}

fn reliability_at(pb: &EvolutionProblem, d: usize) -> (f64, f64) {
    let mut p = pb.clone();
    p.thresholds.resize(d, *pb.thresholds.last().unwrap());
    let r = common::evolved(EvolutionRequest::from(&p).params(small_window()).keep(DensitySelection::None));
    let h = HorizonMonitor::replay(p.delivery, &r.p_event, &r.variance_predicted, None).estimate();
    (idle_distribution(&r.p_event, p.delivery).pi_idle[0], h.reliability.error)
}

#[test]
fn horizon_estimates_track_the_change_to_a_much_longer_horizon() {
    // The estimate at D against the measured |π(I,0)(D) − π(I,0)(400)|, at
    // horizons where that change is far above rounding: within 0.5×–20×.
    let cases = [
        (2.0, vec![1.0], 0.4),
        (1.5, vec![1.0], 0.88),
        (1.2, vec![2.0], 0.3),
        (0.9, vec![0.5, 1.0, 2.0], 0.5),
        (1.0, vec![1.0], 0.2),
        (-1.3, vec![0.3, 2.0], 0.6),
    ];
    for (a, th, s) in cases {
        let pb = EvolutionProblem { a, noise_var: 1.0, thresholds: th.clone(), delivery: s };
        let (long, _) = reliability_at(&pb, 400);
        for d in [8usize, 12, 20] {
            let (v, est) = reliability_at(&pb, d);
            let actual = (v - long).abs();
            if actual < 1e-12 {
                continue;
            }
            let ratio = est / actual;
            assert!((0.5..=20.0).contains(&ratio), "A={a} s={s} D={d}: estimate {est:e}, actual {actual:e}");
        }
    }
}

#[test]
fn auto_horizon_reaches_its_tolerance_and_the_estimate_covers_the_error() {
    for &(a, delta, s) in &[(2.0, 1.0, 0.4), (0.9, 1.0, 0.5), (1.5, 1.0, 0.88)] {
        for tol in [1e-6, 1e-9] {
            let params = EvolutionParams { horizon_tol: tol, ..small_window() };
            let pb = problem(a, delta, s, 1);
            let (res, h) = solve(
                &EvolutionRequest::from(&pb)
                    .params(params)
                    .keep(DensitySelection::None)
                    .horizon(Horizon::Auto { limit: None }),
                Par::Seq,
                &Progress::off(),
            )
            .map(|e| (e.result, e.horizon.expect("auto horizon")))
            .unwrap();
            assert!(h.reliability.error <= tol, "A={a}: {h:?}");
            let pi0 = idle_distribution(&res.p_event, s).pi_idle[0];
            let (long, _) = reliability_at(&pb, 400);
            let actual = (pi0 - long).abs();
            assert!(
                actual <= 20.0 * h.reliability.error.max(1e-15),
                "A={a} tol={tol}: {actual:e} vs {:e}",
                h.reliability.error
            );
            assert!(
                actual <= tol,
                "A={a}: the chosen D = {} misses the tolerance ({actual:e})",
                res.delays()
            );
        }
    }
}

#[test]
fn theorem1_verdict_uses_the_limit_and_does_not_change_with_the_horizon() {
    // Exponential policy p_d = 0.99^d -> 0: the ratios tend to 1, so
    // Theorem 1 fails at every horizon (a last-ratio rule read "holds" at
    // short horizons).
    let job = |d: usize| {
        format!(
            "[system]\nA = 1.1\nnoise_cov = 1.0\n[network]\ndelivery = 0.9\n\
             [policy]\nkind = \"exponential\"\np_event = 0.99\nmu = 0.99\n[thresholds]\ndelays = {d}\n"
        )
    };
    for d in [12, 40, 80] {
        let out = etde::commands::thresholds_from_text(&job(d)).unwrap();
        let st = &out.loops[0].stability;
        assert!(!st.theorem1_holds, "D = {d}: {st:?}");
        assert!((st.ratio_limit - 1.0).abs() < 1e-12, "D = {d}: {}", st.ratio_limit);
    }
    // Given thresholds: the verdict at the auto horizon and at 2x and 4x it.
    for (a, delta, s) in [(1.5, 0.8, 0.95), (2.0, 1.0, 0.4), (0.7, 1.0, 0.5)] {
        let text = |delays: String| {
            format!(
                "[system]\nA = {a}\nnoise_cov = 1.0\n[network]\ndelivery = {s}\n\
                 [thresholds]\nvalues = [{delta}]\ndelays = {delays}\n[numerics]\nwindow_points = 256\n"
            )
        };
        let auto = etde::commands::evolve_from_text(&text("\"auto\"".into())).unwrap();
        let d_auto = auto.loops[0].result.delays();
        let verdict = auto.loops[0].stability.theorem1_holds;
        for k in [2, 4] {
            let out = etde::commands::evolve_from_text(&text((k * d_auto).to_string())).unwrap();
            assert_eq!(out.loops[0].stability.theorem1_holds, verdict, "A={a}: D = {}", k * d_auto);
            assert_eq!(out.loops[0].stability.verdict, auto.loops[0].stability.verdict, "A={a}");
        }
    }
}

#[test]
fn the_default_majorization_example_with_auto_reports_a_horizon_aware_reliability() {
    let text =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/data/majorization_example.toml"))
            .unwrap()
            .replace("delays = 6", "delays = \"auto\"");
    let out = etde::commands::evolve_from_text(&text).unwrap();
    let lp = &out.loops[0];
    assert!(lp.auto && lp.result.delays() > 6);
    assert!(lp.horizon.reliability.error <= 1e-12);
    assert!(lp.reliability_error >= lp.horizon.reliability.error && lp.reliability_error < 1e-11);
    // Against a much longer fixed horizon.
    let long = etde::commands::evolve_from_text(&text.replace("\"auto\"", "300")).unwrap();
    let diff = (long.loops[0].idle.pi_idle[0] - lp.idle.pi_idle[0]).abs();
    assert!(diff <= lp.reliability_error, "{diff:e} vs {:e}", lp.reliability_error);
    // D = 6 (the example as given) carries its much larger horizon error.
    let six = etde::commands::evolve_from_text(&text.replace("\"auto\"", "6")).unwrap();
    let err6 = (six.loops[0].idle.pi_idle[0] - long.loops[0].idle.pi_idle[0]).abs();
    assert!(
        err6 > 1e-4 && six.loops[0].reliability_error >= 0.5 * err6,
        "{err6:e} vs {:e}",
        six.loops[0].reliability_error
    );
}

#[test]
fn overflow_and_extreme_plants_are_errors_or_small_grids_never_loops() {
    let quick = |a: f64, q: f64, d: usize| {
        let pb = EvolutionProblem { a, noise_var: q, thresholds: vec![1.0; d], delivery: 0.4 };
        solve(
            &EvolutionRequest::from(&pb).params(EvolutionParams::default()).keep(DensitySelection::None),
            Par::Seq,
            &Progress::off(),
        )
        .map(|e| e.result)
    };
    // The variance of an unstable loop overflows f64 before D = 520.
    let e = quick(2.0, 1.0, 520).unwrap_err().to_string();
    assert!(e.contains("overflows"), "{e}");
    let e = quick(2.0, 1e305, 20).unwrap_err().to_string();
    assert!(e.contains("overflows") || e.contains("max_points"), "{e}");
    let e = quick(1e200, 1.0, 20).unwrap_err().to_string();
    assert!(e.contains("max_points"), "{e}");
    // Small |A|: a grid that fits, not unbounded padding.
    for a in [1e-5, 3e-6, -1e-9] {
        let r = quick(a, 1.0, 20).unwrap();
        assert!(*r.grid_points.iter().max().unwrap() <= 256, "A = {a}: {:?}", r.grid_points);
        // x ≈ w: p_event ≈ P(|N(0,1)| > 1).
        assert!((r.p_event[19] - 0.3173105078629141).abs() < 1e-4);
    }
}

#[test]
fn refined_settings_of_valid_settings_are_valid() {
    let extremes = [
        EvolutionParams { panel_nodes: 64, ..Default::default() },
        EvolutionParams { domain_sigmas: 40.0, ..Default::default() },
        EvolutionParams { panel_phase: 0.12, ..Default::default() },
        EvolutionParams { max_points: 1 << 27, ..Default::default() },
        EvolutionParams { band_eps: 1e-300, ..Default::default() },
    ];
    for p in extremes {
        p.validate().unwrap();
        p.refined().validate().unwrap_or_else(|e| panic!("{p:?}: {e}"));
        let pb = problem(1.5, 1.0, 0.5, 3);
        etde::engine::scalar::solve(
            &EvolutionRequest::from(&pb).params(p).estimate(Estimate::Refined),
            etde::par::Par::default(),
            &Progress::off(),
        )
        .map(|e| (e.result, e.estimate.expect("estimate")))
        .unwrap();
    }
}

#[test]
fn kept_densities_are_bounded_by_max_memory() {
    let params = EvolutionParams { max_memory: 1 << 20, ..Default::default() };
    let e = solve(
        &EvolutionRequest::from(&problem(1.0, 1.0, 0.5, 3000)).params(params).keep(DensitySelection::All),
        Par::Seq,
        &Progress::off(),
    )
    .map(|e| e.result)
    .unwrap_err()
    .to_string();
    assert!(e.contains("numerics.max_memory") && e.contains("[output] densities"), "{e}");
    let r = common::evolved(
        EvolutionRequest::from(&problem(1.0, 1.0, 0.5, 3000))
            .params(params)
            .keep(DensitySelection::List(vec![0, 7, 3000])),
    );
    assert_eq!(r.density_delays, vec![0, 7, 3000]);
    assert!(r.density(7).is_some() && r.density(8).is_none());
}

#[test]
fn error_estimates_have_a_rounding_floor() {
    // A = 0: every φ_d is N(0, Σw) and the base and refined runs can agree bit
    // for bit; the estimates must still be positive.
    let pb = problem(0.0, 2.0, 0.5, 5);
    let (_, est) = etde::engine::scalar::solve(
        &EvolutionRequest::from(&pb).params(EvolutionParams::default()).estimate(Estimate::Refined),
        etde::par::Par::default(),
        &Progress::off(),
    )
    .map(|e| (e.result, e.estimate.expect("estimate")))
    .unwrap();
    assert!(est.p_event.iter().all(|&e| e > 0.0) && est.variance_relative.iter().all(|&e| e > 0.0));
}

#[test]
fn the_joint_fixed_point_is_found_where_plain_iteration_failed() {
    // A = 0.5, M = 50, R = 2, pα = 0.5, Δ = [0.01, 0.01, 2]: plain iteration
    // collapsed to s = 3e-15 ("no steady state"); the fixed point exists.
    let text = "[system]\nA = 0.5\nnoise_cov = 1.0\n[network]\nnodes = 50\nattempts = 2\npersistence = 0.5\n\
                model = \"bianchi\"\n[thresholds]\nvalues = [0.01, 0.01, 2.0]\ndelays = 3\n";
    let out = etde::commands::evolve_from_text(text).unwrap();
    let s = out.loops[0].problem.delivery;
    assert!((s - 0.09217).abs() < 1e-5, "{s}");
    // Independent check that it is a fixed point: τ(s) from a fresh
    // evolution, then the network model.
    let pb = EvolutionProblem { a: 0.5, noise_var: 1.0, thresholds: vec![0.01, 0.01, 2.0], delivery: s };
    let r = common::evolved(EvolutionRequest::from(&pb).params(EvolutionParams::default()));
    let tau = idle_distribution(&r.p_event, s).pi_idle[0] / s;
    let net = etde::model::network::Csma {
        persistence: vec![0.5; 2],
        model: etde::model::network::NetworkModel::Bianchi,
    };
    let s2 = net.state_per_node(&vec![tau; 50]).delivery[0];
    assert!((s2 - s).abs() < 1e-12, "{s2} vs {s}");
}

#[test]
fn counted_system_tables_equal_repeated_tables() {
    let table = |a: f64, q: f64| format!("[[systems]]\nA = {a}\nnoise_cov = {q}\n");
    let tail = "[network]\npersistence = 0.4\nattempts = 10\nmodel = \"exact\"\n\
                [policy]\nkind = \"constant\"\np_event = 0.8\n[thresholds]\ndelays = 8\n";
    let counted = format!("{}count = 3\n{}count = 2\n{tail}", table(1.5, 1.0), table(0.8, 2.0));
    let repeated = format!(
        "{}{}{}{}{}{tail}",
        table(1.5, 1.0),
        table(1.5, 1.0),
        table(1.5, 1.0),
        table(0.8, 2.0),
        table(0.8, 2.0)
    );
    let a = etde::commands::thresholds_from_text(&counted).unwrap();
    let b = etde::commands::thresholds_from_text(&repeated).unwrap();
    assert_eq!(a.loops.len(), 2);
    assert_eq!(b.loops.len(), 5);
    for (k, kb) in [(0usize, 0usize), (1, 3)] {
        assert!((a.loops[k].delivery - b.loops[kb].delivery).abs() < 1e-13);
        for d in 0..8 {
            assert!((a.loops[k].result.thresholds[d] - b.loops[kb].result.thresholds[d]).abs() < 1e-13);
        }
    }
}

#[test]
fn near_saturation_the_delivery_horizon_error_tracks_the_change() {
    // A = 1.2, M = 10, pα = 0.5, R = 1, Δ = 2: most idle mass sits beyond
    // short horizons and s moved from 0.00132 (D = 20) to 0.00104 (D = 35)
    // with "converged" reported. The horizon estimate of s at D must track
    // the change to the auto horizon, and the auto horizon must meet 1e-12.
    let job = |d: &str| {
        format!(
            "[system]\nA = 1.2\nnoise_cov = 1.0\n[network]\nnodes = 10\npersistence = 0.5\nattempts = 1\n\
             model = \"bianchi\"\n[thresholds]\nvalues = [2.0]\ndelays = {d}\n[output]\ndensities = \"none\"\n"
        )
    };
    let auto = etde::commands::evolve_from_text(&job("\"auto\"")).unwrap();
    let ja = auto.joint.as_ref().unwrap();
    assert!(ja.delivery_horizon_error[0] <= 1e-12, "{:e}", ja.delivery_horizon_error[0]);
    for d in ["20", "35", "60"] {
        let out = etde::commands::evolve_from_text(&job(d)).unwrap();
        let j = out.joint.as_ref().unwrap();
        let actual = (j.delivery[0] - ja.delivery[0]).abs();
        let ratio = j.delivery_horizon_error[0] / actual;
        assert!(
            (0.5..=20.0).contains(&ratio),
            "D = {d}: estimate {:e}, actual {actual:e}",
            j.delivery_horizon_error[0]
        );
    }
}

/// The threshold example at A = 0.9 and p_γ = 0.01 (issue 18.7): the idle
/// chain decays like 0.99^d, so a short horizon leaves most of the idle
/// mass beyond it.
fn slow_tail_job(delays: &str) -> String {
    let text =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/data/threshold_example.toml")).unwrap();
    text.replace("A = 1.5", "A = 0.9")
        .replace("p_event = 0.8", "p_event = 0.01")
        .replace("delays = 12", &format!("delays = {delays}"))
}

/// The rigorous bracket of the expected variance at a horizon long enough
/// that it is tight: partial sum + [tail mass · Σw, the majorizing bound's
/// tail] (independent of the tail extrapolation under test).
fn rigorous(total: Option<(f64, f64)>, rel: f64) -> f64 {
    let (lo, hi) = total.expect("a converging bracket");
    assert!(hi - lo <= rel * hi, "the long horizon's bracket [{lo}, {hi}] is tight");
    0.5 * (lo + hi)
}

#[test]
fn auto_horizon_meets_its_tolerance_on_the_expected_variance() {
    let long = etde::commands::thresholds_from_text(&slow_tail_job("3000")).unwrap();
    let truth = rigorous(long.loops[0].stability.variance_predicted.total(), 1e-12);
    let auto = etde::commands::thresholds_from_text(&slow_tail_job("\"auto\"")).unwrap();
    let l = &auto.loops[0];
    let ev = l.horizon.expected_variance.expect("auto reports an expected variance");
    assert!(l.result.delays() > 20, "auto goes past the transient: D = {}", l.result.delays());
    assert!((ev.value - truth).abs() <= ev.error, "auto: {} +- {:e} vs {truth}", ev.value, ev.error);
    assert!(ev.error <= 1e-9 * truth, "auto meets its tolerance: error {:e}", ev.error);
    let (lo, hi) = l.stability.variance_predicted.total().unwrap();
    assert!(lo <= truth && truth <= hi && hi - lo <= 1e-8 * truth, "printed bracket [{lo}, {hi}] vs {truth}");
    // Fixed horizons: every estimate and bracket contains the truth.
    for d in [6, 9, 10, 12, 20, 30, 60] {
        let out = etde::commands::thresholds_from_text(&slow_tail_job(&d.to_string())).unwrap();
        let l = &out.loops[0];
        if let Some(ev) = l.horizon.expected_variance {
            assert!(
                (ev.value - truth).abs() <= ev.error,
                "D = {d}: {} +- {:e} vs {truth}",
                ev.value,
                ev.error
            );
        }
        let (lo, hi) = l.stability.variance_predicted.total().unwrap();
        assert!(lo <= truth && truth <= hi, "D = {d}: bracket [{lo}, {hi}] vs {truth}");
    }
}

#[test]
fn stored_expected_variance_lies_inside_its_bracket() {
    // data/stable_plant.toml with its horizon varied (18.7: D = 6 stored
    // 0.768 outside [0.7817, 0.9123]); the truth from D = 400.
    let base =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/data/stable_plant.toml")).unwrap();
    let job = |d: usize| base.replace("delays = 10", &format!("delays = {d}"));
    let truth = rigorous(
        etde::commands::evolve_from_text(&job(400)).unwrap().loops[0].stability.variance_predicted.total(),
        1e-12,
    );
    for d in [6, 8, 10, 12, 16, 25, 40] {
        let out = etde::commands::evolve_from_text(&job(d)).unwrap();
        let l = &out.loops[0];
        let (lo, hi) = l.stability.variance_predicted.total().unwrap();
        assert!(lo <= truth && truth <= hi, "D = {d}: bracket [{lo}, {hi}] vs {truth}");
        if let Some(ev) = l.horizon.expected_variance {
            assert!(lo <= ev.value && ev.value <= hi, "D = {d}: stored {} outside [{lo}, {hi}]", ev.value);
            assert!(
                (ev.value - truth).abs() <= ev.error,
                "D = {d}: {} +- {:e} vs {truth}",
                ev.value,
                ev.error
            );
        }
    }
}

#[test]
fn a_converging_variance_sum_is_not_called_divergent() {
    // 18.8: A = 2, s = 0.9, Δ = 1, D = 60: the bound's sum diverges but the
    // terms π(I,d) Var φ_d decay with ratio 0.468; the sum is finite.
    let text = "[system]\nA = 2.0\nnoise_cov = 1.0\n[network]\ndelivery = 0.9\n[thresholds]\nvalues = [1.0]\ndelays = 60\n";
    let out = etde::commands::evolve_from_text(text).unwrap();
    let l = &out.loops[0];
    assert!(l.stability.variance_bound.total().is_none(), "the majorizing sum diverges");
    let (lo, hi) = l.stability.variance_predicted.total().expect("the predicted sum converges");
    let ev = l.horizon.expected_variance.unwrap();
    assert!(lo <= ev.value && ev.value <= hi && hi - lo <= 1e-12 * hi, "[{lo}, {hi}] vs {}", ev.value);
    // π(I,60) ≈ 1e-20: the partial sum is the value to rounding.
    let partial = l.stability.variance_predicted.partial;
    assert!((ev.value - partial).abs() <= 1e-13 * partial, "{} vs partial {partial}", ev.value);
    assert_ne!(l.stability.verdict, etde::model::stability::Verdict::Unstable);
    assert!(!l.stability.reason.contains("diverges (from the terms"), "{}", l.stability.reason);
    // The terms' limit ratio (the horizon estimate's tail) from the
    // windowed Nyström oracle (real-space quadrature, an independent
    // method): (1 - p_d s) Var_d / Var_{d-1} at d = 150, settled.
    let (p, v) = common::nystrom_window(2.0, 1.0, 1.0, 0.9, 150, 15.0);
    let oracle = (1.0 - p[149] * 0.9) * v[150] / v[149];
    assert!((oracle - 0.468).abs() < 1e-3, "the oracle's ratio {oracle}");
    assert!(
        (l.stability.predicted_term_ratio - oracle).abs() < 1e-6,
        "{} vs the oracle's {oracle}",
        l.stability.predicted_term_ratio
    );
}

#[test]
fn bounds_beyond_f64_are_saturated_with_their_logarithm_beside() {
    // 18.9: A = 2, Σw = 1, s = 0.9 at D = 5000 stored variance_bound = inf
    // (NaN at 5000). P̂_d = (4^{d+1} − 1)/3: finite up to d = 511.
    let job = |d: usize| {
        format!("[system]\nA = 2.0\nnoise_cov = 1.0\n[network]\ndelivery = 0.9\n[thresholds]\nvalues = [1.0]\ndelays = {d}\n")
    };
    let out = etde::commands::evolve_from_text(&job(2000)).unwrap();
    let r = &out.loops[0].result;
    assert!(r
        .variance_bound
        .iter()
        .chain(&r.variance_bound_log10)
        .chain(&r.mass_outside_bound)
        .all(|v| v.is_finite()));
    assert!(r.variance_bound[511] < f64::MAX && r.variance_bound[512] >= f64::MAX, "saturated from d = 512");
    for d in [0usize, 10, 511, 512, 1999, 2000] {
        // log10((4^{d+1} − 1)/3) = (d+1) log10 4 − log10 3 (+ a negligible term).
        let want =
            (d as f64 + 1.0) * 4f64.log10() - 3f64.log10() + (1.0 - 4f64.powi(-(d as i32) - 1)).log10();
        let got = r.variance_bound_log10[d];
        assert!((got - want).abs() <= 1e-12 * want.abs().max(1.0), "d = {d}: {got} vs {want}");
    }
    let st = &out.loops[0].stability;
    assert!(st.variance_bound.partial.is_finite() && st.variance_bound.total().is_none());
    let (lo, hi) = st.variance_predicted.total().unwrap();
    // The sum from the windowed Nyström oracle: pi(I,d) = pi(I,0) prod_{k<=d}
    // (1 - p_k s), Var phi_d, summed to d = 120 (the terms fall by 0.47 a
    // delay: the rest is below 1e-35 of the sum).
    let (p, v) = common::nystrom_window(2.0, 1.0, 1.0, 0.9, 120, 15.0);
    let mut weight = vec![1.0];
    for k in 0..120 {
        weight.push(weight[k] * (1.0 - p[k] * 0.9));
    }
    let norm: f64 = weight.iter().sum();
    let oracle: f64 = weight.iter().zip(&v).map(|(w, v)| w / norm * v).sum();
    assert!(
        (hi - lo) <= 1e-12 * hi && (lo - oracle).abs() < 1e-9 * oracle,
        "[{lo}, {hi}] vs the oracle's {oracle}"
    );
}

#[test]
fn stationary_loops_repeat_their_last_step_to_rounding() {
    // 18.5: D = 1e5 with |A| >= 1 took minutes, stepping a loop whose
    // density stopped changing. The fill must agree with stepping every
    // delay: thresholds alternating between 1 and the next double (the
    // inputs never constant, so every step is computed) give the same
    // p_event to rounding.
    // A = ±1.3: windowed grids alternating between two sizes (period 2).
    let d = 1500;
    for a in [1.0f64, 1.5, 2.0, 1.3, -1.3] {
        let filled = common::evolved(
            EvolutionRequest::from(&problem(a, 1.0, 0.9, d))
                .params(EvolutionParams::default())
                .keep(DensitySelection::None),
        );
        let from = filled.stationary_from.expect("a settled loop is filled");
        assert!(from < d / 2, "A = {a}: stationary from {from}");
        let wobble: Vec<f64> =
            (0..d).map(|k| if k % 2 == 0 { 1.0 } else { f64::from_bits(1.0f64.to_bits() + 1) }).collect();
        let pb = EvolutionProblem { a, noise_var: 1.0, thresholds: wobble, delivery: 0.9 };
        let stepped = common::evolved(
            EvolutionRequest::from(&pb).params(EvolutionParams::default()).keep(DensitySelection::None),
        );
        assert!(stepped.stationary_from.is_none());
        for k in 0..d {
            let rel = ((filled.p_event[k] - stepped.p_event[k]) / stepped.p_event[k]).abs();
            assert!(rel < 1e-13, "A = {a}, d = {}: {rel:e}", k + 1);
            let rv = ((filled.variance_predicted[k + 1] - stepped.variance_predicted[k + 1])
                / stepped.variance_predicted[k + 1])
                .abs();
            assert!(rv < 1e-13, "A = {a}, d = {}: variance {rv:e}", k + 1);
        }
    }
    // Kept densities of a filled period-2 cycle match their grids.
    let kept = common::evolved(
        EvolutionRequest::from(&problem(1.3, 1.0, 0.9, 200))
            .params(EvolutionParams::default())
            .keep(DensitySelection::All),
    );
    assert!(kept.stationary_from.is_some() && kept.densities.len() == 201);
    for (k, den) in kept.densities.iter().enumerate() {
        assert_eq!(den.grid.n(), kept.grid_points[k], "d = {k}");
        assert!(
            (den.variance() - kept.variance_predicted[k]).abs() <= 1e-12 * kept.variance_predicted[k],
            "d = {k}"
        );
    }
    // And a horizon of 1e5 stays bounded (it is filled).
    let long = common::evolved(
        EvolutionRequest::from(&problem(1.5, 1.0, 0.9, 100_000))
            .params(EvolutionParams::default())
            .keep(DensitySelection::None),
    );
    assert_eq!(long.p_event.len(), 100_000);
    assert!(long.stationary_from.is_some() && long.variance_bound_log10.iter().all(|v| v.is_finite()));
}
