#![allow(missing_docs)]
//! `etde design`: the 2-variable design of the paper's network (M = 5;
//! p_γ and pα; target < 2 s) and a 6-variable design of a heterogeneous
//! 3-loop network (per-loop additive policies (p, η); target < 30 s), in
//! process beside the whole `etde design` process on the same job.
//! Run: `cargo bench --bench design`; numbers in `benches/README.md`.

use criterion::{criterion_group, criterion_main, Criterion};
use etde::design::{optimize, DesignProblem};
use etde::par::Par;
use etde::progress::Progress;
use std::time::Duration;

const DATA: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/data");

const SIX: &str = "[[systems]]\nA = 1.2\nnoise_cov = 1.0\npolicy = { kind = \"additive\", p_event = 0.6, eta = 0.1 }\n\
    [[systems]]\nA = 1.5\nnoise_cov = 1.0\npolicy = { kind = \"additive\", p_event = 0.6, eta = 0.1 }\n\
    [[systems]]\nA = 1.8\nnoise_cov = 0.5\npolicy = { kind = \"additive\", p_event = 0.6, eta = 0.1 }\n\
    [network]\nnodes = 3\npersistence = 0.4\nattempts = 10\n\
    [design]\nvariables = { \"systems.1.policy.p_event\" = [0.3, 0.95], \"systems.1.policy.eta\" = [0.0, 0.5], \
    \"systems.2.policy.p_event\" = [0.3, 0.95], \"systems.2.policy.eta\" = [0.0, 0.5], \
    \"systems.3.policy.p_event\" = [0.3, 0.95], \"systems.3.policy.eta\" = [0.0, 0.5] }\n";

fn design(c: &mut Criterion) {
    let mut g = c.benchmark_group("design");
    g.sample_size(10).warm_up_time(Duration::from_secs(1)).measurement_time(Duration::from_secs(10));
    let two = std::fs::read_to_string(format!("{DATA}/design_example.toml")).unwrap();
    let dir = tempfile::tempdir().unwrap();
    for (name, text) in [("two", two.as_str()), ("six", SIX)] {
        let pb = DesignProblem::new(&text.parse().unwrap()).unwrap();
        g.bench_function(format!("design_{name}_variables_in_process"), |b| {
            b.iter(|| optimize(&pb, Par::Rayon, &Progress::off()).unwrap())
        });
        std::fs::write(dir.path().join(format!("{name}.toml")), text).unwrap();
        let d = dir.path().to_path_buf();
        g.bench_function(format!("cli_design_{name}_variables"), |b| {
            b.iter(|| {
                let st = std::process::Command::new(env!("CARGO_BIN_EXE_etde"))
                    .args(["-q", "design", &format!("{name}.toml"), "-o", "o.h5"])
                    .current_dir(&d)
                    .status()
                    .unwrap();
                assert!(st.success());
            })
        });
    }
    g.finish();
}

criterion_group!(benches, design);
criterion_main!(benches);
