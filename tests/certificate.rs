//! The real-network certificate (docs/certificate.md): the coupling behind
//! `s_worst` checked exhaustively and pathwise, the certificate against the
//! Monte Carlo, the referee's settling flags, and the three answers in the
//! reports.

use etde::commands::simulate_from_text;
use etde::commands::JobCommand;
use etde::model::certificate::{certified_persistence_range, WorstContention};
use etde::model::network::{Csma, NetworkModel};
use etde::par::Par;

/// The tagged node's (node 0's) delivery probability with `pending`
/// (a bit mask over nodes, node 0 included) by brute-force enumeration of
/// every attempt's transmitter set: the slow, obvious oracle.
fn brute_delivery(pending: u32, persistence: &[f64]) -> f64 {
    let Some((&pa, rest)) = persistence.split_first() else { return 0.0 };
    let nodes: Vec<u32> = (0..32).filter(|i| pending & (1 << i) != 0).collect();
    let mut total = 0.0;
    for t in 0u32..(1 << nodes.len()) {
        let k = t.count_ones() as i32;
        let prob = pa.powi(k) * (1.0 - pa).powi(nodes.len() as i32 - k);
        if k == 1 {
            let who = nodes[t.trailing_zeros() as usize];
            if who == 0 {
                total += prob;
            } else {
                total += prob * brute_delivery(pending & !(1 << who), rest);
            }
        } else {
            total += prob * brute_delivery(pending, rest);
        }
    }
    total
}

#[test]
fn adding_a_contender_never_helps_for_every_subset() {
    // All pending subsets of the other nodes, M ≤ 5, R ≤ 3, per-attempt
    // persistences (common to the nodes).
    for persistence in [vec![0.4], vec![0.3, 0.7], vec![0.9, 0.2, 0.5], vec![1.0, 0.5]] {
        for m in 1..=5u32 {
            let others = (1u32 << m) - 2; // nodes 1..m-1
            for s in 0..(1u32 << m) {
                if s & 1 != 0 || s & !others != 0 {
                    continue;
                }
                let base = brute_delivery(s | 1, &persistence);
                for c in 1..m {
                    if s & (1 << c) == 0 {
                        let more = brute_delivery(s | 1 | (1 << c), &persistence);
                        assert!(more <= base + 1e-15, "{persistence:?} S = {s:b} + {c}: {more} > {base}");
                    }
                }
            }
            // The worst case (every other node pending) is what the
            // certificate computes.
            let all = brute_delivery(others | 1, &persistence);
            let csma = Csma { persistence: persistence.clone(), model: NetworkModel::Exact };
            let w = WorstContention::csma(&csma, m as usize).delivery;
            assert!((w - all).abs() < 1e-14, "{persistence:?} M = {m}: {w} vs {all}");
        }
    }
}

/// One period of the protocol on given coins: the pending mask after the
/// attempts (coins[node][attempt]).
fn protocol(mut pending: u32, coins: &[[f64; 4]], persistence: &[f64]) -> u32 {
    for (r, &pa) in persistence.iter().enumerate() {
        let tx: u32 = (0..coins.len() as u32)
            .filter(|&i| pending & (1 << i) != 0 && coins[i as usize][r] < pa)
            .fold(0, |a, i| a | (1 << i));
        if tx.count_ones() == 1 {
            pending &= !tx;
        }
    }
    pending
}

#[test]
fn the_coupling_holds_pathwise_and_the_simulated_protocol_matches_the_oracle() {
    let mut rng = etde_kernels::rng::Stream::sequence(13, 1).remove(0);
    let persistence = [0.35, 0.6, 0.5, 0.45];
    let m = 6usize;
    let small = 0b001011u32; // tagged 0 with nodes 1 and 3
    let large = small | 0b110000; // plus nodes 4 and 5
    let n = 200_000;
    let (mut done_small, mut done_large) = (0u32, 0u32);
    for _ in 0..n {
        let coins: Vec<[f64; 4]> = (0..m).map(|_| std::array::from_fn(|_| rng.uniform())).collect();
        let ps = protocol(small, &coins, &persistence);
        let pl = protocol(large, &coins, &persistence);
        // Pathwise: whoever of the smaller system is still pending in it is
        // still pending in the larger one.
        assert_eq!(ps & !pl & small, 0, "coupling violated: {ps:b} vs {pl:b}");
        done_small += u32::from(ps & 1 == 0);
        done_large += u32::from(pl & 1 == 0);
    }
    for (done, mask) in [(done_small, small), (done_large, large)] {
        let p = done as f64 / n as f64;
        let se = (p * (1.0 - p) / n as f64).sqrt();
        let exact = brute_delivery(mask, &persistence);
        assert!((p - exact).abs() < 4.0 * se, "{mask:b}: simulated {p} ± {se} vs {exact}");
    }
    assert!(done_large <= done_small);
}

