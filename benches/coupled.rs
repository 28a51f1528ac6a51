#![allow(missing_docs)]
//! The coupled network model: `etde thresholds` under it on a network of
//! 12 loops with 20 attempts (in the library, and the whole CLI process on
//! the same job), the closure's chain alone against the number of loops,
//! and the fixed point of 1000 identical loops.
//! Run: `cargo bench --bench coupled`.

use criterion::{criterion_group, criterion_main, Criterion};
use etde::engine::Schedule;
use etde::model::coupled::{self, CoupledSettings};
use etde::model::joint::LoopType;
use etde::model::network::{Csma, NetworkModel};
use etde::progress::Progress;
use std::time::Duration;

/// M = 12 identical loops (A = 1.2, Σw = 1), R = 20 attempts, pα = 0.2,
/// constant p_γ = 0.5, D = 12.
const M12: &str = "[system]\nA = 1.2\nnoise_cov = 1.0\n[network]\nnodes = 12\npersistence = 0.2\nattempts = 20\n\
                   model = \"coupled\"\n[policy]\nkind = \"constant\"\np_event = 0.5\n[thresholds]\ndelays = 12\n";

fn thresholds(c: &mut Criterion) {
    let mut g = c.benchmark_group("coupled");
    g.sample_size(10).measurement_time(Duration::from_secs(10));
    g.bench_function("thresholds M = 12, R = 20, D = 12 (library)", |b| {
        b.iter(|| etde::commands::thresholds_from_text(M12).unwrap())
    });
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("m12.toml"), M12).unwrap();
    g.bench_function("thresholds M = 12, R = 20, D = 12 (whole process)", |b| {
        b.iter(|| {
            let st = std::process::Command::new(env!("CARGO_BIN_EXE_etde"))
                .args(["-q", "thresholds", "m12.toml", "-o", "t.h5"])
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

/// The coupled fixed point of `m` identical loops (A = 0.95: with five
/// events a period among 1000 loops a loop waits long for its own, which
/// only a stable plant survives; constant p_γ = 0.005 over 30 delays,
/// R = 40 attempts, pα = 0.05).
fn fixed_point(c: &mut Criterion) {
    let mut g = c.benchmark_group("coupled fixed point by M");
    g.sample_size(10).measurement_time(Duration::from_secs(10));
    for m in [4usize, 12, 48, 200, 1000] {
        let lt = LoopType {
            a: 0.95,
            noise_var: 1.0,
            schedule: Schedule::Targets(vec![0.005; 30]),
            count: m,
            auto: false,
        };
        let csma = Csma { persistence: vec![0.05; 40], model: NetworkModel::Coupled };
        g.bench_function(format!("M = {m}"), |b| {
            b.iter(|| {
                coupled::solve(
                    std::slice::from_ref(&lt),
                    &csma,
                    &Default::default(),
                    &CoupledSettings::default(),
                    etde::par::Par::default(),
                    &Progress::off(),
                )
                .unwrap()
            })
        });
    }
    g.finish();
}

/// The same network of 1000 loops as a job, the whole CLI process.
const M1000: &str = "[system]\nA = 0.95\nnoise_cov = 1.0\n[network]\nnodes = 1000\npersistence = 0.05\n\
                     attempts = 40\nmodel = \"coupled\"\n[policy]\nkind = \"constant\"\np_event = 0.005\n\
                     [thresholds]\ndelays = 30\n";

fn m1000_process(c: &mut Criterion) {
    let mut g = c.benchmark_group("coupled");
    g.sample_size(10).measurement_time(Duration::from_secs(20));
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("m1000.toml"), M1000).unwrap();
    g.bench_function("thresholds M = 1000, R = 40, D = 30 (whole process)", |b| {
        b.iter(|| {
            let st = std::process::Command::new(env!("CARGO_BIN_EXE_etde"))
                .args(["-q", "thresholds", "m1000.toml", "-o", "t.h5"])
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

criterion_group!(benches, thresholds, fixed_point, m1000_process);
criterion_main!(benches);
