#![allow(missing_docs)]
//! Remote-estimation benchmarks: one `kind = "rate"` root-find (A = 1,
//! ideal channel, α = 0.1) in the library, and the whole `etde rate`
//! process on its default job (99 rates 0.01..0.99 with three Lagrangian
//! points: the table's speed target is under 2 s).
//! Run: `cargo bench --bench rate`.

use criterion::{criterion_group, criterion_main, Criterion};
use etde::engine::scalar::EvolutionParams;
use etde::model::rate::{solve_rate, RatePlant};
use etde::par::Par;
use etde::progress::Progress;
use std::time::Duration;

fn rate(c: &mut Criterion) {
    let mut g = c.benchmark_group("rate");
    g.sample_size(10).measurement_time(Duration::from_secs(20));
    let plant = RatePlant { a: 1.0, noise_var: 1.0, delivery: 1.0, delays: None };
    let params = EvolutionParams::default();
    g.bench_function("root-find alpha = 0.1 (A = 1, s = 1)", |b| {
        b.iter(|| solve_rate(&plant, 0.1, None, &params, "policy.rate", Par::Seq, &Progress::off()).unwrap())
    });
    let dir = tempfile::tempdir().unwrap();
    g.bench_function("etde rate, default job (99 rates, 3 lambdas), whole process", |b| {
        b.iter(|| {
            let st = std::process::Command::new(env!("CARGO_BIN_EXE_etde"))
                .args(["-q", "rate", "-o", "t.h5"])
                .current_dir(dir.path())
                .stdout(std::process::Stdio::null())
                .stderr(std::process::Stdio::null())
                .status()
                .unwrap();
            assert!(st.success());
        })
    });
    g.finish();
}

criterion_group!(benches, rate);
criterion_main!(benches);
