//! Property tests of the evolution step: mass conservation, probabilities
//! in range, symmetry, non-negativity (monotone CDF), and the majorizing
//! bound on the variance.
#![allow(clippy::needless_range_loop)]

use etde::engine::scalar::solve;
use etde::engine::scalar::EvolutionRequest;
use etde::engine::scalar::{EvolutionParams, EvolutionProblem};
use etde::par::Par;
use etde::progress::Progress;
use proptest::prelude::*;

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

    #[test]
    fn step_invariants(
        a in -2.5f64..2.5,
        var in 0.2f64..3.0,
        d1 in 0.05f64..4.0,
        d2 in 0.05f64..6.0,
        s in 0.01f64..1.0,
    ) {
        let pb = EvolutionProblem { a, noise_var: var, thresholds: vec![d1, d2, d2], delivery: s };
        let res = solve(&EvolutionRequest::from(&pb).params(EvolutionParams::default()), Par::Seq, &Progress::off()).map(|e| e.result).unwrap();
        for p in &res.p_event {
            prop_assert!((0.0..=1.0).contains(p));
        }
        for (d, den) in res.densities.iter().enumerate() {
            let h = den.grid.h();
            let n = den.grid.n();
            // Mass conservation: the grid sum is 1 up to the aliased tail.
            let mass: f64 = etde_kernels::sum::kahan_sum(&den.values) * h;
            prop_assert!((mass - 1.0).abs() < 1e-12, "d={} mass={}", d, mass);
            // Symmetry φ(x) = φ(−x): x_k and x_{n−k} are mirror points.
            let peak = den.values.iter().copied().fold(0.0, f64::max);
            for k in 1..n {
                prop_assert!((den.values[k] - den.values[n - k]).abs() < 1e-13 * peak.max(1.0));
            }
            // A density: non-negative up to rounding, so its CDF is monotone.
            let mut cdf = 0.0f64;
            let mut last = 0.0f64;
            for v in &den.values {
                prop_assert!(*v > -1e-14 * peak.max(1.0), "negative density {}", v);
                cdf += v * h;
                prop_assert!(cdf >= last - 1e-14);
                last = cdf;
            }
            // Lemma 3: Var φ_d ≤ P̂_d.
            prop_assert!(res.variance_predicted[d] <= res.variance_bound[d] * (1.0 + 1e-13));
        }
    }
}
