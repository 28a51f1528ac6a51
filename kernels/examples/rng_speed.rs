//! temp
use etde_kernels::rng::Stream;
fn main() {
    let mut s = Stream::sequence(7, 1).pop().unwrap();
    let n = 100_000_000;
    let t = std::time::Instant::now();
    let mut acc = 0.0;
    for _ in 0..n {
        acc += s.normal();
    }
    println!("normal {:.2} ns ({acc})", t.elapsed().as_secs_f64() / n as f64 * 1e9);
    let t = std::time::Instant::now();
    let mut acc = 0.0;
    for _ in 0..n {
        acc += s.uniform();
    }
    println!("uniform {:.2} ns ({acc})", t.elapsed().as_secs_f64() / n as f64 * 1e9);
}
