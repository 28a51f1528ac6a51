#![allow(missing_docs)]
//! Benchmarks: one evolution step beside the bare real-FFT pair of the same
//! length (same run), and the whole default `evolve` job.
//! Run: `cargo bench --bench evolution`; numbers in `benches/README.md`.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use etde::engine::scalar::solve;
use etde::engine::scalar::EvolutionRequest;
use etde::engine::scalar::{EvolutionParams, EvolutionProblem, StepSpec, Stepper};
use etde::par::Par;
use etde::progress::Progress;
use realfft::RealFftPlanner;
use std::hint::black_box;
use std::time::Duration;

fn step_vs_fft_pair(c: &mut Criterion) {
    let mut g = c.benchmark_group("step");
    g.measurement_time(Duration::from_secs(3)).warm_up_time(Duration::from_secs(1));
    for log2n in [12u32, 14, 16] {
        let n = 1usize << log2n;
        // The default example's step d = 2 (A = 2, Δ = 1, s = 0.4), with both
        // grids forced to n points.
        let params = EvolutionParams { min_points: n, ..Default::default() };
        let pb = EvolutionProblem { a: 2.0, noise_var: 1.0, thresholds: vec![1.0; 2], delivery: 0.4 };
        let res = solve(&EvolutionRequest::from(&pb).params(params), Par::Seq, &Progress::off())
            .map(|e| e.result)
            .expect("evolve");
        let prev = res.densities[1].clone();
        assert_eq!(prev.grid.n(), n);
        let spec = StepSpec {
            a: 2.0,
            delta: 1.0,
            delivery: 0.4,
            min_half_width: params.domain_sigmas * res.variance_bound[2].sqrt(),
            window: None,
        };
        let mut stepper = Stepper::new(params, 1.0).expect("stepper");
        let (next, report) = stepper.step(&prev, &spec).expect("step");
        assert_eq!((next.grid.n(), report.padding), (n, 1));
        g.bench_with_input(BenchmarkId::new("evolution_step", n), &n, |b, _| {
            b.iter(|| black_box(stepper.step(black_box(&prev), &spec).expect("step")))
        });

        let mut planner = RealFftPlanner::<f64>::new();
        let r2c = planner.plan_fft_forward(n);
        let c2r = planner.plan_fft_inverse(n);
        let mut x = prev.values.clone();
        let mut spec_buf = r2c.make_output_vec();
        let mut scratch = r2c.make_scratch_vec();
        let mut scratch2 = c2r.make_scratch_vec();
        g.bench_with_input(BenchmarkId::new("fft_pair_r2c_c2r", n), &n, |b, _| {
            b.iter(|| {
                r2c.process_with_scratch(&mut x, &mut spec_buf, &mut scratch).expect("r2c");
                spec_buf[0].im = 0.0;
                let last = spec_buf.len() - 1;
                spec_buf[last].im = 0.0;
                c2r.process_with_scratch(&mut spec_buf, &mut x, &mut scratch2).expect("c2r");
                black_box(&x);
            })
        });
    }
    g.finish();
}

fn default_job(c: &mut Criterion) {
    let mut g = c.benchmark_group("job");
    g.measurement_time(Duration::from_secs(4));
    g.bench_function("evolve_default_with_error_estimate", |b| {
        let job = etde::config::evolve_job(&etde::config::parse(etde::config::MAJORIZATION_EXAMPLE).unwrap())
            .unwrap();
        b.iter(|| {
            black_box(
                etde::runs::run_evolve(job.clone(), etde::par::Par::default(), &Progress::off())
                    .expect("run"),
            )
        })
    });
    g.finish();
}

fn network_jobs(c: &mut Criterion) {
    let mut g = c.benchmark_group("network");
    g.measurement_time(Duration::from_secs(4));
    g.bench_function("thresholds_default", |b| {
        let job =
            etde::config::thresholds_job(&etde::config::parse(etde::config::THRESHOLD_EXAMPLE).unwrap())
                .unwrap();
        b.iter(|| {
            black_box(
                etde::runs::run_thresholds(job.clone(), etde::par::Par::default(), &Progress::off())
                    .expect("run"),
            )
        })
    });
    // Joint fixed point: M = 10 identical loops (the paper's first example's
    // plant, A = 1, Σw = 1, Δ = 0.25), R = 10, persistence 0.4, D = 60,
    // including the refined run for the error estimate.
    let text =
        "[system]\nA = 1.0\nnoise_cov = 1.0\n[network]\nnodes = 10\npersistence = 0.4\nattempts = 10\n\
                [thresholds]\nvalues = [0.25]\ndelays = 60\n";
    g.bench_function("joint_fixed_point_M10_R10_D60", |b| {
        let job = etde::config::evolve_job(&etde::config::parse(text).unwrap()).unwrap();
        b.iter(|| {
            black_box(
                etde::runs::run_evolve(job.clone(), etde::par::Par::default(), &Progress::off())
                    .expect("run"),
            )
        })
    });
    g.finish();
}

