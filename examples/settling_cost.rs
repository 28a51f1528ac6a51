//! Instruction-count companion of the `simulate` benches: one simulation of
//! the bench's job (M = 5, R = 10, the paper's design thresholds, 8
//! replications × 25000 periods) with or without the settling diagnostics,
//! for `valgrind --tool=callgrind`, whose counts do not drift with machine
//! load:
//!
//! ```sh
//! cargo build --release --example settling_cost
//! valgrind --tool=callgrind target/release/examples/settling_cost on
//! valgrind --tool=callgrind target/release/examples/settling_cost off
//! ```

fn main() {
    let on = std::env::args().nth(1).as_deref() != Some("off");
    let design = etde::commands::thresholds_from_text(etde::config::THRESHOLD_EXAMPLE).expect("design");
    let th: Vec<String> = design.loops[0].result.thresholds.iter().map(|v| format!("{v:e}")).collect();
    let text = format!(
        "[system]\nA = 1.5\nnoise_cov = 1.0\n[network]\nnodes = 5\npersistence = 0.4\nattempts = 10\n\
         [thresholds]\nvalues = [{}]\n[simulate]\nperiods = 25000\nwarmup = 200\nreplications = 8\nseed = 1\n",
        th.join(", ")
    );
    let job = etde::config::simulate_job(&etde::config::parse(&text).expect("job")).expect("job");
    let thresholds = vec![design.loops[0].result.thresholds.clone()];
    let r = etde::simulate::run::simulate_with_diagnostics(
        &job,
        &thresholds,
        etde::par::Par::default(),
        &etde::progress::Progress::off(),
        on,
    )
    .expect("simulation");
    println!("diagnostics {on}: E|x - x_hat^s|^2 = {}", r.types[0].pred2.value);
}