fn paper_job(persistence: f64, reps: usize, periods: usize, seed: u64) -> String {
    format!(
        "[system]\nA = 1.5\nnoise_cov = 1.0\nB = 1.0\n[network]\nnodes = 5\npersistence = {persistence}\nattempts = 10\n\
         model = \"exact\"\n[policy]\nkind = \"constant\"\np_event = 0.566\ndelays = \"auto\"\n\
         [simulate]\nperiods = {periods}\nwarmup = 200\nreplications = {reps}\nseed = {seed}\n"
    )
}

#[test]
fn certified_networks_settle_and_saturating_ones_are_flagged() {
    // The paper's network: certified at pα = 0.368 and 0.45 (r = 0.673,
    // 0.956), not at 0.55 (r = 1.47), where the variance grows with the run.
    let range = certified_persistence_range(5, 10, 1.5).unwrap();
    assert_eq!(range.len(), 1);
    let (lo, hi) = range[0];
    assert!(lo < 0.368 && 0.45 < hi && hi < 0.55, "{range:?}");
    for (pa, seed) in [(0.368, 1), (0.45, 2), (0.4, 3)] {
        let out = simulate_from_text(&paper_job(pa, 200, 3000, seed), Par::default()).unwrap();
        let st = &out.result.types[0].settling;
        assert!(
            st.all_settled(),
            "pα = {pa}: {} / {} / {}",
            st.state2.reason,
            st.est2.reason,
            st.pred2.reason
        );
        let t = st.tail.unwrap();
        assert!(t.value - 2.0 * t.se > 2.0, "pα = {pa}: tail index {} ± {}", t.value, t.se);
    }
    // Two networks whose variance does not settle: the paper's at pα = 0.55
    // (the model predicts 1.95 per loop), and ten loops at pα = 0.3.
    let big = paper_job(0.55, 400, 2500, 4);
    let ten = paper_job(0.3, 400, 2500, 5).replace("nodes = 5", "nodes = 10").replace("0.566", "0.8");
    for job in [big, ten] {
        let out = simulate_from_text(&job, Par::default()).unwrap();
        let st = &out.result.types[0].settling;
        assert!(!st.pred2.settled && !st.state2.settled, "{job}");
        assert!(st.pred2.reason.contains("times its share"), "{}", st.pred2.reason);
        let t = st.tail.unwrap();
        // Not confidently above 2: consistent with an infinite variance.
        assert!(t.value - 2.0 * t.se < 2.0, "tail index {} ± {}", t.value, t.se);
    }
}

#[test]
fn no_false_alarm_on_the_example_simulations() {
    let dir = tempfile::tempdir().unwrap();
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    for name in ["simulate_example", "simulate_network_size", "design_example"] {
        let job = root.join("data").join(format!("{name}.toml"));
        let out = dir.path().join(format!("{name}.h5"));
        let o = std::process::Command::new(env!("CARGO_BIN_EXE_etde"))
            .args(["simulate", job.to_str().unwrap(), "-o", out.to_str().unwrap(), "-q"])
            .output()
            .unwrap();
        assert!(o.status.success(), "{name}: {}", String::from_utf8_lossy(&o.stderr));
        let stdout = String::from_utf8_lossy(&o.stdout);
        assert!(!stdout.contains("does not settle"), "{name}: {stdout}");
        let f = hdf5::File::open(&out).unwrap();
        for m in ["state", "estimation_error", "prediction_error"] {
            let v: Vec<u8> =
                f.dataset(&format!("simulation/{m}_second_moment_settled")).unwrap().read_raw().unwrap();
            assert_eq!(v, vec![1], "{name}: {m}");
        }
    }
}