fn design_jobs(c: &mut Criterion) {
    let mut g = c.benchmark_group("design");
    g.measurement_time(Duration::from_secs(4));
    g.bench_function("region_default_101x101", |b| {
        let pb =
            etde::config::region_job(&etde::config::parse(etde::config::REGION_EXAMPLE).unwrap()).unwrap();
        b.iter(|| black_box(etde::model::region::sweep(&pb, etde::par::Par::default(), &Progress::off())))
    });
    g.bench_function("majorize_default", |b| {
        let parsed = etde::config::parse(etde::config::MAJORIZE_EXAMPLE).unwrap();
        let job = etde::config::evolve_job(&parsed).unwrap();
        let params = etde::runs::majorize_params(&parsed).unwrap();
        b.iter(|| {
            black_box(
                etde::runs::run_majorize(job.clone(), params, etde::par::Par::default(), &Progress::off())
                    .expect("run"),
            )
        })
    });
    g.finish();
}

fn simulation(c: &mut Criterion) {
    // M = 5, R = 10, scalar plants, the paper's design thresholds (designed
    // once, outside the timing); 8 replications x 25000 periods per iteration.
    let design = etde::commands::thresholds_from_text(etde::config::THRESHOLD_EXAMPLE).expect("design");
    let th: Vec<String> = design.loops[0].result.thresholds.iter().map(|v| format!("{v:e}")).collect();
    let text = format!(
        "[system]\nA = 1.5\nnoise_cov = 1.0\n[network]\nnodes = 5\npersistence = 0.4\nattempts = 10\n\
         [thresholds]\nvalues = [{}]\n[simulate]\nperiods = 25000\nwarmup = 200\nreplications = 8\nseed = 1\n",
        th.join(", ")
    );
    let parsed = etde::config::parse(&text).unwrap();
    let job = etde::config::simulate_job(&parsed).unwrap();
    let thresholds = vec![design.loops[0].result.thresholds.clone()];
    let node_periods = (5 * 25000 * 8) as u64;
    let mut g = c.benchmark_group("simulate");
    g.measurement_time(Duration::from_secs(6)).sample_size(20);
    g.throughput(criterion::Throughput::Elements(node_periods));
    g.bench_function("M5_R10_scalar_node_periods", |b| {
        b.iter(|| {
            black_box(
                etde::simulate::run::simulate(
                    &job,
                    &thresholds,
                    etde::par::Par::default(),
                    &etde::progress::Progress::off(),
                )
                .expect("sim"),
            )
        })
    });
    // The same without the settling diagnostics (top values, tail index,
    // halves, dominance): their cost is the difference.
    g.bench_function("M5_R10_scalar_node_periods_no_diagnostics", |b| {
        b.iter(|| {
            black_box(
                etde::simulate::run::simulate_with_diagnostics(
                    &job,
                    &thresholds,
                    etde::par::Par::default(),
                    &etde::progress::Progress::off(),
                    false,
                )
                .expect("sim"),
            )
        })
    });
    g.finish();
}

/// The real-network certificate beside the thresholds run it is part of:
/// `s_worst` for the paper's network and the certificate, against a whole
/// `etde thresholds` run of the paper's example (which includes it).
fn certificate(c: &mut Criterion) {
    let mut g = c.benchmark_group("certificate");
    let csma = etde::model::network::Csma {
        persistence: vec![0.4; 10],
        model: etde::model::network::NetworkModel::Exact,
    };
    g.bench_function("s_worst_and_certificate_M5_R10", |b| {
        b.iter(|| {
            let w = etde::model::certificate::WorstContention::csma(black_box(&csma), 5);
            black_box(etde::model::certificate::certify(
                w,
                1.5,
                etde::model::certificate::ThresholdBound::Bounded,
            ))
        })
    });
    g.bench_function("thresholds_default", |b| {
        b.iter(|| {
            black_box(etde::commands::thresholds_from_text(etde::config::THRESHOLD_EXAMPLE).expect("run"))
        })
    });
    g.finish();
}

