//! Accuracy of `etde evolve` against independent references.
#![allow(clippy::needless_range_loop)]

mod common;

use etde::config;
use etde::engine::scalar::solve;
use etde::engine::scalar::Estimate;
use etde::engine::scalar::EvolutionRequest;
use etde::engine::scalar::{EvolutionParams, EvolutionProblem};
use etde::par::Par;
use etde::progress::Progress;
use etde_kernels::normal;

const TOL: f64 = etde::tolerances::TARGET_ACCURACY;

#[test]
fn majorization_example_matches_public_reference_to_1e_10() {
    // Reference: data/reference/public.toml [majorization_example], an
    // independent Nyström / Gaussian-mixture implementation.
    let r = common::reference();
    let p_ref = common::floats(&r, "majorization_example", "p_event");
    let v_ref = common::floats(&r, "majorization_example", "variance_predicted");
    let out = etde::commands::evolve_from_text(config::MAJORIZATION_EXAMPLE).unwrap();
    assert_eq!(out.loops[0].result.p_event.len(), 6);
    for (d, want) in p_ref.iter().enumerate() {
        let got = out.loops[0].result.p_event[d];
        assert!((got - want).abs() <= TOL, "p_event d={}: {got} vs {want}", d + 1);
        // The engine's own estimate is honest: it covers the actual error
        // (the reference itself is good to ~1e-15).
        assert!(
            (got - want).abs() <= out.loops[0].estimate.p_event[d] + 2e-15,
            "estimate too small at d={}",
            d + 1
        );
        assert!(out.loops[0].estimate.p_event[d] <= TOL);
    }
    for (d, want) in v_ref.iter().enumerate() {
        let got = out.loops[0].result.variance_predicted[d];
        assert!(((got - want) / want).abs() <= TOL, "variance d={d}: {got} vs {want}");
        assert!(out.loops[0].estimate.variance_relative[d] <= TOL);
    }
}

#[test]
fn first_step_matches_closed_form_for_many_plants() {
    // d = 1 has a closed form: p_1 = erfc(Δ/√(2Σw)) and
    // Var φ_1 = A² (c_out Σw + (c_in − c_out) ∫_{|x|≤Δ} x² N(0,Σw)) + Σw.
    for &(a, var, delta, s) in &[
        (2.0, 1.0, 1.0, 0.4),
        (-1.7, 0.3, 0.2, 0.9),
        (0.4, 2.5, 3.0, 1.0),
        (1.0, 1.0, 0.01, 0.5),
        (-0.9, 1.0, 7.0, 0.25),
        (3.0, 0.5, 1.5, 0.05),
    ] {
        let pb = EvolutionProblem { a, noise_var: var, thresholds: vec![delta], delivery: s };
        let res = common::evolved(EvolutionRequest::from(&pb).params(EvolutionParams::default()));
        let p = normal::two_sided_tail(delta, var);
        let c_in = 1.0 / (1.0 - p * s);
        let c_out = (1.0 - s) * c_in;
        let v1 = a * a * (c_out * var + (c_in - c_out) * normal::central_second_moment(delta, var)) + var;
        assert!((res.p_event[0] - p).abs() < 1e-13, "A={a} Δ={delta}: {} vs {p}", res.p_event[0]);
        assert!(((res.variance_predicted[1] - v1) / v1).abs() < 1e-13, "A={a} Δ={delta}");
    }
}

fn check_against_nystrom(a: f64, var: f64, deltas: &[f64], s: f64) {
    let pb = EvolutionProblem { a, noise_var: var, thresholds: deltas.to_vec(), delivery: s };
    let (res, est) = solve(
        &EvolutionRequest::from(&pb).params(EvolutionParams::default()).estimate(Estimate::Refined),
        Par::Seq,
        &Progress::off(),
    )
    .map(|e| (e.result, e.estimate.expect("estimate")))
    .unwrap();
    let (p_ref, v_ref) = common::nystrom(a, var, deltas, s, 16.0);
    for d in 0..deltas.len() {
        let err = (res.p_event[d] - p_ref[d]).abs();
        assert!(err <= TOL, "A={a} d={}: p {} vs oracle {} (err {err:e})", d + 1, res.p_event[d], p_ref[d]);
        assert!(est.p_event[d] <= TOL, "estimate {:e}", est.p_event[d]);
    }
    for d in 0..=deltas.len() {
        let rel = ((res.variance_predicted[d] - v_ref[d]) / v_ref[d]).abs();
        assert!(
            rel <= TOL,
            "A={a} d={d}: var {} vs oracle {} (rel {rel:e})",
            res.variance_predicted[d],
            v_ref[d]
        );
        // Lemma 3 / 4: the Gaussian bound majorizes.
        assert!(res.variance_predicted[d] <= res.variance_bound[d] * (1.0 + 1e-14));
    }
}

#[test]
fn negative_plant_matches_nystrom_oracle() {
    check_against_nystrom(-1.6, 1.0, &[0.8, 1.3, 2.0, 2.0], 0.55);
}

