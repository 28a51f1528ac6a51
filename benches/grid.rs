#![allow(missing_docs)]
//! The order-n grid engine: one step (cut by ball quadrature, push, full-
//! covariance noise in Fourier space, two inverse transforms) at 512² and
//! 128³ beside a real-FFT forward + inverse pair of the same size in the
//! same run (target: step ≤ 3× pair), and the order-2 example (D = 6 with
//! its refined-run estimate) in process beside the whole `etde evolve`
//! process on the same job (target < 2 s on 2 cores).
//! Run: `cargo bench --bench grid`; numbers in `benches/README.md`.

use criterion::{criterion_group, criterion_main, BatchSize, Criterion};
use etde::engine::vector::VectorRequest;
use etde::engine::vector::{evolve_grid, rule_for, GridDensity, GridParams, VectorPlant};
use etde::engine::Schedule;
use etde::par::Par;
use etde::progress::Progress;
use etde_kernels::{Complex64, FftnPlanner};
use nalgebra::DMatrix;
use std::time::Duration;

const DATA: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/data");

/// A rotation-invariant plant whose fitted lattice is `k` cells per axis:
/// `cover` found by bisection (the shape is a smooth number ≥ the need).
fn state_of_size(n: usize, k: usize) -> (VectorPlant, GridDensity) {
    let mut a = DMatrix::identity(n, n) * 1.02;
    a[(0, 1)] = 0.3;
    a[(1, 0)] = -0.3;
    let p = VectorPlant::new(a, DMatrix::identity(n, n), None, "system").unwrap();
    let (mut lo, mut hi) = (1.0f64, 400.0f64);
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        let params = GridParams { cover: mid, ..GridParams::for_order(n) };
        let big = GridDensity::new(&p, &params, 1).map_or(true, |g| g.frame().shape().iter().any(|&s| s > k));
        if big {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    let g = GridDensity::new(&p, &GridParams { cover: lo, ..GridParams::for_order(n) }, 1).unwrap();
    assert!(g.frame().shape().iter().all(|&s| s == k), "shape {:?}, wanted {k}", g.frame().shape());
    (p, g)
}

fn grid(c: &mut Criterion) {
    let mut g = c.benchmark_group("grid");
    g.sample_size(20).warm_up_time(Duration::from_secs(1)).measurement_time(Duration::from_secs(5));
    for (n, k) in [(2usize, 512usize), (3, 128)] {
        let (p, state) = state_of_size(n, k);
        let shape = state.frame().shape().to_vec();
        let plan = FftnPlanner::new().plan(&shape).unwrap();
        let mut real = vec![0.5; plan.real_len()];
        let mut spec = vec![Complex64::new(0.0, 0.0); plan.spectrum_len()];
        let mut scratch = vec![Complex64::new(0.0, 0.0); plan.scratch_len()];
        g.bench_function(format!("fft_pair_{n}d_{k}"), |b| {
            b.iter(|| {
                plan.forward_with_scratch(&mut real, &mut spec, &mut scratch).unwrap();
                plan.inverse_with_scratch(&mut spec, &mut real, &mut scratch).unwrap();
            })
        });
        let rule = rule_for(&p, 1.5, &GridParams::for_order(n).nodes, 1.0).unwrap();
        g.bench_function(format!("grid_step_{n}d_{k}"), |b| {
            b.iter_batched(|| state.clone(), |mut s| s.step(1.5, 0.6, &rule).unwrap(), BatchSize::LargeInput)
        });
    }
    // The order-2 example (data/order2_example.toml) on the grid engine.
    let p2 = VectorPlant::new(
        DMatrix::from_row_slice(2, 2, &[1.1, 0.6, -0.3, 0.9]),
        DMatrix::from_row_slice(2, 2, &[1.0, 0.4, 0.4, 0.6]),
        Some(DMatrix::from_row_slice(2, 2, &[1.0, 0.2, 0.2, 1.5])),
        "system",
    )
    .unwrap();
    let th = [1.2, 1.0, 1.4, 1.1, 1.6, 1.3];
    g.sample_size(10);
    g.bench_function("grid_order2_D6_with_estimate", |b| {
        b.iter(|| {
            evolve_grid(
                &VectorRequest::new(&p2, Schedule::Thresholds(<[f64]>::to_vec(&th)), 0.5),
                &GridParams::for_order(2),
                Par::Rayon,
                &Progress::off(),
            )
            .unwrap()
        })
    });
    let dir = tempfile::tempdir().unwrap();
    let job = std::fs::read_to_string(format!("{DATA}/order2_example.toml")).unwrap()
        + "\n[numerics]\nmethod = \"grid\"\n";
    for (name, extra) in [("g.toml", ""), ("gn.toml", "\n[output]\ndensities = \"none\"\n")] {
        std::fs::write(dir.path().join(name), format!("{job}{extra}")).unwrap();
        let d = dir.path().to_path_buf();
        let label = if extra.is_empty() {
            "cli_evolve_order2_example_grid"
        } else {
            "cli_evolve_order2_example_grid_no_densities"
        };
        g.bench_function(label, |b| {
            b.iter(|| {
                let st = std::process::Command::new(env!("CARGO_BIN_EXE_etde"))
                    .args(["-q", "evolve", name, "-o", "o.h5"])
                    .current_dir(&d)
                    .status()
                    .unwrap();
                assert!(st.success());
            })
        });
    }
    g.finish();
}

criterion_group!(benches, grid);
criterion_main!(benches);
