//! The order-n grid engine against independent references: the radial
//! (Hankel/Bessel Nyström) reduction of rotation-invariant plants, the
//! quadrature engine (a different discretisation: exact mixture, no
//! lattice) on sheared, contracting and 3-D plants, closed forms for the
//! rearranged CDF at d = 0, and the CLI's refusals.
#![allow(clippy::needless_range_loop)]

mod common;
use common::{etde, plant, radial_oracle, rot};
use etde::engine::vector::VectorRequest;
use etde::engine::vector::{evolve_grid, evolve_quadrature, GridParams, QuadratureParams};
use etde::engine::Schedule;
use etde::par::Par;
use etde::progress::Progress;

#[test]
fn grid_matches_the_radial_reduction_of_rotation_invariant_plants() {
    for (a, theta, s2, s) in [(1.3f64, 0.7f64, 1.0f64, 0.45f64), (0.8, 2.1, 0.6, 0.9), (-1.1, 0.3, 1.4, 0.2)]
    {
        let th = [1.0, 1.3, 0.9, 1.6, 1.2, 1.4];
        let p = plant(2, &rot(a, theta), &[s2, 0.0, 0.0, s2], None);
        let r = evolve_grid(
            &VectorRequest::new(&p, Schedule::Thresholds(<[f64]>::to_vec(&th)), s),
            &GridParams::for_order(2),
            Par::Rayon,
            &Progress::off(),
        )
        .unwrap();
        let (po, to) = radial_oracle(a, s2, &th, s);
        let worst = (0..th.len()).map(|d| (r.p_event[d] - po[d]).abs()).fold(0.0, f64::max);
        let worst_t = (0..=th.len()).map(|d| (r.cov_trace[d] / to[d] - 1.0).abs()).fold(0.0, f64::max);
        eprintln!("a = {a}: grid vs radial reduction: p_event {worst:.1e}, tr Cov {worst_t:.1e} relative");
        for d in 0..th.len() {
            let err = (r.p_event[d] - po[d]).abs();
            assert!(err < 1e-12, "a = {a}, d = {}: {} vs {} ({err:e})", d + 1, r.p_event[d], po[d]);
            assert!(r.p_event_error[d] < 1e-9, "estimate {:e}", r.p_event_error[d]);
        }
        for d in 0..=th.len() {
            let rel = (r.cov_trace[d] / to[d] - 1.0).abs();
            assert!(rel < 1e-12, "a = {a}, d = {d}: {} vs {} ({rel:e})", r.cov_trace[d], to[d]);
        }
    }
}

/// `|grid − quadrature| ≤ both estimates (+ slack)`, and each below `tol`.
fn agree(
    g: &etde::engine::vector::VectorEvolution,
    q: &etde::engine::vector::VectorEvolution,
    tol: f64,
    what: &str,
) {
    let wp = (0..g.p_event.len()).map(|d| (g.p_event[d] - q.p_event[d]).abs()).fold(0.0, f64::max);
    let we = g.p_event_error.iter().copied().fold(0.0, f64::max);
    let wt =
        (0..g.cov_trace.len()).map(|d| (g.cov_trace[d] / q.cov_trace[d] - 1.0).abs()).fold(0.0, f64::max);
    eprintln!(
        "{what}: grid vs quadrature: p_event {wp:.1e} (grid estimate ≤ {we:.1e}), tr Cov {wt:.1e} relative"
    );
    for d in 0..g.p_event.len() {
        let err = (g.p_event[d] - q.p_event[d]).abs();
        assert!(err < tol, "{what}, d = {}: {} vs {} ({err:e})", d + 1, g.p_event[d], q.p_event[d]);
        assert!(g.p_event_error[d] < tol, "{what}, d = {}: estimate {:e}", d + 1, g.p_event_error[d]);
        assert!(
            err <= g.p_event_error[d] + q.p_event_error[d] + 1e-15,
            "{what}, d = {}: error {err:e} > estimates {:e} + {:e}",
            d + 1,
            g.p_event_error[d],
            q.p_event_error[d]
        );
    }
    for d in 0..g.cov_trace.len() {
        let err = (g.cov_trace[d] - q.cov_trace[d]).abs();
        assert!(
            err < tol * q.cov_trace[d],
            "{what}, d = {d}: tr Cov {} vs {}",
            g.cov_trace[d],
            q.cov_trace[d]
        );
        assert!(
            err <= g.cov_trace_error[d] + q.cov_trace_error[d] + 1e-15 * q.cov_trace[d],
            "{what}, d = {d}: tr Cov error {err:e} > estimates {:e} + {:e}",
            g.cov_trace_error[d],
            q.cov_trace_error[d]
        );
        let cerr = (&g.covariance[d] - &q.covariance[d]).abs().max();
        assert!(cerr < tol * q.cov_trace[d], "{what}, d = {d}: Cov off by {cerr:e}");
    }
}