#[test]
fn stable_plant_and_varying_thresholds_match_nystrom_oracle() {
    check_against_nystrom(0.6, 0.7, &[0.3, 0.9, 1.4, 0.5, 2.0, 1.1], 0.8);
}

#[test]
fn thresholds_far_inside_and_far_outside_the_bulk_match_nystrom_oracle() {
    // Δ far inside (0.02σ) then far outside (6σ of the bound), then inside again.
    check_against_nystrom(1.3, 1.0, &[0.02, 12.0, 0.05, 25.0], 0.7);
    // Certain delivery with tiny thresholds.
    check_against_nystrom(-2.2, 0.5, &[0.05, 0.05, 0.05], 1.0);
}

#[test]
fn marginal_and_singular_plants() {
    // |A| = 1 (the domain must grow by padding) and A = 0 (φ_d = N(0, Σw)).
    check_against_nystrom(1.0, 1.0, &[0.5, 1.0, 1.5, 2.0, 2.5, 3.0], 0.3);
    let pb = EvolutionProblem { a: 0.0, noise_var: 2.0, thresholds: vec![1.0, 0.5, 2.0], delivery: 0.6 };
    let res = common::evolved(EvolutionRequest::from(&pb).params(EvolutionParams::default()));
    for d in 1..=3 {
        assert!((res.variance_predicted[d] - 2.0).abs() < 1e-14);
        let p = normal::two_sided_tail(pb.thresholds[d - 1], 2.0);
        assert!((res.p_event[d - 1] - p).abs() < 1e-13);
    }
}

#[test]
fn nystrom_oracle_itself_reproduces_public_reference() {
    // The oracle is trusted only because it matches the independent table.
    let r = common::reference();
    let p_ref = common::floats(&r, "majorization_example", "p_event");
    let v_ref = common::floats(&r, "majorization_example", "variance_predicted");
    let (p, v) = common::nystrom(2.0, 1.0, &[1.0, 1.0, 1.0], 0.4, 16.0);
    for d in 0..3 {
        assert!((p[d] - p_ref[d]).abs() < 1e-12, "d={} {:e}", d + 1, p[d] - p_ref[d]);
        assert!(((v[d] - v_ref[d]) / v_ref[d]).abs() < 1e-12);
    }
}

#[test]
fn first_density_pointwise_matches_closed_form() {
    // φ_1(y) = c_out N(y; A²σ² + σ²) + (c_in − c_out) ∫_{−Δ}^{Δ} N(x; σ²) N(y − Ax; σ²) dx,
    // and the integral is N(y; A²σ² + σ²)·P(|X| ≤ Δ) for X ~ N(μ(y), τ²),
    // τ² = σ⁴/(σ² + A²σ²), μ = Aσ² y/(σ² + A²σ²): a closed form on every grid point.
    for &(a, v, delta, s) in &[(2.0, 1.0, 1.0, 0.4), (-0.7, 0.5, 0.3, 1.0), (1.4, 2.0, 2.5, 0.2)] {
        let pb = EvolutionProblem { a, noise_var: v, thresholds: vec![delta], delivery: s };
        let res = common::evolved(EvolutionRequest::from(&pb).params(EvolutionParams::default()));
        let p = normal::two_sided_tail(delta, v);
        let c_in = 1.0 / (1.0 - p * s);
        let c_out = (1.0 - s) * c_in;
        let tot = a * a * v + v;
        let tau2 = v * v / tot;
        let den = &res.densities[1];
        let peak = den.values.iter().copied().fold(0.0, f64::max);
        for (k, &y) in den.grid.points().iter().enumerate() {
            let mu = a * v * y / tot;
            let tau = tau2.sqrt();
            let inner = 0.5
                * (libm::erf((delta - mu) / (tau * std::f64::consts::SQRT_2))
                    - libm::erf((-delta - mu) / (tau * std::f64::consts::SQRT_2)));
            let exact = normal::pdf(y, tot) * (c_out + (c_in - c_out) * inner);
            assert!(
                (den.values[k] - exact).abs() < 1e-13 * peak,
                "A={a} y={y}: {} vs {exact}",
                den.values[k]
            );
        }
    }
}

#[test]
fn uncut_step_matches_direct_quadratic_convolution() {
    // With Δ far outside, the step is a plain push-forward and Gaussian
    // convolution; compare the FFT step with the direct O(N²) sum
    // Σ_k h φ_0(x_k) N(y − A x_k) (spectrally accurate for smooth φ_0).
    let pb = EvolutionProblem { a: -1.3, noise_var: 0.8, thresholds: vec![1e3], delivery: 0.5 };
    let res = common::evolved(EvolutionRequest::from(&pb).params(EvolutionParams::default()));
    let (d0, d1) = (&res.densities[0], &res.densities[1]);
    let direct =
        etde_kernels::oracle::direct_gaussian_convolution(d0.grid, &d0.values, -1.3, 0.8, &d1.grid.points());
    for (k, (got, want)) in d1.values.iter().zip(&direct).enumerate() {
        assert!((got - want).abs() < 1e-15, "k = {k}: {got} vs {want}");
    }
}
