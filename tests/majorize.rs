//! Majorization, stability verdicts and the region, against closed forms
//! and constructed cases.
#![allow(clippy::needless_range_loop)]

use etde::engine::markov::idle_distribution;
use etde::engine::scalar::{Density1, EvolutionParams};
use etde::model::certificate::{ThresholdBound, WorstContention};
use etde::model::majorization::{majorize_density, MajorizeParams};
use etde::model::network::NetworkModel;
use etde::model::region;
use etde::model::stability::{report, StabilityInput, Verdict};
use etde_kernels::{normal, Grid1};
use std::path::Path;
use std::process::Command;

#[test]
fn majorization_holds_on_the_papers_example_with_valid_cdfs() {
    let out = etde::commands::majorize_from_text(etde::config::MAJORIZE_EXAMPLE).unwrap();
    let rows = &out.rows[0];
    assert_eq!(rows.len(), 6, "d = 0..5");
    for (d, r) in rows.iter().enumerate() {
        assert!(r.holds, "d = {d}: margin {:e}", r.margin);
        assert!(!r.rearranged_numerically, "d = {d}: the example's densities are symmetric and unimodal");
        for c in [&r.cdf, &r.cdf_bound] {
            assert!(c.iter().all(|v| (0.0..=1.0).contains(v)));
            for w in c.windows(2) {
                assert!(w[1] >= w[0] - 1e-15, "d = {d}: CDF not monotone");
            }
        }
        assert!(r.cdf[0].abs() < 1e-15 && (r.cdf.last().unwrap() - 1.0).abs() < 1e-8);
        // Strictly inside for d ≥ 1: the cut concentrates mass.
        if d >= 1 {
            let mid = r.radius.len() / 6;
            assert!(r.cdf[mid] - r.cdf_bound[mid] > 1e-3, "d = {d}");
        }
        assert!(out.cdf_error[0][d] < 1e-12);
    }
    // d = 0: the density is its own bound.
    assert!(rows[0].margin.abs() < 1e-14);
}

fn gaussian_density(var: f64) -> Density1 {
    let grid = Grid1::with_half_width(512, 12.0 * var.sqrt()).unwrap();
    let values = grid.points().iter().map(|&x| normal::pdf(x, var)).collect();
    Density1::new(grid, values, 0.0, var, normal::band_limit(var, 1e-18))
}

#[test]
fn a_wider_density_is_detected_as_not_majorizing() {
    // N(0, 1.3) is more spread out than N(0, 1): F < F̂ everywhere.
    let den = gaussian_density(1.3);
    let r = majorize_density(&den, 1.0, &MajorizeParams::default(), 1e-12).unwrap();
    assert!(!r.holds);
    assert!(r.margin < -0.01, "{}", r.margin);
    // And the narrower one majorizes.
    let den = gaussian_density(0.7);
    let r = majorize_density(&den, 1.0, &MajorizeParams::default(), 1e-12).unwrap();
    assert!(r.holds && r.margin > -1e-14);
}

#[test]
fn a_bimodal_density_is_rearranged_and_compared() {
    // Two bumps at ±2: not symmetric decreasing, so the rearrangement is used;
    // F* of the rearranged density beats the plain radial CDF near 0.
    let grid = Grid1::with_half_width(1024, 16.0).unwrap();
    let values: Vec<f64> = grid
        .points()
        .iter()
        .map(|&x| 0.5 * normal::pdf(x - 2.0, 0.25) + 0.5 * normal::pdf(x + 2.0, 0.25))
        .collect();
    let den = Density1::new(grid, values, 0.0, 4.25, normal::band_limit(0.25, 1e-18));
    let r = majorize_density(&den, 4.25, &MajorizeParams::default(), 1e-3).unwrap();
    assert!(r.rearranged_numerically);
    // The top level set of measure 2r takes r around each peak (height
    // 0.5·N(0; 0.25)): F*(r) ≈ 2r · 0.5 · N(0; 0.25) for small r, where the
    // plain radial CDF is ~0.
    let k = 3;
    let small = r.radius[k];
    let approx = small * normal::pdf(0.0, 0.25);
    assert!((r.cdf[k] - approx).abs() < 0.05 * approx, "{} vs {approx}", r.cdf[k]);
    assert!((r.cdf.last().unwrap() - 1.0).abs() < 1e-6);
}