fn etde(args: &[&str], dir: &std::path::Path) -> (bool, String) {
    let o =
        std::process::Command::new(env!("CARGO_BIN_EXE_etde")).args(args).current_dir(dir).output().unwrap();
    (
        o.status.success(),
        format!("{}{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr)),
    )
}

#[test]
fn the_three_answers_are_printed_and_stored() {
    let dir = tempfile::tempdir().unwrap();
    let job = |pa: f64, p: f64, model: &str| {
        format!(
            "[system]\nA = 1.5\nnoise_cov = 1.0\n[network]\nnodes = 5\npersistence = {pa}\nattempts = 10\n\
             model = \"{model}\"\n[policy]\nkind = \"constant\"\np_event = {p}\n[thresholds]\ndelays = 30\n"
        )
    };
    // (job, printed answer, certificate attribute)
    let cases = [
        (job(0.4, 0.8, "bianchi"), "stability: certified in the real network (worst-contention ratio r < 1): E variance <= 4.3919 (certified bound)\n  real network: s_worst = 0.661386", "certified"),
        // Stable in the paper's model, unstable in the real network (the
        // simulation agrees: its failure-run rate is 0.487 against the
        // coupled model's 0.489, and its variance does not settle).
        (
            job(0.5, 0.95, "bianchi"),
            "stability: unstable in the real network (computed by the coupled model: tail index kappa = 1.76",
            "not_certified",
        ),
        (job(0.55, 0.99, "exact"), "stability: unstable in the real network (computed by the coupled model", "not_certified"),
    ];
    for (k, (text, answer, code)) in cases.iter().enumerate() {
        let path = dir.path().join(format!("j{k}.toml"));
        std::fs::write(&path, text).unwrap();
        let out = dir.path().join(format!("j{k}.h5"));
        let (ok, printed) =
            etde(&["thresholds", path.to_str().unwrap(), "-o", out.to_str().unwrap()], dir.path());
        assert!(ok, "{printed}");
        assert!(printed.contains(answer), "{answer}\n{printed}");
        assert!(printed.contains("paper's model:") && printed.contains("Theorem 1:"), "{printed}");
        let f = hdf5::File::open(&out).unwrap();
        let g = f.group("stability").unwrap();
        let attr = |n: &str| -> String {
            let v: hdf5::types::VarLenUnicode = g.attr(n).unwrap().read_scalar().unwrap();
            v.as_str().to_string()
        };
        assert_eq!(attr("certificate"), *code);
        assert!(printed.contains(&attr("verdict")), "{}", attr("verdict"));
        let r: Vec<f64> = f.dataset("stability/worst_contention_ratio").unwrap().read_raw().unwrap();
        let s: Vec<f64> = f.dataset("stability/worst_contention_delivery").unwrap().read_raw().unwrap();
        assert!((r[0] - (1.0 - s[0]) * 2.25).abs() < 1e-15);
    }
    // An exponential policy's thresholds grow without bound: not covered.
    let exp = job(0.4, 0.8, "bianchi").replace("kind = \"constant\"", "kind = \"exponential\"\nmu = 0.9");
    let path = dir.path().join("exp.toml");
    std::fs::write(&path, exp).unwrap();
    let (ok, printed) = etde(&["thresholds", path.to_str().unwrap(), "-o", "exp.h5"], dir.path());
    assert!(ok, "{printed}");
    assert!(printed.contains("not covered") && !printed.contains("stability: certified"), "{printed}");
}

#[test]
fn design_stays_certified_unless_told_otherwise() {
    let dir = tempfile::tempdir().unwrap();
    let base = "[system]\nA = 1.5\nnoise_cov = 1.0\n[network]\nnodes = 5\npersistence = 0.7\nattempts = 10\n\
                model = \"bianchi\"\n[policy]\nkind = \"constant\"\np_event = 0.9\n[design]\n\
                variables = { \"network.persistence\" = [0.5, 0.9] }\nscan = 5\n";
    let path = dir.path().join("d.toml");
    std::fs::write(&path, base).unwrap();
    let (ok, printed) = etde(&["design", path.to_str().unwrap(), "-o", "d.h5"], dir.path());
    assert!(!ok, "{printed}");
    assert!(
        printed.contains("not certified in the real network") && printed.contains("design.certified"),
        "{printed}"
    );
    std::fs::write(&path, format!("{base}certified = false\n")).unwrap();
    let (ok, printed) = etde(&["design", path.to_str().unwrap(), "-o", "d.h5"], dir.path());
    assert!(ok, "{printed}");
    assert!(printed.contains("real network: NOT certified"), "{printed}");
    // The paper's example: the optimum and the reference are certified.
    let (ok, printed) = etde(&["design", "-o", "e.h5"], dir.path());
    assert!(ok, "{printed}");
    assert_eq!(printed.matches("real network: certified").count(), 2, "{printed}");
    let f = hdf5::File::open(dir.path().join("e.h5")).unwrap();
    for g in ["design", "design/reference"] {
        let c: Vec<u8> = f.dataset(&format!("{g}/certified")).unwrap().read_raw().unwrap();
        assert_eq!(c, vec![1], "{g}");
    }
}

#[test]
fn region_draws_the_certified_layer() {
    let dir = tempfile::tempdir().unwrap();
    let (ok, printed) = etde(&["region", "-o", "r.h5"], dir.path());
    assert!(ok, "{printed}");
    assert!(
        printed.contains("rho = 1.5: certified in the real network")
            && printed.contains("exactly [0.106938, 0.459602]"),
        "{printed}"
    );
    let f = hdf5::File::open(dir.path().join("r.h5")).unwrap();
    let cert: Vec<u8> = f.dataset("region/certified").unwrap().read_raw().unwrap();
    let pa: Vec<f64> = f.dataset("region/persistence").unwrap().read_raw().unwrap();
    let q = pa.len();
    for (j, &p) in pa.iter().enumerate() {
        let inside = (0.106938..=0.459602).contains(&p);
        assert_eq!(cert[j] == 1, inside, "pα = {p}");
        assert!(cert.chunks(q).all(|row| row[j] == cert[j]), "the certificate does not depend on p_gamma");
    }
}

/// The certified variance bound against the real network: on every
/// certified loop of the coupled model's validation set
/// (`data/validation/coupled_networks.toml`, 25 000 periods × 40
/// replications each) and three more (the paper's design, a stable plant
/// on a jammed network, an order-2 plant with an elliptic trigger), the
/// simulated E‖x − x̂^s‖² minus 3 SE never exceeds the bound, and the
/// bound is absent exactly where the certificate fails.
#[test]
fn the_certified_variance_bound_is_never_below_the_simulated_variance() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("data/validation/coupled_networks.toml");
    let table: toml::Table = std::fs::read_to_string(path).unwrap().parse().unwrap();
    let mut jobs: Vec<(String, String)> = table["network"]
        .as_array()
        .unwrap()
        .iter()
        .map(|n| {
            let job = n["job"].as_str().unwrap().replace("periods = 100000", "periods = 25000");
            (n["name"].as_str().unwrap().to_string(), job)
        })
        .collect();
    let sim = "[simulate]\nperiods = 25000\nwarmup = 500\nreplications = 40\nseed = 9\n";
    jobs.push((
        "paper design".into(),
        format!(
            "[system]\nA = 1.5\nnoise_cov = 1.0\n[network]\nnodes = 5\npersistence = 0.4\nattempts = 10\n\
             [policy]\nkind = \"constant\"\np_event = 0.8\n[thresholds]\ndelays = 12\n{sim}"
        ),
    ));
    jobs.push((
        "stable plant, jammed network".into(),
        format!(
            "[system]\nA = 0.8\nnoise_cov = 2.0\n[network]\nnodes = 10\npersistence = 0.9\nattempts = 4\n\
             [thresholds]\nvalues = [0.5]\ndelays = 8\n{sim}"
        ),
    ));
    jobs.push((
        "order 2, elliptic trigger".into(),
        format!(
            "[system]\nA = [[1.1, 0.6], [-0.3, 0.9]]\nnoise_cov = [[1.0, 0.4], [0.4, 0.6]]\n\
             trigger_weight = [[1.0, 0.2], [0.2, 1.5]]\n[network]\nnodes = 3\npersistence = 0.4\nattempts = 6\n\
             [thresholds]\nvalues = [1.2, 1.0, 1.4, 1.1, 1.6, 1.3]\ndelays = 6\n{sim}"
        ),
    ));
    let mut checked = Vec::new();
    for (name, job) in &jobs {
        let reports: Vec<etde::model::stability::StabilityReport> = if job.contains("values = ") {
            let out = etde::commands::Evolve
                .run_text(job, &etde::commands::Options::default(), etde::commands::Context::quiet())
                .unwrap();
            match out {
                etde::commands::Plant::Scalar(e) => e.loops.into_iter().map(|l| l.stability).collect(),
                etde::commands::Plant::OrderN(v) => vec![v.stability],
            }
        } else {
            etde::commands::thresholds_from_text(job)
                .unwrap()
                .loops
                .into_iter()
                .map(|l| l.stability)
                .collect()
        };
        for r in &reports {
            let certified = r.certificate.status == etde::model::certificate::CertificateStatus::Certified;
            assert_eq!(certified, r.certified_variance.is_some(), "{name}: bound present iff certified");
        }
        if reports.iter().all(|r| r.certified_variance.is_none()) {
            continue;
        }
        let out = simulate_from_text(job, Par::default()).unwrap();
        for (k, ty) in out.result.types.iter().enumerate() {
            let Some(b) = reports[k].certified_variance else { continue };
            let (v, se) = (ty.pred2.value, ty.pred2.se);
            assert!(
                v - 3.0 * se <= b.value,
                "{name} loop {}: simulated {v} ± {se} above the bound {}",
                k + 1,
                b.value
            );
            checked.push(format!(
                "{name} loop {}: bound {:.4} / simulated {v:.4} = {:.2}",
                k + 1,
                b.value,
                b.value / v
            ));
        }
    }
    eprintln!("{}", checked.join("\n"));
    assert!(checked.len() >= 8, "only {} certified loops:\n{}", checked.len(), checked.join("\n"));
}
