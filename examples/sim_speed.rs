//! temp
fn main() {
    let m: usize = std::env::args().nth(1).map(|s| s.parse().unwrap()).unwrap_or(6);
    let r: usize = std::env::args().nth(2).map(|s| s.parse().unwrap()).unwrap_or(8);
    let periods: usize = std::env::args().nth(3).map(|s| s.parse().unwrap()).unwrap_or(1000000);
    let text = format!(
        "[system]\nA = 1.5\nnoise_cov = 1.0\n[network]\nnodes = {m}\npersistence = 0.4\nattempts = {r}\n\
         [thresholds]\nvalues = [1.0, 1.1, 1.2, 1.3, 1.4, 1.5, 1.6, 1.7, 1.8, 1.9, 2.0, 2.1]\n[simulate]\nperiods = {periods}\nwarmup = 200\nreplications = 4\nseed = 1\ntraces = 0\n"
    );
    let job = etde::config::simulate_job(&etde::config::parse(&text).expect("job")).expect("job");
    let thresholds = vec![vec![1.0, 1.1, 1.2, 1.3, 1.4, 1.5, 1.6, 1.7, 1.8, 1.9, 2.0, 2.1]];
    let t = std::time::Instant::now();
    let res = etde::simulate::run::simulate_with_diagnostics(
        &job,
        &thresholds,
        etde::par::Par::Seq,
        &etde::progress::Progress::off(),
        true,
    )
    .expect("simulation");
    let dt = t.elapsed().as_secs_f64();
    println!(
        "M {m} R {r}: {:.3e} node-periods/s, pred2 {:.17e}",
        (m * 4 * periods) as f64 / dt,
        res.types[0].pred2.value
    );
}