fn stability_for(p: f64, s: f64, rho: f64) -> etde::model::stability::StabilityReport {
    let d = 40;
    let p_event = vec![p; d];
    let idle = idle_distribution(&p_event, s);
    let mut bound = vec![1.0; d + 1];
    for k in 1..=d {
        bound[k] = rho * rho * bound[k - 1] + 1.0;
    }
    report(&StabilityInput {
        deliveries: &[],
        rho,
        noise_trace: 1.0,
        p_event: &p_event,
        delivery: s,
        variance_predicted: &bound.iter().map(|b| 0.9 * b).collect::<Vec<_>>(),
        variance_bound: &bound,
        idle: &idle,
        constant_policy: Some(p),
        busy: Some(0.3),
        limit: None,
        worst: WorstContention::fixed(s),
        bound: ThresholdBound::Bounded,
        plant: etde::model::stability::PlantBound::scalar(rho, 1.0, &[1.0]),
    })
}

#[test]
fn theorem_verdicts_on_either_side_of_their_boundaries() {
    let rho: f64 = 1.5;
    let s = 0.9;
    // Theorem 1: 1 − p s < 1/(1 + ρ²) ⇔ p > (1 − 1/(1+ρ²))/s.
    let p1 = (1.0 - 1.0 / (1.0 + rho * rho)) / s;
    let above = stability_for(p1 + 1e-6, s, rho);
    let below = stability_for(p1 - 1e-6, s, rho);
    assert!(above.theorem1_holds && above.theorem1_holds_for_all_d);
    assert!(!below.theorem1_holds);
    assert!(above.reliability > above.reliability_bound, "the Remark");
    // Theorem 2: (1 − p s) ρ² < 1 ⇔ p > (1 − 1/ρ²)/s.
    let p2 = (1.0 - 1.0 / (rho * rho)) / s;
    let ok = stability_for(p2 + 1e-6, s, rho);
    let bad = stability_for(p2 - 1e-6, s, rho);
    assert_eq!(ok.theorem2.map(|t| t.1), Some(true));
    assert_eq!(bad.theorem2.map(|t| t.1), Some(false));
    assert_eq!(ok.verdict, Verdict::Stable);
    assert!(ok.variance_bound.total().is_some());
    assert!(bad.variance_bound.total().is_none(), "the bound's sum diverges past Theorem 2's boundary");
    assert_ne!(bad.verdict, Verdict::Stable);
}

#[test]
fn region_points_match_closed_forms() {
    // R = 1: s = pα (1 − pγ pα)^{M−1}. R = 2: s = 1 − (1 − pα q1)(1 − pα q2),
    // q1 = (1 − pγ pα)^{M−1}, q2 = (1 − pγ pα (1 − pα q1))^{M−1}.
    for &(pg, pa, m) in &[(0.8, 0.4, 5usize), (0.3, 0.9, 3), (1.0, 0.2, 10)] {
        let (s, rel, busy) = region::point(pg, pa, m, 1, NetworkModel::Bianchi);
        let want = pa * (1.0 - pg * pa).powi(m as i32 - 1);
        assert!((s - want).abs() < 1e-15 && (rel - pg * want).abs() < 1e-15);
        assert!((busy - (1.0 - want / pa)).abs() < 1e-15);
        let (s2, _, _) = region::point(pg, pa, m, 2, NetworkModel::Bianchi);
        let q1 = (1.0 - pg * pa).powi(m as i32 - 1);
        let q2 = (1.0 - pg * pa * (1.0 - pa * q1)).powi(m as i32 - 1);
        assert!((s2 - (1.0 - (1.0 - pa * q1) * (1.0 - pa * q2))).abs() < 1e-15);
    }
    // The paper's design point on the default grid's model: 0.7056.
    let (_, rel, _) = region::point(0.8, 0.4, 5, 10, NetworkModel::Bianchi);
    assert_eq!(format!("{rel:.4}"), "0.7056");
    // The sweep agrees with the point formula and with Theorem 2.
    let pb = region::RegionProblem {
        p_event: vec![0.2, 0.8],
        persistence: vec![0.1, 0.4, 0.9],
        nodes: 5,
        attempts: 10,
        model: NetworkModel::Bianchi,
        rho: vec![1.5, 2.0],
        coupled: None,
    };
    let r = region::sweep(&pb, etde::par::Par::Seq, &etde::progress::Progress::off()).unwrap();
    for i in 0..2 {
        for j in 0..3 {
            let (s, rel, _) = region::point(pb.p_event[i], pb.persistence[j], 5, 10, NetworkModel::Bianchi);
            assert!((r.reliability[i * 3 + j] - rel).abs() < 1e-15);
            for k in 0..2 {
                let st = (1.0 - pb.p_event[i] * s) * pb.rho[k] * pb.rho[k] < 1.0;
                assert_eq!(r.stable[k][i * 3 + j] == 1, st);
            }
        }
    }
    let _ = EvolutionParams::default();
}

