#![allow(missing_docs)]
//! Order-n benchmarks: particle-steps per second on one core at n = 4, the
//! quadrature engine on the order-2 example (D = 6, with its refined-rule
//! error estimate) in process beside the whole `etde evolve` process on the
//! same job, and a 3-D run.
//! Run: `cargo bench --bench vector`; numbers in `benches/README.md`.

use criterion::{criterion_group, criterion_main, Criterion};
use etde::engine::vector::VectorRequest;
use etde::engine::vector::{
    evolve_particles, evolve_quadrature, ParticleParams, QuadratureParams, VectorPlant,
};
use etde::engine::Schedule;
use etde::par::Par;
use etde::progress::Progress;
use nalgebra::DMatrix;
use std::time::Duration;

const DATA: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/data");

fn vector(c: &mut Criterion) {
    let mut g = c.benchmark_group("vector");
    g.sample_size(10).warm_up_time(Duration::from_secs(1)).measurement_time(Duration::from_secs(5));
    // n = 4 particles, one thread: 2 replications × 100,000 particles × 5
    // delays = 1e6 particle-steps per iteration.
    let a4 = DMatrix::from_row_slice(
        4,
        4,
        &[0.9, 0.3, 0.0, 0.0, 0.0, 0.8, 0.2, 0.0, 0.0, 0.0, 1.1, 0.1, 0.1, 0.0, 0.0, 0.7],
    );
    let p4 = VectorPlant::new(a4, DMatrix::identity(4, 4), None, "system").unwrap();
    let pp = ParticleParams { particles: 100_000, replications: 2, seed: 1 };
    g.bench_function("particles_n4_1e6_particle_steps_1thread", |b| {
        b.iter(|| {
            evolve_particles(
                &VectorRequest::new(
                    &p4,
                    Schedule::Thresholds(<[f64]>::to_vec(&[2.0, 2.2, 2.4, 2.3, 2.5])),
                    0.6,
                ),
                &pp,
                Par::Seq,
            )
            .unwrap()
        })
    });
    let dir = tempfile::tempdir().unwrap();
    let cli = |name: &str, job: &str| {
        std::fs::write(dir.path().join(name), job).unwrap();
        let dir = dir.path().to_path_buf();
        let name = name.to_string();
        move || {
            let st = std::process::Command::new(env!("CARGO_BIN_EXE_etde"))
                .args(["-q", "evolve", &name, "-o", "o.h5"])
                .current_dir(&dir)
                .status()
                .unwrap();
            assert!(st.success());
        }
    };
    // The same particle work as a whole CLI process (its default threads).
    let run = cli(
        "p4.toml",
        "[system]\nA = [[0.9, 0.3, 0.0, 0.0], [0.0, 0.8, 0.2, 0.0], [0.0, 0.0, 1.1, 0.1], [0.1, 0.0, 0.0, 0.7]]\n\
         noise_cov = [[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0]]\n\
         [network]\ndelivery = 0.6\n[thresholds]\nvalues = [2.0, 2.2, 2.4, 2.3, 2.5]\n\
         [numerics]\nmethod = \"particles\"\nparticles = 100000\nreplications = 2\nseed = 1\n",
    );
    g.bench_function("cli_evolve_particles_n4_same_work", |b| b.iter(&run));
    // The order-2 example (data/order2_example.toml), D = 6.
    let p2 = VectorPlant::new(
        DMatrix::from_row_slice(2, 2, &[1.1, 0.6, -0.3, 0.9]),
        DMatrix::from_row_slice(2, 2, &[1.0, 0.4, 0.4, 0.6]),
        Some(DMatrix::from_row_slice(2, 2, &[1.0, 0.2, 0.2, 1.5])),
        "system",
    )
    .unwrap();
    let th = [1.2, 1.0, 1.4, 1.1, 1.6, 1.3];
    g.bench_function("quadrature_order2_D6_with_estimate", |b| {
        b.iter(|| {
            evolve_quadrature(
                &VectorRequest::new(&p2, Schedule::Thresholds(<[f64]>::to_vec(&th)), 0.5),
                &QuadratureParams::default(),
                Par::Rayon,
                &Progress::off(),
            )
            .unwrap()
        })
    });
    let job = format!("{DATA}/order2_example.toml");
    g.bench_function("cli_evolve_order2_example", |b| {
        b.iter(|| {
            let st = std::process::Command::new(env!("CARGO_BIN_EXE_etde"))
                .args(["-q", "evolve", &job, "-o", "o.h5"])
                .current_dir(dir.path())
                .status()
                .unwrap();
            assert!(st.success());
        })
    });
    // A 3-D plant, D = 3.
    let p3 = VectorPlant::new(
        DMatrix::from_row_slice(3, 3, &[0.9, 0.2, 0.0, 0.0, 1.05, 0.3, 0.1, 0.0, 0.8]),
        DMatrix::from_row_slice(3, 3, &[1.0, 0.0, 0.0, 0.0, 0.8, 0.1, 0.0, 0.1, 0.9]),
        None,
        "system",
    )
    .unwrap();
    g.bench_function("quadrature_3d_D3_with_estimate", |b| {
        b.iter(|| {
            evolve_quadrature(
                &VectorRequest::new(&p3, Schedule::Thresholds(<[f64]>::to_vec(&[1.5, 1.7, 1.6])), 0.6),
                &QuadratureParams::default(),
                Par::Rayon,
                &Progress::off(),
            )
            .unwrap()
        })
    });
    // The same two quadrature runs as whole CLI processes, no densities kept.
    let run = cli(
        "o2none.toml",
        &format!("{}\n[output]\ndensities = \"none\"\n", std::fs::read_to_string(&job).unwrap()),
    );
    g.bench_function("cli_evolve_order2_example_no_densities", |b| b.iter(&run));
    let run = cli(
        "q3.toml",
        "[system]\nA = [[0.9, 0.2, 0.0], [0.0, 1.05, 0.3], [0.1, 0.0, 0.8]]\n\
         noise_cov = [[1.0, 0.0, 0.0], [0.0, 0.8, 0.1], [0.0, 0.1, 0.9]]\n\
         [network]\ndelivery = 0.6\n[thresholds]\nvalues = [1.5, 1.7, 1.6]\n[output]\ndensities = \"none\"\n",
    );
    g.bench_function("cli_evolve_3d_D3_no_densities", |b| b.iter(&run));
    g.finish();
}

criterion_group!(benches, vector);
criterion_main!(benches);