#[test]
fn grid_matches_quadrature_on_sheared_and_contracting_plants_at_1e_9() {
    type Case = (&'static str, [f64; 4], [f64; 4], Option<[f64; 4]>, f64, Vec<f64>);
    let cases: [Case; 3] = [
        // The guide's sheared example (`docs/guide/src/order-n.md`): complex eigenvalues, ρ > 1, non-normal, elliptic trigger.
        (
            "sheared",
            [1.1, 0.6, -0.3, 0.9],
            [1.0, 0.4, 0.4, 0.6],
            Some([1.0, 0.2, 0.2, 1.5]),
            0.5,
            vec![1.2, 1.0, 1.4, 1.1, 1.6, 1.3],
        ),
        // Contracting and non-normal: the frame shrinks, refits follow.
        (
            "contracting",
            [0.5, 0.3, -0.2, 0.6],
            [1.0, 0.0, 0.0, 1.0],
            None,
            0.7,
            vec![1.5, 1.2, 1.8, 1.8, 1.8, 1.8, 1.8, 1.8],
        ),
        // A Jordan block at ρ = 1 (a double integrator).
        ("jordan", [1.0, 1.0, 0.0, 1.0], [0.3, 0.1, 0.1, 0.5], None, 0.6, vec![1.0, 1.5, 2.0, 2.0]),
    ];
    for (what, a, q, w, s, th) in cases {
        let p = plant(2, &a, &q, w.as_ref().map(|w| &w[..]));
        let g = evolve_grid(
            &VectorRequest::new(&p, Schedule::Thresholds(<[f64]>::to_vec(&th)), s),
            &GridParams::for_order(2),
            Par::Rayon,
            &Progress::off(),
        )
        .unwrap();
        let r = evolve_quadrature(
            &VectorRequest::new(&p, Schedule::Thresholds(<[f64]>::to_vec(&th)), s),
            &QuadratureParams::default(),
            Par::Rayon,
            &Progress::off(),
        )
        .unwrap();
        agree(&g, &r, 1e-9, what);
        let info = g.grid.as_ref().unwrap();
        assert!(info.edge_mass.iter().all(|&m| m < 1e-13), "{what}: edge mass {:?}", info.edge_mass);
        if what == "contracting" {
            assert!(info.regrids > 0, "the contracting plant should refit its frame");
        }
    }
}

#[test]
fn grid_matches_quadrature_in_three_dimensions_at_1e_6() {
    let p = plant(
        3,
        &[0.9, 0.5, 0.0, -0.4, 0.8, 0.3, 0.1, 0.0, 1.05],
        &[1.0, 0.2, 0.0, 0.2, 0.8, 0.1, 0.0, 0.1, 0.7],
        None,
    );
    let th = [1.6, 1.4, 2.0];
    let g = evolve_grid(
        &VectorRequest::new(&p, Schedule::Thresholds(<[f64]>::to_vec(&th)), 0.6),
        &GridParams::for_order(3),
        Par::Rayon,
        &Progress::off(),
    )
    .unwrap();
    let r = evolve_quadrature(
        &VectorRequest::new(&p, Schedule::Thresholds(<[f64]>::to_vec(&th)), 0.6),
        &QuadratureParams::default(),
        Par::Rayon,
        &Progress::off(),
    )
    .unwrap();
    agree(&g, &r, 1e-6, "3-D");
}

#[test]
fn grid_thresholds_hit_targets_and_match_quadrature() {
    let p = plant(2, &rot(1.2, 0.4), &[1.0, 0.3, 0.3, 0.8], Some(&[1.0, 0.0, 0.0, 2.0]));
    let targets = [0.7, 0.75, 0.8, 0.8, 0.8];
    let g = evolve_grid(
        &VectorRequest::new(&p, Schedule::Targets(<[f64]>::to_vec(&targets)), 0.8),
        &GridParams::for_order(2),
        Par::Rayon,
        &Progress::off(),
    )
    .unwrap();
    let r = evolve_quadrature(
        &VectorRequest::new(&p, Schedule::Targets(<[f64]>::to_vec(&targets)), 0.8),
        &QuadratureParams::default(),
        Par::Rayon,
        &Progress::off(),
    )
    .unwrap();
    for d in 0..targets.len() {
        assert!((g.p_event[d] - targets[d]).abs() < 1e-12, "d = {}: {}", d + 1, g.p_event[d]);
        let err = (g.thresholds[d] - r.thresholds[d]).abs();
        assert!(err < 1e-10, "d = {}: Δ {} vs {}", d + 1, g.thresholds[d], r.thresholds[d]);
        assert!(err <= g.threshold_error[d] + r.threshold_error[d] + 1e-13, "Δ estimate");
    }
}

#[test]
fn grid_majorize_writes_rearranged_cdfs_in_two_and_three_dimensions() {
    let t = tempfile::tempdir().unwrap();
    // Isotropic at d = 0: F*_0 = F_0 is the χ² CDF; later rows majorize the
    // plain radial CDFs.
    let jobs = [
        (
            "j2.toml",
            "[system]\nA = [[1.1, 0.6], [-0.3, 0.9]]\nnoise_cov = [[0.8, 0.0], [0.0, 0.8]]\n",
            2usize,
        ),
        (
            "j3.toml",
            "[system]\nA = [[0.9, 0.5, 0.0], [-0.4, 0.8, 0.3], [0.1, 0.0, 1.05]]\n\
             noise_cov = [[0.8, 0.0, 0.0], [0.0, 0.8, 0.0], [0.0, 0.0, 0.8]]\n",
            3,
        ),
    ];
    for (name, sys, n) in jobs {
        let job = format!(
            "{sys}[network]\npersistence = 1.0\nbusy = 0.5\n[thresholds]\nvalues = [1.2, 1.0, 1.4]\n\
             [numerics]\nmethod = \"grid\"\n"
        );
        std::fs::write(t.path().join(name), job).unwrap();
        let out = name.replace("toml", "h5");
        let (code, _, err) = etde(t.path(), &["majorize", "-q", name, "-o", &out]);
        assert_eq!(code, 0, "{err}");
        let f = hdf5::File::open(t.path().join(&out)).unwrap();
        let get = |p: &str| -> Vec<f64> { f.dataset(p).unwrap().read_raw().unwrap() };
        assert_eq!(get("majorization/delays"), vec![0.0, 1.0, 2.0, 3.0]);
        let (radius, cdf, cdf_err, ball) = (
            get("majorization/radius"),
            get("majorization/cdf"),
            get("majorization/cdf_error_estimate"),
            get("majorization/cdf_ball"),
        );
        let nr = radius.len() / 4;
        let row = |v: &[f64], d: usize| v[d * nr..(d + 1) * nr].to_vec();
        let (r, c0, e0) = (row(&radius, 0), row(&cdf, 0), row(&cdf_err, 0));
        for k in 0..r.len() {
            let z = r[k] * r[k] / 1.6;
            let exact = if n == 2 {
                1.0 - (-z).exp()
            } else {
                // χ²₃ CDF of |x|²/0.8 at r²/0.8.
                let x = r[k] / 0.8f64.sqrt();
                libm::erf(x / std::f64::consts::SQRT_2)
                    - (2.0 / std::f64::consts::PI).sqrt() * x * (-x * x / 2.0).exp()
            };
            assert!((c0[k] - exact).abs() < 2e-3, "n = {n}, r = {}: {} vs {exact}", r[k], c0[k]);
            assert!(
                (c0[k] - exact).abs() <= 10.0 * e0[k] + 1e-5,
                "n = {n}, r = {}: {} vs {exact}, estimate {:e}",
                r[k],
                c0[k],
                e0[k]
            );
        }
        for d in 1..=3 {
            let (plain, rearr, err) = (row(&ball, d), row(&cdf, d), row(&cdf_err, d));
            for k in 0..plain.len() {
                assert!(rearr[k] >= plain[k] - 10.0 * err[k] - 1e-5, "n = {n}, d = {d}, k = {k}");
                if k > 0 {
                    assert!(rearr[k] >= rearr[k - 1]);
                }
            }
        }
        let shape: Vec<u64> = f.dataset("evolution/grid_shape").unwrap().read_raw().unwrap();
        assert_eq!(shape.len(), n);
        let edge = get("evolution/mass_outside_grid_estimate");
        assert!(edge.iter().all(|&m| m < 1e-12), "{edge:?}");
    }
}

#[test]
fn grid_refuses_singular_a_and_other_orders_naming_the_key() {
    let t = tempfile::tempdir().unwrap();
    for (name, sys, key) in [
        ("sing.toml", "A = [[0.5, 0.25], [1.0, 0.5]]\nnoise_cov = [[1.0, 0.0], [0.0, 1.0]]", "system.A"),
        (
            "four.toml",
            "A = [[0.5, 0, 0, 0], [0, 0.5, 0, 0], [0, 0, 0.5, 0], [0, 0, 0, 0.5]]\n\
             noise_cov = [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]",
            "numerics.method",
        ),
    ] {
        let job = format!(
            "[system]\n{sys}\n[network]\ndelivery = 0.5\n[thresholds]\nvalues = [1.0]\ndelays = 3\n[numerics]\nmethod = \"grid\"\n"
        );
        std::fs::write(t.path().join(name), job).unwrap();
        let (code, _, err) = etde(t.path(), &["evolve", name, "-o", "x.h5"]);
        assert_eq!(code, 2, "{name}: {err}");
        assert!(err.contains(key), "{name}: {err}");
        assert!(!t.path().join("x.h5").exists());
    }
}