#[test]
fn commands_draw_png_and_svg() {
    let dir = tempfile::tempdir().unwrap();
    for (cmd, stem) in [
        ("majorize", "majorize_example_cdf"),
        ("region", "region_example_region"),
        ("thresholds", "threshold_example_thresholds"),
        ("evolve", "majorization_example_densities"),
        ("simulate", "simulate_example_simulation"),
    ] {
        let o = Command::new(env!("CARGO_BIN_EXE_etde"))
            .args([cmd, "--plot", "-q"])
            .current_dir(dir.path())
            .output()
            .unwrap();
        assert!(o.status.success(), "{cmd}: {}", String::from_utf8_lossy(&o.stderr));
        let png = std::fs::read(dir.path().join(format!("{stem}.png"))).unwrap();
        assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n", "{cmd}");
        let svg = std::fs::read_to_string(dir.path().join(format!("{stem}.svg"))).unwrap();
        assert!(svg.contains("<svg") && svg.contains("</svg>"), "{cmd}");
    }
    let leftovers: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().contains("tmp"))
        .collect();
    assert!(leftovers.is_empty());
    let _ = Path::new(".");
}

#[test]
fn stability_is_reported_in_the_outputs() {
    let dir = tempfile::tempdir().unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_etde"))
        .args(["thresholds"])
        .current_dir(dir.path())
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&o.stdout);
    // The paper's design: certified in the real network, and Theorem 1 holds in its model.
    assert!(
        stdout.contains("stability: certified in the real network (worst-contention ratio r < 1)"),
        "{stdout}"
    );
    assert!(stdout.contains("paper's model: stable: sufficient condition holds"), "{stdout}");
    let f = hdf5::File::open(dir.path().join("threshold_example.h5")).unwrap();
    let g = f.group("stability").unwrap();
    let attr = |name: &str| -> String {
        let v: hdf5::types::VarLenUnicode = g.attr(name).unwrap().read_scalar().unwrap();
        v.as_str().to_string()
    };
    assert!(attr("verdict").starts_with("certified in the real network"), "{}", attr("verdict"));
    assert_eq!(attr("model_verdict"), "stable: sufficient condition holds");
    assert_eq!(attr("certificate"), "certified");
    let t2: Vec<u8> = f.dataset("stability/theorem2_holds").unwrap().read_raw().unwrap();
    assert_eq!(t2, vec![1]);
    let o =
        Command::new(env!("CARGO_BIN_EXE_etde")).args(["evolve"]).current_dir(dir.path()).output().unwrap();
    let stdout = String::from_utf8_lossy(&o.stdout);
    // The majorization example (A = 2, s = 0.4) is not stable: its variance
    // diverges, and with independent deliveries (1 − 0.4)·4 ≥ 1 proves it.
    assert!(
        stdout.contains(
            "stability: unstable (proved for the job's channel, each event delivered independently with \
             s = 0.400000: (1 - s) rho^2 = 2.400000 >= 1)"
        ) && stdout.contains("paper's model: unstable: variance diverges")
            && stdout.contains("diverges (terms d <= D"),
        "{stdout}"
    );
    let f = hdf5::File::open(dir.path().join("majorization_example.h5")).unwrap();
    assert!(f.dataset("stability/variance_bound_sum_diverges").is_ok());
}