/// D = 1000 with A = 2 (s = 1, Δ = 1): windowed grids.
const LONG_HORIZON: &str = "[system]\nA = 2.0\nnoise_cov = 1.0\n[network]\ndelivery = 1.0\n\
                            [thresholds]\nvalues = [1.0]\ndelays = 1000\n[output]\ndensities = \"none\"\n";

fn horizons(c: &mut Criterion) {
    let mut g = c.benchmark_group("horizon");
    g.measurement_time(Duration::from_secs(10)).sample_size(10);
    g.bench_function("evolve_D1000_A2_with_error_estimate", |b| {
        let job = etde::config::evolve_job(&etde::config::parse(LONG_HORIZON).unwrap()).unwrap();
        b.iter(|| {
            black_box(
                etde::runs::run_evolve(job.clone(), etde::par::Par::default(), &Progress::off())
                    .expect("run"),
            )
        })
    });
    // The same work as a user runs it: the whole CLI process, HDF5 included.
    let dir = tempfile::tempdir().expect("tempdir");
    let job_path = dir.path().join("long.toml");
    std::fs::write(&job_path, LONG_HORIZON).unwrap();
    let out = dir.path().join("long.h5");
    g.bench_function("cli_process_evolve_D1000_A2", |b| {
        b.iter(|| {
            let st = std::process::Command::new(env!("CARGO_BIN_EXE_etde"))
                .args(["evolve", job_path.to_str().unwrap(), "-o", out.to_str().unwrap(), "-q"])
                .status()
                .expect("etde");
            assert!(st.success());
        })
    });
    g.bench_function("evolve_auto_majorization_example", |b| {
        let text = etde::config::MAJORIZATION_EXAMPLE.replace("delays = 6", "delays = \"auto\"");
        let job = etde::config::evolve_job(&etde::config::parse(&text).unwrap()).unwrap();
        b.iter(|| {
            black_box(
                etde::runs::run_evolve(job.clone(), etde::par::Par::default(), &Progress::off())
                    .expect("run"),
            )
        })
    });
    g.finish();

    let mut g = c.benchmark_group("network_scale");
    g.measurement_time(Duration::from_secs(4));
    for model in [etde::model::network::NetworkModel::Bianchi, etde::model::network::NetworkModel::Exact] {
        let net = etde::model::network::Csma { persistence: vec![0.02; 10], model };
        g.bench_function(format!("state_M100000_R10_{model:?}"), |b| {
            b.iter(|| black_box(net.state_types(black_box(&[(0.4, 100_000)]))))
        });
    }
    // The joint fixed point of 10⁵ identical loops with given thresholds
    // (each map evaluation evolves D = 12 delays), with the error estimate.
    let text = "[system]\nA = 1.5\nnoise_cov = 1.0\n[network]\nnodes = 100000\npersistence = 0.00001\n\
                attempts = 10\nmodel = \"exact\"\n[thresholds]\nvalues = [1.0]\ndelays = 12\n";
    g.bench_function("joint_fixed_point_M100000_R10_D12_exact", |b| {
        let job = etde::config::evolve_job(&etde::config::parse(text).unwrap()).unwrap();
        b.iter(|| {
            black_box(
                etde::runs::run_evolve(job.clone(), etde::par::Par::default(), &Progress::off())
                    .expect("run"),
            )
        })
    });
    // The same job as a user runs it: the whole CLI process, HDF5 included.
    let dir = tempfile::tempdir().expect("tempdir");
    let job_path = dir.path().join("m1e5.toml");
    std::fs::write(&job_path, text).unwrap();
    let out = dir.path().join("m1e5.h5");
    g.bench_function("cli_process_joint_fixed_point_M100000", |b| {
        b.iter(|| {
            let st = std::process::Command::new(env!("CARGO_BIN_EXE_etde"))
                .args(["evolve", job_path.to_str().unwrap(), "-o", out.to_str().unwrap(), "-q"])
                .status()
                .expect("etde");
            assert!(st.success());
        })
    });
    g.finish();
}

criterion_group!(
    benches,
    step_vs_fft_pair,
    default_job,
    network_jobs,
    design_jobs,
    simulation,
    certificate,
    horizons
);
criterion_main!(benches);
