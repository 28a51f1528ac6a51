//! Convergence under refinement: the error falls as the discretisation is
//! refined, at the observed rates stated in each test.
#![allow(clippy::needless_range_loop)]

mod common;

use etde::engine::scalar::EvolutionRequest;
use etde::engine::scalar::{EvolutionParams, EvolutionProblem};

fn example() -> (EvolutionProblem, Vec<f64>, Vec<f64>) {
    let r = common::reference();
    let p = common::floats(&r, "majorization_example", "p_event");
    let v = common::floats(&r, "majorization_example", "variance_predicted");
    (EvolutionProblem { a: 2.0, noise_var: 1.0, thresholds: vec![1.0; 3], delivery: 0.4 }, p, v)
}

fn error(params: &EvolutionParams) -> f64 {
    let (pb, p_ref, v_ref) = example();
    let res = common::evolved(EvolutionRequest::from(&pb).params(*params));
    let mut e: f64 = 0.0;
    for d in 0..3 {
        e = e.max((res.p_event[d] - p_ref[d]).abs());
        e = e.max(((res.variance_predicted[d] - v_ref[d]) / v_ref[d]).abs());
    }
    e
}

#[test]
fn error_falls_exponentially_with_gauss_legendre_nodes_per_panel() {
    // Long panels (12π of phase each), n nodes per panel. Observed
    // (printout of this test): 1.6e-6 at n = 4, 1.7e-13 at n = 8, 3e-16 at
    // n = 12 — about seven digits per four nodes: exponential (spectral)
    // convergence, no finite algebraic order, down to rounding.
    let mut errs = Vec::new();
    for n in [4, 8, 12, 16, 20, 24, 28] {
        let params = EvolutionParams {
            panel_nodes: n,
            panel_phase: 12.0 * std::f64::consts::PI,
            ..Default::default()
        };
        errs.push((n, error(&params)));
    }
    println!("panel nodes -> max error: {errs:?}");
    for w in errs.windows(2) {
        let ((_, e0), (_, e1)) = (w[0], w[1]);
        if e0 > 1e-13 {
            assert!(e1 < e0 / 10.0, "no tenfold gain from {:?} to {:?}", w[0], w[1]);
        }
    }
    assert!(errs[0].1 > 1e-6, "the coarsest rule should be visibly wrong: {:e}", errs[0].1);
    assert!(errs.last().unwrap().1 < 1e-14);
}

#[test]
fn error_falls_with_the_spectral_cut() {
    // This is the grid refinement: modes with exp(−Σw ν²/2) < eps are
    // dropped and the grid spacing is π/ν_cut, ν_cut = √(2 ln(1/eps)/Σw), so a
    // smaller eps is a finer grid (eps = 1e-3: h ≈ 0.85σ; 1e-12: h ≈ 0.43σ,
    // before oversampling). Observed: 6.8e-6, 3.8e-7, 1.2e-9, 3.0e-12,
    // 8.3e-14, 8.9e-16 for eps = 1e-3, 1e-4, 1e-6, 1e-8, 1e-10, 1e-12: the error
    // is below eps/100, i.e. it falls like exp(−c/h²) in the spacing h
    // (super-algebraic), where a plain grid sum over the cut is first order.
    let mut errs = Vec::new();
    for eps in [1e-3, 1e-4, 1e-6, 1e-8, 1e-10, 1e-12] {
        let params = EvolutionParams { band_eps: eps, ..Default::default() };
        errs.push((eps, error(&params)));
    }
    println!("band eps -> max error: {errs:?}");
    for w in errs.windows(2) {
        let ((_, e0), (_, e1)) = (w[0], w[1]);
        if e0 > 1e-13 {
            assert!(e1 < e0 / 10.0, "no tenfold gain from {:?} to {:?}", w[0], w[1]);
        }
    }
    for (eps, e) in &errs {
        assert!(*e < 0.01 * eps + 1e-14, "error {e:e} far above the cut {eps:e}");
    }
}

#[test]
fn error_falls_with_the_domain_width() {
    // Grid half-width c·√P̂_d: the aliased mass is ≤ erfc(c/√2). Observed:
    // 1.8e-6, 1.0e-8, 7.5e-12, 1.1e-14 for c = 3, 4, 5, 6, i.e. like that
    // Gaussian tail (erfc(3/√2) = 2.7e-3, erfc(6/√2) = 2.0e-9).
    let mut errs = Vec::new();
    for c in [3.0, 4.0, 5.0, 6.0, 7.0, 8.0] {
        let params = EvolutionParams { domain_sigmas: c, ..Default::default() };
        errs.push((c, error(&params)));
    }
    println!("domain sigmas -> max error: {errs:?}");
    for (c, e) in &errs {
        let tail = libm::erfc(c / std::f64::consts::SQRT_2);
        assert!(*e < 10.0 * tail + 1e-14, "c = {c}: error {e:e} above 10 × tail {tail:e}");
    }
    assert!(errs[0].1 > errs.last().unwrap().1 * 1e3);
}
