//! Shared helpers of the integration tests: the reference table and an
//! independent oracle.
#![allow(dead_code, unreachable_pub, missing_docs)]

use etde_kernels::{normal, GaussLegendre, Panels};

/// A test that cannot run here says why (`skipped: …` on stderr) and
/// returns; where `ETDE_REQUIRE` (comma-separated, set by `.ci/run`) names
/// `what`, a skip is a failure instead, so that CI notices a machine that
/// lost what the test needs. The skip is also counted: a line `what: why`
/// is appended to the file `ETDE_SKIP_LOG` names (`./dev.sh test` makes it,
/// prints the skips after the run and, with `ETDE_EXPECTED_SKIPS`, fails on
/// one it did not expect).
pub fn skip(what: &str, why: &str) {
    let required = std::env::var("ETDE_REQUIRE").unwrap_or_default();
    if required.split(',').any(|r| r.trim() == what) {
        panic!("the `{what}` test cannot run here ({why}) but ETDE_REQUIRE={required} requires it");
    }
    eprintln!("skipped ({what}): {why}");
    if let Some(log) = std::env::var_os("ETDE_SKIP_LOG") {
        use std::io::Write;
        let line = format!("{what}: {why}\n");
        let mut f = std::fs::OpenOptions::new()
            .append(true)
            .open(&log)
            .unwrap_or_else(|e| panic!("ETDE_SKIP_LOG = {log:?} cannot be opened to count a skip: {e}"));
        f.write_all(line.as_bytes()).expect("the skip log takes the line");
    }
}

/// A tmpfs mounted at a folder of a test's own (made here), unmounted
/// when dropped.
pub struct Tmpfs(pub std::path::PathBuf);

impl Drop for Tmpfs {
    fn drop(&mut self) {
        let _ = std::process::Command::new("umount").arg(&self.0).status();
    }
}

/// Mount a tmpfs with mount options `opts` (`size=256k`, `ro,size=16k`)
/// at the new folder `dir` (inside the test's temporary folder); `None`
/// where mounting is not allowed here (not root).
pub fn mount_tmpfs(dir: &std::path::Path, opts: &str) -> Option<Tmpfs> {
    std::fs::create_dir(dir).unwrap();
    let ok = std::process::Command::new("mount")
        .args(["-t", "tmpfs", "-o", opts, "tmpfs"])
        .arg(dir)
        .stderr(std::process::Stdio::null())
        .status()
        .is_ok_and(|s| s.success());
    ok.then(|| Tmpfs(dir.to_path_buf()))
}

/// Write `text` to `dir/name` and return the path.
pub fn write(dir: &std::path::Path, name: &str, text: &str) -> std::path::PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

/// Run the `etde` binary in `dir`: `(exit code, stdout, stderr)`.
pub fn etde(dir: &std::path::Path, args: &[&str]) -> (i32, String, String) {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_etde"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("run etde");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// The command that runs a `data/` example, by its file name's prefix
/// (`sweep*` files are batch jobs: `None`).
pub fn command_for(name: &str) -> Option<&'static str> {
    let table = [
        ("threshold", "thresholds"),
        ("region", "region"),
        ("majorize", "majorize"),
        ("simulate", "simulate"),
        ("design", "design"),
        ("rate", "rate"),
    ];
    if name.starts_with("sweep") {
        return None;
    }
    Some(table.iter().find(|(p, _)| name.starts_with(p)).map_or("evolve", |&(_, c)| c))
}

/// Every dataset of an HDF5 file, bit for bit (`h5_dump` of each root
/// group), without run-time figures (wall-clock times and rates).
pub fn results_of(path: &std::path::Path) -> std::collections::BTreeMap<String, String> {
    let f = hdf5::File::open(path).unwrap();
    let mut all = std::collections::BTreeMap::new();
    for g in f.member_names().unwrap() {
        all.extend(h5_dump(path, &g));
    }
    all.retain(|name, _| {
        !name.contains("wall") && !name.ends_with("/seconds") && !name.contains("per_second")
    });
    all
}

