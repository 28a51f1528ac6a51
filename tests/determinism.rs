//! Same job, same bits, whatever the threads.

use etde::engine::scalar::{evolve_with_estimate, EvolutionParams, EvolutionProblem};
use etde::par::Par;

#[test]
fn sequential_and_parallel_runs_give_identical_bits() {
    let pb =
        EvolutionProblem { a: -1.7, noise_var: 0.9, thresholds: vec![0.4, 1.1, 2.0, 2.0], delivery: 0.65 };
    let p = EvolutionParams::default();
    let (a, ea) = evolve_with_estimate(&pb, &p, Par::Seq).unwrap();
    let pool = rayon::ThreadPoolBuilder::new().num_threads(2).build().unwrap();
    let (b, eb) = pool.install(|| evolve_with_estimate(&pb, &p, Par::Rayon)).unwrap();
    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    assert_eq!(bits(&a.p_event), bits(&b.p_event));
    assert_eq!(bits(&a.variance_predicted), bits(&b.variance_predicted));
    assert_eq!(bits(&ea.p_event), bits(&eb.p_event));
    for (x, y) in a.densities.iter().zip(&b.densities) {
        assert_eq!(bits(&x.values), bits(&y.values));
    }
}
