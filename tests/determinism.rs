//! Same job, same bits, whatever the threads.

use etde::engine::scalar::solve;
use etde::engine::scalar::Estimate;
use etde::engine::scalar::EvolutionRequest;
use etde::engine::scalar::{EvolutionParams, EvolutionProblem};
use etde::par::Par;
use etde::progress::Progress;

#[test]
fn sequential_and_parallel_runs_give_identical_bits() {
    let pb =
        EvolutionProblem { a: -1.7, noise_var: 0.9, thresholds: vec![0.4, 1.1, 2.0, 2.0], delivery: 0.65 };
    let p = EvolutionParams::default();
    let (a, ea) =
        solve(&EvolutionRequest::from(&pb).params(p).estimate(Estimate::Refined), Par::Seq, &Progress::off())
            .map(|e| (e.result, e.estimate.expect("estimate")))
            .unwrap();
    let pool = rayon::ThreadPoolBuilder::new().num_threads(2).build().unwrap();
    let (b, eb) = pool
        .install(|| {
            solve(
                &EvolutionRequest::from(&pb).params(p).estimate(Estimate::Refined),
                Par::Rayon,
                &Progress::off(),
            )
            .map(|e| (e.result, e.estimate.expect("estimate")))
        })
        .unwrap();
    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    assert_eq!(bits(&a.p_event), bits(&b.p_event));
    assert_eq!(bits(&a.variance_predicted), bits(&b.variance_predicted));
    assert_eq!(bits(&ea.p_event), bits(&eb.p_event));
    for (x, y) in a.densities.iter().zip(&b.densities) {
        assert_eq!(bits(&x.values), bits(&y.values));
    }
}