/// The sorted file names in `dir`.
pub fn files_in(dir: &std::path::Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

/// The public reference table (`data/reference/public.toml`).
pub fn reference() -> toml::Table {
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/data/reference/public.toml"))
        .expect("reference table");
    text.parse::<toml::Table>().expect("valid TOML")
}

pub fn floats(t: &toml::Table, section: &str, key: &str) -> Vec<f64> {
    t[section][key].as_array().unwrap().iter().map(|v| v.as_float().unwrap()).collect()
}

/// Slow, independent oracle: Nyström quadrature in real space. Each `φ_d` is
/// represented by its values at composite Gauss–Legendre nodes on
/// `[−L_d, L_d]` whose panel edges sit on `±Δ_{d+1}`, and
/// `φ_d(y) = Σ_j w_j φ^e(x_j) N(y − A x_j; Σw)` is evaluated directly
/// (O(N²) per step). No FFT, no grid, no interpolation: a different method
/// from the engine. Returns `(p_event[d = 1..D], variance[d = 0..D])`.
pub fn nystrom(a: f64, var: f64, deltas: &[f64], s: f64, nodes_per_sigma: f64) -> (Vec<f64>, Vec<f64>) {
    let gl = GaussLegendre::new(16).unwrap();
    let mut bound = var;
    let make_nodes = |half: f64, cut: f64, width: f64| -> (Vec<f64>, Vec<f64>) {
        let mut xs = Vec::new();
        let mut ws = Vec::new();
        let cut = cut.min(half * 0.999);
        for (lo, hi) in [(-half, -cut), (-cut, cut), (cut, half)] {
            let panels = ((hi - lo) / width).ceil().max(1.0) as usize;
            let p = Panels::new(lo, hi, panels, &gl).unwrap();
            xs.extend_from_slice(p.nodes());
            ws.extend_from_slice(p.weights());
        }
        (xs, ws)
    };
    // Panel width: the integrand x ↦ N(y − A x) varies on the scale σ/|A|.
    let width = (var.sqrt() / a.abs().max(1.0)) * 16.0 / nodes_per_sigma;
    let (mut xs, mut ws) = make_nodes(12.0 * bound.sqrt(), deltas[0], width);
    let mut phi: Vec<f64> = xs.iter().map(|&x| normal::pdf(x, var)).collect();
    let mut p_event = Vec::new();
    let mut variance = vec![var];
    for (d, &delta) in deltas.iter().enumerate() {
        let mut outside = 0.0;
        for ((x, w), f) in xs.iter().zip(&ws).zip(&phi) {
            if x.abs() > delta {
                outside += w * f;
            }
        }
        p_event.push(outside);
        let norm = 1.0 - outside * s;
        let filt: Vec<f64> = xs
            .iter()
            .zip(&phi)
            .map(|(x, f)| if x.abs() <= delta { f / norm } else { f * (1.0 - s) / norm })
            .collect();
        let m2: f64 = xs.iter().zip(&ws).zip(&filt).map(|((x, w), f)| w * f * x * x).sum();
        variance.push(a * a * m2 + var);
        bound = a * a * bound + var;
        let next_cut = deltas.get(d + 1).copied().unwrap_or(1.0);
        let (nx, nw) = make_nodes(12.0 * bound.sqrt(), next_cut, width);
        let next: Vec<f64> = nx
            .iter()
            .map(|&y| {
                xs.iter().zip(&ws).zip(&filt).map(|((x, w), f)| w * f * normal::pdf(y - a * x, var)).sum()
            })
            .collect();
        xs = nx;
        ws = nw;
        phi = next;
    }
    (p_event, variance)
}

/// Windowed Nyström oracle for long horizons with `|A| > 1`: the same
/// real-space quadrature as [`nystrom`], on a fixed window `[−X, X]` whose
/// panel edges sit on `±Δ` (one threshold for all `d`). What lies beyond
/// `X` is dropped: it is pushed to `|A x| ≥ |A| X` and contributes to the
/// window at most `exp(−((|A| − 1) X)² / 2Σw)` (negligible for the `X`
/// used). The second moment is carried by the exact recursion from the
/// ball integrals, which are computed here independently. Returns
/// `(p_event[d = 1..D], variance[d = 0..D])`.
pub fn nystrom_window(
    a: f64,
    var: f64,
    delta: f64,
    s: f64,
    d_max: usize,
    x_max: f64,
) -> (Vec<f64>, Vec<f64>) {
    let gl = GaussLegendre::new(16).unwrap();
    let width = var.sqrt() / a.abs().max(1.0);
    let mut xs = Vec::new();
    let mut ws = Vec::new();
    for (lo, hi) in [(-x_max, -delta), (-delta, delta), (delta, x_max)] {
        let panels = ((hi - lo) / width).ceil().max(1.0) as usize;
        let p = Panels::new(lo, hi, panels, &gl).unwrap();
        xs.extend_from_slice(p.nodes());
        ws.extend_from_slice(p.weights());
    }
    // The kernel matrix N(x_i − A x_j; Σw) is the same every step.
    let n = xs.len();
    let kernel: Vec<f64> = (0..n * n).map(|k| normal::pdf(xs[k / n] - a * xs[k % n], var)).collect();
    let mut phi: Vec<f64> = xs.iter().map(|&x| normal::pdf(x, var)).collect();
    let (mut m2, mut p_event, mut variance) = (var, Vec::new(), vec![var]);
    for _ in 0..d_max {
        let (mut inside, mut inside_x2) = (0.0, 0.0);
        for ((x, w), f) in xs.iter().zip(&ws).zip(&phi) {
            if x.abs() <= delta {
                inside += w * f;
                inside_x2 += w * f * x * x;
            }
        }
        let p = 1.0 - inside;
        p_event.push(p);
        let c_in = 1.0 / (1.0 - p * s);
        let c_out = (1.0 - s) * c_in;
        m2 = a * a * (c_out * m2 + (c_in - c_out) * inside_x2) + var;
        variance.push(m2);
        let filt: Vec<f64> = xs
            .iter()
            .zip(&ws)
            .zip(&phi)
            .map(|((x, w), f)| w * f * if x.abs() <= delta { c_in } else { c_out })
            .collect();
        phi =
            (0..n).map(|i| kernel[i * n..(i + 1) * n].iter().zip(&filt).map(|(k, f)| k * f).sum()).collect();
    }
    (p_event, variance)
}

/// `P(|X| > Δ)`, `X ~ N(μ, v)`, from erfc (relatively accurate tails).
pub fn gaussian_tail(mu: f64, v: f64, delta: f64) -> f64 {
    let s = (2.0 * v).sqrt();
    0.5 * (normal::erfc((delta - mu) / s) + normal::erfc((delta + mu) / s))
}

/// Nyström oracle for small event probabilities and threshold synthesis,
/// in positive sums only: the filtered density of each step is a discrete
/// measure `μ_j` at Gauss–Legendre nodes on `[−12√P̂, 12√P̂]` (panel edges
/// on `±Δ`), `φ(y) = Σ_j μ_j N(y − A x_j; Σw)`, and every tail is
/// `Σ_j μ_j P(|N(A x_j, Σw)| > Δ)`, each term an erfc: relative accuracy
/// down to the smallest normal numbers, with no grid, FFT or mixture
/// history. `targets` are solved for `Δ_d` by bisection on the log of the
/// tail. Returns `(Δ_d, p_event_d)`, `d = 1..=D`.
pub fn nystrom_targets(a: f64, var: f64, targets: &[f64], s: f64) -> (Vec<f64>, Vec<f64>) {
    let gl = GaussLegendre::new(16).unwrap();
    let width = var.sqrt() / a.abs().max(1.0);
    // φ_0 = N(0, Σw): a measure at 0 pushed by A = 0 gives it; start from a
    // point mass at the origin with the plant A = 0 for the first step.
    let (mut xs, mut mu, mut a_step) = (vec![0.0], vec![1.0], 0.0);
    let mut bound = var;
    let (mut deltas, mut probs) = (Vec::new(), Vec::new());
    for &p in targets {
        let tail = |delta: f64| -> f64 {
            xs.iter().zip(&mu).map(|(x, m)| m * gaussian_tail(a_step * x, var, delta)).sum()
        };
        let (mut lo, mut hi) = (0.0f64, 1.0f64);
        while tail(hi) > p {
            hi *= 2.0;
        }
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if tail(mid) > p {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        let delta = 0.5 * (lo + hi);
        let pe = tail(delta);
        deltas.push(delta);
        probs.push(pe);
        // φ on new nodes with edges at ±Δ, then the filter.
        let half = (12.0 * bound.sqrt()).max(1.5 * delta);
        let mut ys = Vec::new();
        let mut ws = Vec::new();
        for (lo, hi) in [(-half, -delta), (-delta, delta), (delta, half)] {
            let panels = ((hi - lo) / width).ceil().max(1.0) as usize;
            let q = Panels::new(lo, hi, panels, &gl).unwrap();
            ys.extend_from_slice(q.nodes());
            ws.extend_from_slice(q.weights());
        }
        let c_in = 1.0 / (1.0 - pe * s);
        let c_out = (1.0 - s) * c_in;
        let new_mu: Vec<f64> = ys
            .iter()
            .zip(&ws)
            .map(|(&y, &w)| {
                let f: f64 = xs.iter().zip(&mu).map(|(x, m)| m * normal::pdf(y - a_step * x, var)).sum();
                w * f * if y.abs() <= delta { c_in } else { c_out }
            })
            .collect();
        xs = ys;
        mu = new_mu;
        a_step = a;
        bound = a * a * bound + var;
    }
    (deltas, probs)
}

/// Every dataset under `group` of an HDF5 file, as exact text (floats by
/// their bits, integers, strings), keyed by path: two files agree bit for
/// bit where their dumps are equal.
pub fn h5_dump(path: &std::path::Path, group: &str) -> std::collections::BTreeMap<String, String> {
    use hdf5::types::{TypeDescriptor, VarLenUnicode};
    fn walk(g: &hdf5::Group, at: &str, out: &mut std::collections::BTreeMap<String, String>) {
        for name in g.member_names().unwrap() {
            let p = format!("{at}/{name}");
            if let Ok(sub) = g.group(&name) {
                walk(&sub, &p, out);
                continue;
            }
            let ds = g.dataset(&name).unwrap();
            let shape = ds.shape();
            let text = match ds.dtype().unwrap().to_descriptor().unwrap() {
                TypeDescriptor::Float(_) => {
                    let v: Vec<f64> = ds.read_raw().unwrap();
                    format!("{:?}", v.iter().map(|x| x.to_bits()).collect::<Vec<_>>())
                }
                TypeDescriptor::Integer(_) => format!("{:?}", ds.read_raw::<i64>().unwrap()),
                TypeDescriptor::Unsigned(_) => format!("{:?}", ds.read_raw::<u64>().unwrap()),
                TypeDescriptor::VarLenUnicode => {
                    let v: Vec<VarLenUnicode> = ds.read_raw().unwrap();
                    format!("{:?}", v.iter().map(|s| s.as_str().to_string()).collect::<Vec<_>>())
                }
                other => format!("(type {other:?})"),
            };
            out.insert(p, format!("{shape:?} {text}"));
        }
    }
    let f = hdf5::File::open(path).unwrap();
    let mut out = std::collections::BTreeMap::new();
    if let Ok(g) = f.group(group) {
        walk(&g, group, &mut out);
    }
    out
}

/// The comparable content of a merged batch file: every result, the sweep
/// coordinates and the points' ids, status, jobs, errors, index and mask
/// (not their wall-clock times).
pub fn merged_results(path: &std::path::Path) -> std::collections::BTreeMap<String, String> {
    let mut m = h5_dump(path, "results");
    m.extend(h5_dump(path, "sweep"));
    let pts = h5_dump(path, "points");
    for k in ["id", "status", "job", "error", "index", "done"] {
        let key = format!("points/{k}");
        m.insert(key.clone(), pts.get(&key).cloned().unwrap_or_default());
    }
    m
}

/// The point ids stored in a batch folder's part files (with repeats).
pub fn ids_in_parts(dir: &std::path::Path) -> Vec<String> {
    let mut ids = Vec::new();
    for n in files_in(dir).iter().filter(|n| n.starts_with("part-")) {
        let f = hdf5::File::open(dir.join(n)).unwrap();
        let v: Vec<hdf5::types::VarLenUnicode> = f.dataset("points/id").unwrap().read_raw().unwrap();
        ids.extend(v.iter().map(|s| s.as_str().to_string()));
    }
    ids
}

/// e^{−x} I₀(x): the power series below 15, the asymptotic series above
/// (its smallest term there is below 1e-13 of the sum).
fn i0e(x: f64) -> f64 {
    if x < 15.0 {
        let (mut term, mut sum) = (1.0f64, 1.0f64);
        let q = x * x / 4.0;
        for k in 1..80 {
            term *= q / (k * k) as f64;
            sum += term;
            if term < 1e-17 * sum {
                break;
            }
        }
        sum * (-x).exp()
    } else {
        let (mut term, mut sum) = (1.0f64, 1.0f64);
        for k in 1..30 {
            let j = (2 * k - 1) as f64;
            term *= j * j / (8.0 * k as f64 * x);
            sum += term;
        }
        sum / (std::f64::consts::TAU * x).sqrt()
    }
}

/// Radial reduction of a rotation-invariant plant (A = aR(θ), Σw = σ²I,
/// W = I): φ_d(y) = f_d(|y|) with
/// f_d(ρ) = ∫ f^e_{d−1}(u) u du σ⁻² exp(−(ρ − |a|u)²/2σ²) e^{−ρ|a|u/σ²} I₀(ρ|a|u/σ²),
/// by Gauss–Legendre panels in u with a break at Δ_d (a different method:
/// 1-D Nyström in the radius, Bessel kernel by its own quadrature).
pub fn radial_oracle(a: f64, s2: f64, th: &[f64], s: f64) -> (Vec<f64>, Vec<f64>) {
    let gl = GaussLegendre::new(20).unwrap();
    let gauss = |r: f64, var: f64| (-r * r / (2.0 * var)).exp() / (std::f64::consts::TAU * var);
    // f_0 = N(0, σ²I) radially; evaluate f_{d−1} at nodes via the previous step's nodes.
    let mut prev: Option<(Vec<f64>, Vec<f64>, Vec<f64>)> = None; // (nodes, weights·u, f^e values)
    let mut var = s2;
    let mut p_event = Vec::new();
    let mut tr = vec![2.0 * s2];
    let f_at = |rho: f64, prev: &Option<(Vec<f64>, Vec<f64>, Vec<f64>)>| -> f64 {
        match prev {
            None => gauss(rho, s2),
            Some((u, wu, fe)) => u
                .iter()
                .zip(wu)
                .zip(fe)
                .map(|((&u, &wu), &f)| {
                    let x = rho * a.abs() * u / s2;
                    wu * f / s2 * (-(rho - a.abs() * u).powi(2) / (2.0 * s2)).exp() * i0e(x)
                })
                .sum(),
        }
    };
    for &delta in th {
        let hi = delta + 14.0 * var.sqrt();
        let mut nodes = Vec::new();
        let mut weights = Vec::new();
        for (lo, up, k) in [(0.0, delta, 6usize), (delta, hi, 24)] {
            let pn = Panels::new(lo, up, k, &gl).unwrap();
            nodes.extend_from_slice(pn.nodes());
            weights.extend_from_slice(pn.weights());
        }
        let f: Vec<f64> = nodes.iter().map(|&u| f_at(u, &prev)).collect();
        let mass: f64 =
            nodes.iter().zip(&weights).zip(&f).map(|((u, w), f)| std::f64::consts::TAU * u * w * f).sum();
        let inside: f64 = nodes
            .iter()
            .zip(&weights)
            .zip(&f)
            .filter(|((u, _), _)| **u < delta)
            .map(|((u, w), f)| std::f64::consts::TAU * u * w * f)
            .sum();
        let p = (mass - inside) / mass;
        p_event.push(p);
        let c = 1.0 / (mass - p * mass * s);
        let fe: Vec<f64> =
            nodes.iter().zip(&f).map(|(&u, &f)| f * c * if u < delta { 1.0 } else { 1.0 - s }).collect();
        let wu: Vec<f64> = nodes.iter().zip(&weights).map(|(u, w)| u * w).collect();
        // tr Cov of the next density: a² E|x|² (under f^e) + 2σ².
        let m2: f64 =
            nodes.iter().zip(&wu).zip(&fe).map(|((u, wu), f)| std::f64::consts::TAU * wu * f * u * u).sum();
        tr.push(a * a * m2 + 2.0 * s2);
        var = a * a * var + s2;
        prev = Some((nodes, wu, fe));
    }
    (p_event, tr)
}

/// An order-n plant from row-major `A`, `Σw` and optional `W`.
pub fn plant(n: usize, a: &[f64], q: &[f64], w: Option<&[f64]>) -> etde::engine::vector::VectorPlant {
    use nalgebra::DMatrix;
    etde::engine::vector::VectorPlant::new(
        DMatrix::from_row_slice(n, n, a),
        DMatrix::from_row_slice(n, n, q),
        w.map(|w| DMatrix::from_row_slice(n, n, w)),
        "system",
    )
    .unwrap()
}

/// `a R(θ)`, row-major.
pub fn rot(a: f64, t: f64) -> [f64; 4] {
    [a * t.cos(), -a * t.sin(), a * t.sin(), a * t.cos()]
}

/// Run a scalar evolution request on one thread without progress: the
/// result (panics on an error, as a test should).
pub fn evolved(req: etde::engine::scalar::EvolutionRequest) -> etde::engine::scalar::EvolutionResult {
    etde::engine::scalar::solve(&req, etde::par::Par::Seq, &etde::progress::Progress::off())
        .map(|e| e.result)
        .expect("evolution")
}

/// The float datasets of the etde file at `path` that hold a non-finite
/// value (NaN, ±inf) without a `non_finite` attribute saying what it means
/// (issue 29.6: no silent non-finite values), with a sample value each.
pub fn unflagged_non_finite(path: &std::path::Path) -> Vec<String> {
    use etde::output::{Data, Tree};
    let tree = Tree::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    tree.nodes
        .iter()
        .filter_map(|n| match &n.data {
            Some(Data::F64(v)) => v.iter().find(|x| !x.is_finite()).map(|x| (n, *x)),
            _ => None,
        })
        .filter(|(n, _)| !n.attrs.iter().any(|(k, _)| k == "non_finite"))
        .map(|(n, x)| format!("/{} holds {x}", n.path))
        .collect()
}
