//! Remote estimation (a constant threshold k on the predicted error, the
//! estimator resetting the error on delivery) against the independent
//! renewal oracle of `tests/remote_oracle` (Fredholm equations solved by
//! Gauss–Legendre Nyström, and a free-evolution series for |a| > 1 and large
//! k; see that module's documentation for the equations and provenance).
//!
//! * Oracle self-tests: quadrature and LU, a = 0 closed forms, Nyström
//!   convergence, folding (symmetry), Wald's identity, P = a² L + σ² M, the
//!   series against Nyström where both apply, k-derivatives against finite
//!   differences, a Monte Carlo with its standard error, root and optimum.
//! * The existing engine (`evolve`, `[thresholds] values = [k]`, `delays =
//!   "auto"`): π(I,0) = 1/M(0), the event rate Σ π(I,d−1) p_γ,d = 1/(s M(0)),
//!   and the pre-update variance Σ π(I,d) Var φ_d = P(0)/M(0), also through
//!   the binary's HDF5.
//! * `[policy] kind = "rate"`, `/markov/distortion_after_update` and `etde
//!   design` over `thresholds.constant` against the oracle's root and
//!   Lagrangian optimum.
mod remote_oracle;

use remote_oracle::*;

const SIGMA2: f64 = 1.0;

fn src(a: f64, s: f64) -> Source {
    Source { a, var: SIGMA2, delivery: s }
}

fn std_pdf(z: f64) -> f64 {
    (-0.5 * z * z).exp() / (2.0 * std::f64::consts::PI).sqrt()
}

// ───────────────────────────── oracle self-tests ─────────────────────────────

#[test]
fn gauss_legendre_rule_is_exact_for_polynomials_and_matches_the_five_point_closed_form() {
    for n in [1, 2, 5, 12, 16, 24, 48] {
        let (x, w) = gauss_legendre(n);
        for m in 0..n {
            // ∫_{−1}^{1} x^{2m} = 2/(2m + 1), exact for degree ≤ 2n − 1.
            let q: f64 = x.iter().zip(&w).map(|(x, w)| w * x.powi(2 * m as i32)).sum();
            let exact = 2.0 / (2 * m + 1) as f64;
            assert!((q - exact).abs() < 4e-15, "n = {n}, m = {m}: {q} vs {exact}");
        }
        assert!(x.windows(2).all(|p| p[0] < p[1]), "n = {n}: nodes not increasing");
    }
    // n = 5: 0, ±(1/3)√(5 ∓ 2√(10/7)); weights 128/225, (322 ± 13√70)/900.
    let (x, w) = gauss_legendre(5);
    let r = (10.0f64 / 7.0).sqrt();
    let xs = [-(5.0 + 2.0 * r).sqrt() / 3.0, -(5.0 - 2.0 * r).sqrt() / 3.0, 0.0];
    let ws = [(322.0 - 13.0 * 70f64.sqrt()) / 900.0, (322.0 + 13.0 * 70f64.sqrt()) / 900.0, 128.0 / 225.0];
    for i in 0..3 {
        assert!((x[i] - xs[i]).abs() < 1e-15 && (w[i] - ws[i]).abs() < 1e-15, "node {i}");
    }
}

#[test]
fn lu_with_partial_pivoting_solves_a_system_with_a_zero_leading_pivot() {
    let n = 40;
    let mut rng = Rng::new(3);
    let mut a: Vec<f64> = (0..n * n).map(|_| rng.uniform() - 0.5).collect();
    a[0] = 0.0; // no pivoting would divide by zero
    let x: Vec<f64> = (0..n).map(|i| (i as f64 * 0.37).sin()).collect();
    let b: Vec<f64> = (0..n).map(|i| (0..n).map(|j| a[i * n + j] * x[j]).sum()).collect();
    let got = Lu::new(a, n).solve(&b);
    let err = got.iter().zip(&x).map(|(g, x)| (g - x).abs()).fold(0.0, f64::max);
    assert!(err < 1e-12, "{err:e}");
}

/// a = 0: the error before the update is w every period, so p = P(|w| ≥ k),
/// M(0) = 1/(s p), the event rate p, D_post = σ² [1 − s (p + 2 z φ(z))]
/// (z = k/σ; the post-update error is w unless delivered), D_pre = σ².
#[test]
fn a_zero_matches_the_closed_forms() {
    let mut worst: f64 = 0.0;
    for s in [1.0, 0.7, 0.2] {
        for k in [0.3, 1.0, 2.5, 4.0] {
            let src = src(0.0, s);
            let r = renewal(&src, k, QUAD);
            let z = k / SIGMA2.sqrt();
            let p = libm::erfc(z / 2f64.sqrt());
            let post = SIGMA2 * (1.0 - s * (p + 2.0 * z * std_pdf(z)));
            for (got, want, what) in [
                (r.event_rate(&src), p, "event rate"),
                (r.delivery_rate(), s * p, "delivery rate"),
                (r.d_post(), post, "D_post"),
                (r.d_pre(), SIGMA2, "D_pre"),
            ] {
                // I − K has the eigenvalue s p: rounding costs ε/(s p) relative.
                let tol = 1e-13 + 4.0 * f64::EPSILON / (s * p);
                let e = rel(got, want);
                worst = worst.max(e);
                assert!(e < tol, "s = {s}, k = {k}: {what} {got:e} vs {want:e} ({e:e})");
            }
        }
    }
    // The erfc closed form itself against known digits: P(|w| > 1), P(|w| > 2).
    assert!((libm::erfc(1.0 / 2f64.sqrt()) - 0.317_310_507_862_914_1).abs() < 1e-16);
    assert!((libm::erfc(2.0 / 2f64.sqrt()) - 0.045_500_263_896_358_4).abs() < 1e-16);
    eprintln!("a = 0 closed forms: max relative difference {worst:.1e}");
}

/// Successive node counts per panel agree to < 1e-13, and the default rule
/// [`QUAD`] is within 5e-14 of the converged value.
#[test]
fn nystrom_converges_to_1e_13() {
    for (a, s, k) in [
        (1.0, 1.0, 1.0),
        (1.0, 1.0, 9.0),
        (1.2, 0.7, 2.0),
        (0.5, 0.7, 1.0),
        (1.0, 0.7, 2.0),
        (-1.5, 0.8, 3.0),
    ] {
        let src = src(a, s);
        let (conv, change, history) = converged(&src, k, 1e-13);
        let q = renewal(&src, k, QUAD);
        let d = rel(q.m0, conv.m0).max(rel(q.l0, conv.l0)).max(rel(q.p0, conv.p0));
        eprintln!("a = {a}, s = {s}, k = {k}: history {history:?}; QUAD vs converged {d:.1e}");
        assert!(change < 1e-13);
        assert!(d < 5e-14, "a = {a}, s = {s}, k = {k}: {d:e}");
        // Coarse rules are measurably worse: the test can see an unconverged rule.
        let coarse = renewal(&src, k, Quad { nodes: 3, width: 2.0, fold: true });
        assert!(rel(coarse.l0, conv.l0) > 1e-8, "a = {a}: 3 nodes per 2σ should not be converged");
    }
}

/// Folding onto [0, Y] (kernel φ(y − a e) + φ(y + a e)) equals the unfolded
/// solve on [−Y, Y]; the unfolded solution is even; a and −a agree.
#[test]
fn folding_and_sign_of_a_are_symmetries() {
    for (a, s, k) in [(1.0, 1.0, 1.5), (1.2, 0.7, 2.0), (0.5, 0.4, 1.0)] {
        let folded = renewal(&src(a, s), k, QUAD);
        let q = Quad { fold: false, ..QUAD };
        for sign in [1.0, -1.0] {
            let full = renewal(&src(sign * a, s), k, q);
            assert!(full.asymmetry < 1e-13, "a = {a}: asymmetry {:e}", full.asymmetry);
            for (x, y, what) in
                [(full.m0, folded.m0, "M"), (full.l0, folded.l0, "L"), (full.p0, folded.p0, "P")]
            {
                assert!(rel(x, y) < 1e-13, "a = {}, s = {s}: {what} {x} vs {y}", sign * a);
            }
        }
    }
}

/// C(0) = 1/s (Wald), and P(0) = a² L(0) + σ² M(0), each from its own
/// right-hand side.
#[test]
fn wald_identity_and_pre_post_relation_hold() {
    for (a, s, k) in [(1.0, 1.0, 1.0), (1.2, 0.7, 2.0), (0.5, 0.3, 1.0), (1.0, 0.7, 3.0), (2.0, 0.8, 1.0)] {
        let src = src(a, s);
        let r = renewal(&src, k, QUAD);
        assert!((r.c0 * s - 1.0).abs() < 1e-12, "a = {a}, s = {s}: C(0) s = {}", r.c0 * s);
        let p = a * a * r.l0 + SIGMA2 * r.m0;
        assert!(rel(r.p0, p) < 1e-13, "a = {a}, s = {s}: P {} vs {p}", r.p0);
    }
}

/// For |a| > 1 and (|a| − 1) k ≥ 10σ two different methods (Nyström on
/// the real line with the far field, and the free-evolution series) agree.
#[test]
fn series_and_nystrom_agree_where_both_apply() {
    for (a, s, k) in [(1.2, 0.7, 51.0), (1.2, 1.0, 51.0), (-1.5, 0.8, 20.0), (2.0, 0.8, 10.0)] {
        let src = src(a, s);
        let ny = renewal(&src, k, Quad { nodes: 12, ..QUAD });
        let se = series(&src, k);
        for (x, y, what) in [
            (se.m0, ny.m0, "M"),
            (se.l0, ny.l0, "L"),
            (se.p0, ny.p0, "P"),
            (se.dm0, ny.dm0, "dM/dk"),
            (se.dl0, ny.dl0, "dL/dk"),
        ] {
            assert!(rel(x, y) < 2e-14, "a = {a}, s = {s}, k = {k}: {what} series {x:e} vs Nyström {y:e}");
        }
    }
}

#[test]
fn k_derivatives_match_finite_differences() {
    for (a, s, k) in [(1.0, 1.0, 1.0), (1.2, 0.7, 2.0), (0.5, 0.7, 1.0), (1.2, 0.7, 80.0)] {
        let src = src(a, s);
        let h = 1e-4 * k;
        let (r, p, m) = (figures(&src, k), figures(&src, k + h), figures(&src, k - h));
        let fd_m = (p.m0 - m.m0) / (2.0 * h);
        let fd_l = (p.l0 - m.l0) / (2.0 * h);
        assert!(rel(r.dm0, fd_m) < 1e-7, "a = {a}: dM {} vs {fd_m}", r.dm0);
        assert!(rel(r.dl0, fd_l) < 1e-7, "a = {a}: dL {} vs {fd_l}", r.dl0);
    }
}

/// The chain simulated directly (different code, no quadrature): over 2·10⁵
/// renewal cycles each figure is within 4.5 standard errors (regenerative
/// ratio estimator) of the oracle, and the standard error (below 0.4 %) is
/// small enough to see a 2 % error.
#[test]
fn monte_carlo_agrees_with_the_oracle_within_its_standard_error() {
    let src = src(1.2, 0.7);
    let k = 2.0;
    let r = renewal(&src, k, QUAD);
    let mc = monte_carlo(&src, k, 200_000, 20261215);
    let want = [r.event_rate(&src), r.delivery_rate(), r.d_post(), r.d_pre()];
    for (i, (m, w)) in mc.iter().zip(want).enumerate() {
        let z = (m.value - w) / m.se;
        eprintln!("figure {i}: MC {:.6} ± {:.1e}, oracle {w:.6}, z = {z:.2}", m.value, m.se);
        assert!(z.abs() < 4.5, "figure {i}: z = {z}");
        assert!(m.se < 0.004 * w, "figure {i}: standard error {} too large to test", m.se);
    }
}

/// The free-evolution series where the Done-when's smallest rate puts the
/// threshold (a = 1.2, s = 0.7, rate 0.01: k ≈ 1.38e11), against the
/// simulated chain over 2·10⁴ cycles (about 3·10⁶ periods).
#[test]
fn monte_carlo_agrees_with_the_series_at_a_huge_threshold() {
    let src = src(1.2, 0.7);
    let k = threshold_for_rate(&src, 0.01, RateOf::Events);
    assert!(series_applies(&src, k) && k > 1e11, "k = {k:e}");
    let r = figures(&src, k);
    let mc = monte_carlo(&src, k, 20_000, 7);
    let want = [r.event_rate(&src), r.delivery_rate(), r.d_post(), r.d_pre()];
    for (i, (m, w)) in mc.iter().zip(want).enumerate() {
        let z = (m.value - w) / m.se;
        eprintln!("figure {i}: MC {:.6e} ± {:.1e}, oracle {w:.6e}, z = {z:.2}", m.value, m.se);
        assert!(z.abs() < 4.5, "figure {i}: z = {z}");
        assert!(m.se < 0.05 * w, "figure {i}: standard error {} too large to test", m.se);
    }
}

#[test]
fn threshold_for_rate_hits_the_rate_and_the_lagrangian_optimum_is_a_minimum() {
    for (a, s, of) in [(1.0, 1.0, RateOf::Events), (1.2, 0.7, RateOf::Events), (0.5, 0.7, RateOf::Deliveries)]
    {
        let src = src(a, s);
        for alpha in [0.05, 0.5] {
            let k = threshold_for_rate(&src, alpha, of);
            let got = figures(&src, k).rate(&src, of);
            assert!(rel(got, alpha) < 1e-14, "a = {a}: rate {got} at k = {k} for {alpha}");
        }
    }
    let src = src(1.0, 1.0);
    for lambda in [0.5, 2.0, 10.0] {
        let k = lagrangian_optimum(&src, lambda, Distortion::Post, RateOf::Events);
        let j = |k: f64| objective(&src, k, lambda, Distortion::Post, RateOf::Events);
        let g = golden(j, 0.5 * k, 2.0 * k, 1e-9 * k);
        assert!(rel(g, k) < 1e-6, "λ = {lambda}: golden {g} vs derivative root {k}");
        for f in [0.999, 1.001] {
            assert!(j(k * f) > j(k), "λ = {lambda}: not a minimum at {k}");
        }
        // Pre-update distortion with a = 1 has the same optimum (D_pre = D_post + σ²).
        let kp = lagrangian_optimum(&src, lambda, Distortion::Pre, RateOf::Events);
        assert!(rel(kp, k) < 1e-13);
    }
}

// ───────────────────── the existing engine at a constant threshold ─────────────────────

fn evolve_job(a: f64, s: f64, k: f64) -> String {
    format!(
        "[system]\nA = {a:?}\nnoise_cov = {SIGMA2:?}\n[network]\ndelivery = {s:?}\n\
         [thresholds]\nvalues = [{k:?}]\ndelays = \"auto\"\n"
    )
}

/// `etde evolve` with `values = [k]` against the oracle: π(I,0) = 1/M(0),
/// the long-run event rate Σ_{d≥1} π(I,d−1) p_γ,d (the states beyond D
/// continued with p_γ,D) = 1/(s M(0)), and the pre-update variance
/// `expected_variance` = P(0)/M(0); each to 1e-11 relative and within the
/// engine's own error estimate plus the oracle's 1e-13.
#[test]
fn evolve_at_a_constant_threshold_matches_the_renewal_oracle() {
    let cases = [
        (1.0, 1.0, 0.1),
        (1.0, 1.0, 1.0),
        (1.0, 1.0, 4.0),
        (1.0, 1.0, 9.0),
        (1.2, 0.7, 0.15),
        (1.2, 0.7, 2.0),
        (1.2, 0.7, 9.0),
        (1.2, 1.0, 3.0),
        (0.5, 1.0, 1.0),
        (0.5, 0.7, 1.0),
        (0.5, 0.7, 3.0),
        (1.0, 0.7, 2.0),
        (-1.5, 0.8, 3.0),
        (0.9, 0.3, 2.0),
    ];
    let mut worst = [0.0f64; 3];
    for (a, s, k) in cases {
        let src = src(a, s);
        let r = figures(&src, k);
        let out = etde::commands::evolve_from_text(&evolve_job(a, s, k)).unwrap();
        let lp = &out.loops[0];
        let pi = &lp.idle.pi_idle;
        let p = &lp.result.p_event;
        let dd = p.len();
        let pi0 = pi[0];
        let events: f64 =
            (1..=dd).map(|d| pi[d - 1] * p[d - 1]).sum::<f64>() + (pi[dd] + lp.idle.tail_mass) * p[dd - 1];
        let ev = lp.horizon.expected_variance.expect("expected variance");
        let checks = [
            ("pi(I,0)", pi0, r.delivery_rate(), lp.reliability_error),
            ("event rate", events, r.event_rate(&src), lp.reliability_error / s),
            ("pre-update variance", ev.value, r.d_pre(), ev.error + 1e-12 * ev.value),
        ];
        for (i, (what, got, want, est)) in checks.into_iter().enumerate() {
            let e = rel(got, want);
            worst[i] = worst[i].max(e);
            assert!(
                e < 1e-11,
                "a = {a}, s = {s}, k = {k}: {what} etde {got:.16e} vs oracle {want:.16e} ({e:.1e})"
            );
            assert!(
                (got - want).abs() <= est + 1e-13 * want,
                "a = {a}, s = {s}, k = {k}: {what} differs by {:.1e}, beyond etde's estimate {est:.1e}",
                (got - want).abs()
            );
        }
    }
    eprintln!(
        "evolve vs oracle, max relative differences: pi(I,0) {:.1e}, events {:.1e}, D_pre {:.1e}",
        worst[0], worst[1], worst[2]
    );
}

/// A = 0: every period's predicted error is w, so π(I,0) = s P(|w| ≥ k) and
/// the pre-update variance is σ² exactly.
#[test]
fn evolve_with_a_zero_matches_the_closed_form() {
    for s in [1.0, 0.7] {
        let out = etde::commands::evolve_from_text(&evolve_job(0.0, s, 1.0)).unwrap();
        let lp = &out.loops[0];
        let p = libm::erfc(1.0 / 2f64.sqrt());
        assert!(rel(lp.idle.pi_idle[0], s * p) < 1e-12, "s = {s}: {}", lp.idle.pi_idle[0]);
        let ev = lp.horizon.expected_variance.expect("expected variance").value;
        assert!(rel(ev, SIGMA2) < 1e-12, "s = {s}: {ev}");
    }
}

struct H5 {
    _dir: tempfile::TempDir,
    file: hdf5::File,
}

impl H5 {
    fn scalar(&self, name: &str) -> f64 {
        self.file.dataset(name).unwrap_or_else(|e| panic!("{name}: {e}")).read_scalar::<f64>().unwrap()
    }
    fn vector(&self, name: &str) -> Vec<f64> {
        self.file.dataset(name).unwrap_or_else(|e| panic!("{name}: {e}")).read_raw::<f64>().unwrap()
    }
}

/// Run `etde <command> job.toml -o out.h5 -q` in a temporary folder.
fn run_etde(command: &str, job: &str) -> H5 {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("job.toml"), job).unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_etde"))
        .args([command, "job.toml", "-o", "out.h5", "-q"])
        .current_dir(dir.path())
        .output()
        .expect("run etde");
    assert!(
        out.status.success(),
        "etde {command} failed ({:?}):\n{}\n{}",
        out.status.code(),
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    let file = hdf5::File::open(dir.path().join("out.h5")).unwrap();
    H5 { _dir: dir, file }
}

#[test]
fn evolve_hdf5_figures_match_the_oracle() {
    let (a, s, k) = (1.2, 0.7, 2.0);
    let src = src(a, s);
    let r = figures(&src, k);
    let h = run_etde("evolve", &evolve_job(a, s, k));
    let pi = h.vector("markov/pi_idle");
    let p = h.vector("evolution/p_event");
    let tail = h.scalar("markov/tail_mass");
    let dd = p.len();
    let events: f64 = (1..=dd).map(|d| pi[d - 1] * p[d - 1]).sum::<f64>() + (pi[dd] + tail) * p[dd - 1];
    assert!(rel(pi[0], r.delivery_rate()) < 1e-11, "{} vs {}", pi[0], r.delivery_rate());
    assert!(rel(events, r.event_rate(&src)) < 1e-11, "{events} vs {}", r.event_rate(&src));
    let ev = h.scalar("markov/expected_variance");
    assert!(rel(ev, r.d_pre()) < 1e-11, "{ev} vs {}", r.d_pre());
}

// ───────────────────── rate policy, distortion after the update, design ─────────────────────

fn rate_job(a: f64, s: f64, alpha: f64, of: &str) -> String {
    format!(
        "[system]\nA = {a:?}\nnoise_cov = {SIGMA2:?}\n[network]\ndelivery = {s:?}\n\
         [policy]\nkind = \"rate\"\nrate = {alpha:?}\nrate_of = \"{of}\"\n"
    )
}

/// `[policy] kind = "rate"` against the oracle's root: one constant Δ (to
/// 1e-10 relative of the oracle's k), the rate it gives, and both
/// distortions (pre: `expected_variance`, after the update:
/// `distortion_after_update`), each to 1e-10 relative. Returns the worst
/// relative differences (k, rate, D_pre, D_post).
fn check_rate_policy(a: f64, s: f64, alphas: &[f64], of: RateOf) -> [f64; 4] {
    let src = src(a, s);
    let name = match of {
        RateOf::Events => "events",
        RateOf::Deliveries => "deliveries",
    };
    let mut worst = [0.0f64; 4];
    for &alpha in alphas {
        let k = threshold_for_rate(&src, alpha, of);
        let r = figures(&src, k);
        let h = run_etde("thresholds", &rate_job(a, s, alpha, name));
        let delta = h.vector("thresholds/delta");
        let spread = delta.iter().map(|d| rel(*d, delta[0])).fold(0.0, f64::max);
        assert!(spread < 1e-15, "a = {a}, alpha = {alpha}: Delta_d not constant (spread {spread:e})");
        let pi0 = h.vector("markov/pi_idle")[0];
        let rate = match of {
            RateOf::Events => pi0 / s,
            RateOf::Deliveries => pi0,
        };
        let got = [
            (delta[0], k, "k"),
            (rate, alpha, "rate"),
            (h.scalar("markov/expected_variance"), r.d_pre(), "D_pre"),
            (h.scalar("markov/distortion_after_update"), r.d_post(), "D_post"),
        ];
        for (i, (x, y, what)) in got.into_iter().enumerate() {
            let e = rel(x, y);
            worst[i] = worst[i].max(e);
            assert!(e < 1e-10, "a = {a}, s = {s}, alpha = {alpha} ({name}): {what} etde {x:.16e} vs oracle {y:.16e} ({e:.1e})");
        }
        let est = h.scalar("markov/distortion_after_update_error_estimate");
        assert!(
            (h.scalar("markov/distortion_after_update") - r.d_post()).abs() <= est + 1e-13 * r.d_post(),
            "a = {a}, alpha = {alpha}: the after-update distortion's error estimate {est:e} does not cover the difference"
        );
    }
    eprintln!("rate policy a = {a}, s = {s} ({name}): max rel. differences k {:.1e}, rate {:.1e}, D_pre {:.1e}, D_post {:.1e}", worst[0], worst[1], worst[2], worst[3]);
    worst
}

const RATES: [f64; 4] = [0.01, 0.1, 0.5, 0.9];

#[test]
fn rate_policy_a1_ideal_channel_matches_the_oracle() {
    check_rate_policy(1.0, 1.0, &RATES, RateOf::Events);
}

#[test]
fn rate_policy_a1_2_erasure_matches_the_oracle() {
    check_rate_policy(1.2, 0.7, &RATES[1..], RateOf::Events);
    check_rate_policy(1.2, 0.7, &[0.5], RateOf::Deliveries);
}

/// The Done-when's smallest rate for a = 1.2, s = 0.7: the oracle's root is
/// k = 1.382e11 (the free-evolution series; the error grows like 1.2^t, so
/// about 140 quiet periods pass before the first event). Far beyond any
/// grid: etde's far-threshold regime (closed form, `engine/scalar/far.rs`)
/// carries it, and `delays = "auto"` waits while the first p_γ,d underflow.
#[test]
fn rate_policy_a1_2_erasure_smallest_rate_matches_the_oracle() {
    check_rate_policy(1.2, 0.7, &RATES[..1], RateOf::Events);
}

/// The delivery given as busy and persistence (s = pα (1 − p) = 0.7): the
/// same figures as `delivery = 0.7`.
#[test]
fn rate_policy_with_a_busy_channel_matches_the_oracle() {
    let src = src(1.0, 0.7);
    let alpha = 0.3;
    let k = threshold_for_rate(&src, alpha, RateOf::Events);
    let r = figures(&src, k);
    let job = rate_job(1.0, 0.7, alpha, "events").replace("delivery = 0.7", "busy = 0.3\npersistence = 1.0");
    let h = run_etde("thresholds", &job);
    let delta = h.vector("thresholds/delta")[0];
    assert!(rel(delta, k) < 1e-10, "{delta:.16e} vs {k:.16e}");
    let post = h.scalar("markov/distortion_after_update");
    assert!(rel(post, r.d_post()) < 1e-10, "{post} vs {}", r.d_post());
}

#[test]
fn rate_policy_a0_5_matches_the_oracle() {
    check_rate_policy(0.5, 1.0, &RATES, RateOf::Events);
    check_rate_policy(0.5, 0.7, &[0.1, 0.5], RateOf::Events);
}

/// `distortion_after_update` with given thresholds (evolve): L(0)/M(0).
#[test]
fn evolve_distortion_after_update_matches_the_oracle() {
    for (a, s, k) in [(1.0, 1.0, 1.0), (1.2, 0.7, 2.0), (0.5, 0.7, 1.0)] {
        let r = figures(&src(a, s), k);
        let h = run_etde("evolve", &evolve_job(a, s, k));
        let got = h.scalar("markov/distortion_after_update");
        assert!(rel(got, r.d_post()) < 1e-11, "a = {a}, s = {s}, k = {k}: {got} vs {}", r.d_post());
        // D_pre = a² D_post + σ² in etde's own figures too.
        let pre = h.scalar("markov/expected_variance");
        assert!(rel(pre, a * a * got + SIGMA2) < 1e-11);
    }
}

fn design_job(a: f64, s: f64, lambda: f64, bounds: (f64, f64), extra: &str) -> String {
    format!(
        "[system]\nA = {a:?}\nnoise_cov = {SIGMA2:?}\n[network]\ndelivery = {s:?}\n\
         [design]\nobjective = \"distortion_plus_cost\"\ncommunication_cost = {lambda:?}\n{extra}\
         variables = {{ \"thresholds.constant\" = [{:?}, {:?}] }}\n",
        bounds.0, bounds.1
    )
}

/// `etde design` with `distortion_plus_cost` recovers the oracle's
/// Lagrangian optimum k*(λ) (the root of the derivative of D + λN, solved
/// by Brent on the oracle's k-derivatives) to 1e-8; a = 1, delivery 1 with
/// the defaults (for a = 1 and s = 1 pre- and after-update distortions
/// have the same optimum and events are deliveries).
#[test]
fn design_distortion_plus_cost_recovers_the_lagrangian_optimum() {
    let src = src(1.0, 1.0);
    for lambda in [0.5, 2.0, 10.0] {
        let k = lagrangian_optimum(&src, lambda, Distortion::Post, RateOf::Events);
        let h = run_etde("design", &design_job(1.0, 1.0, lambda, (0.05, 5.0), ""));
        let got = h.vector("design/values")[0];
        eprintln!("λ = {lambda}: k* oracle {k:.15e}, etde {got:.15e}, rel {:.1e}", rel(got, k));
        assert!(rel(got, k) < 1e-8, "λ = {lambda}: etde {got:.16e} vs oracle {k:.16e} ({:.1e})", rel(got, k));
        let est = h.scalar("design/delta_error_estimate");
        assert!(
            (got - k).abs() <= est + 1e-13 * k,
            "λ = {lambda}: |Δ − k*| = {:.1e} beyond etde's estimate {est:.1e}",
            (got - k).abs()
        );
    }
}

/// The same on the erasure channel with the other distortion and rate
/// named (before the update, deliveries; a = 1.2, s = 0.7, where the
/// choices move the optimum: D_pre = a² D_post + σ², deliveries = s·events).
#[test]
fn design_distortion_plus_cost_on_the_erasure_channel_names_its_distortion_and_rate() {
    let src = src(1.2, 0.7);
    let (dist, of, key) =
        (Distortion::Pre, RateOf::Deliveries, "distortion = \"before_update\"\nrate_of = \"deliveries\"\n");
    let lambda = 3.0;
    let k = lagrangian_optimum(&src, lambda, dist, of);
    let h = run_etde("design", &design_job(1.2, 0.7, lambda, (0.05, 5.0), key));
    let got = h.vector("design/values")[0];
    eprintln!("{dist:?}/{of:?}: k* oracle {k:.15e}, etde {got:.15e}, rel {:.1e}", rel(got, k));
    assert!(rel(got, k) < 1e-8, "{dist:?}, {of:?}: etde {got:.16e} vs oracle {k:.16e} ({:.1e})", rel(got, k));
    let est = h.scalar("design/delta_error_estimate");
    assert!(
        (got - k).abs() <= est + 1e-13 * k,
        "{dist:?}: |Δ − k*| = {:.1e} beyond etde's estimate {est:.1e}",
        (got - k).abs()
    );
}

/// `etde rate`: the table of k(α), N, D before and after the update over
/// a list of rates, and the Lagrangian points of D_after + λ N, against the
/// oracle's roots and optima (a = 0.5, delivery 0.7: every figure differs
/// between events and deliveries and between the two distortions).
#[test]
fn rate_table_matches_the_oracle() {
    let src = src(0.5, 0.7);
    // The Lagrangian points are searched within the table's range of k (a
    // bound is reported as such): both optima lie inside these rates.
    let alphas = [0.05, 0.1, 0.2, 0.3, 0.5];
    let costs = [0.5, 2.0];
    let job = format!(
        "[system]\nA = 0.5\nnoise_cov = {SIGMA2:?}\n[network]\ndelivery = 0.7\n[rates]\nvalues = {alphas:?}\n\
         rate_of = \"events\"\ncommunication_cost = {costs:?}\ndistortion = \"after_update\"\n"
    );
    let h = run_etde("rate", &job);
    let (delta, event, deliv) =
        (h.vector("rate/delta"), h.vector("rate/event_rate"), h.vector("rate/delivery_rate"));
    let (pre, post) = (h.vector("rate/distortion_before_update"), h.vector("rate/distortion_after_update"));
    assert_eq!(delta.len(), alphas.len());
    let mut worst = [0.0f64; 5];
    for (i, &alpha) in alphas.iter().enumerate() {
        let k = threshold_for_rate(&src, alpha, RateOf::Events);
        let r = figures(&src, k);
        let pairs = [
            (delta[i], k),
            (event[i], r.event_rate(&src)),
            (deliv[i], r.delivery_rate()),
            (pre[i], r.d_pre()),
            (post[i], r.d_post()),
        ];
        for (j, (x, y)) in pairs.into_iter().enumerate() {
            let e = rel(x, y);
            worst[j] = worst[j].max(e);
            assert!(e < 1e-10, "alpha = {alpha}: column {j}: etde {x:.16e} vs oracle {y:.16e} ({e:.1e})");
        }
        let est = h.vector("rate/delta_error_estimate")[i];
        assert!(
            (delta[i] - k).abs() <= est + 1e-13 * k,
            "alpha = {alpha}: k beyond etde's estimate {est:.1e}"
        );
    }
    eprintln!(
        "rate table: max rel. differences k {:.1e}, N {:.1e}, pi(I,0) {:.1e}, D_pre {:.1e}, D_post {:.1e}",
        worst[0], worst[1], worst[2], worst[3], worst[4]
    );
    let lk = h.vector("rate/lagrangian/delta");
    for (i, &lambda) in costs.iter().enumerate() {
        let k = lagrangian_optimum(&src, lambda, Distortion::Post, RateOf::Events);
        eprintln!(
            "rate table λ = {lambda}: k* oracle {k:.15e}, etde {:.15e}, rel {:.1e}",
            lk[i],
            rel(lk[i], k)
        );
        assert!(rel(lk[i], k) < 1e-8, "λ = {lambda}: etde {:.16e} vs oracle {k:.16e}", lk[i]);
        let est = h.vector("rate/lagrangian/delta_error_estimate")[i];
        assert!((lk[i] - k).abs() <= est + 1e-13 * k, "λ = {lambda}: beyond etde's estimate {est:.1e}");
    }
}

/// The same root through `etde rate` (the root-find's bracket crosses
/// from the grid's thresholds into the far-threshold regime).
#[test]
fn rate_table_a1_2_erasure_smallest_rate_matches_the_oracle() {
    let src = src(1.2, 0.7);
    let k = threshold_for_rate(&src, 0.01, RateOf::Events);
    let h = run_etde(
        "rate",
        "[system]\nA = 1.2\nnoise_cov = 1.0\n[network]\ndelivery = 0.7\n[rates]\nvalues = [0.01]\n",
    );
    let (delta, n) = (h.vector("rate/delta")[0], h.vector("rate/event_rate")[0]);
    assert!(rel(n, 0.01) < 1e-10, "event rate {n:e} at k = {delta:e}");
    assert!(rel(delta, k) < 1e-10, "k: etde {delta:e} vs oracle {k:e}");
}

/// A Lagrangian point outside the table's range is flagged: rates 0.3–0.9
/// span k ∈ [0.13, 1.17] on the ideal channel, the oracle's minimiser for
/// λ = 10 is k* = 2.1656 (beyond: held by the upper end), for λ = 0.5 it is
/// 0.6832 (inside).
#[test]
fn rate_table_flags_a_lagrangian_point_at_its_edge() {
    let src = src(1.0, 1.0);
    let h = run_etde(
        "rate",
        "[system]\nA = 1.0\nnoise_cov = 1.0\n[network]\ndelivery = 1.0\n[rates]\n\
         values = [0.3, 0.5, 0.7, 0.9]\ncommunication_cost = [0.5, 10.0]\n",
    );
    let edge = h.file.dataset("rate/lagrangian/at_table_edge").unwrap().read_raw::<u8>().unwrap();
    assert_eq!(edge, vec![0, 1]);
    let (lk, table) = (h.vector("rate/lagrangian/delta"), h.vector("rate/delta"));
    let k_max = table.iter().copied().fold(0.0, f64::max);
    assert_eq!(lk[1].to_bits(), k_max.to_bits(), "the edge point is the table's largest k");
    assert!(lagrangian_optimum(&src, 10.0, Distortion::Post, RateOf::Events) > k_max);
    let k = lagrangian_optimum(&src, 0.5, Distortion::Post, RateOf::Events);
    assert!(rel(lk[0], k) < 1e-8, "λ = 0.5: {} vs {k}", lk[0]);
    assert!(h.vector("rate/lagrangian/delta_error_estimate")[1] > 0.0);
}

/// Far thresholds through the commands that keep densities: `etde evolve`
/// (`A = 1.2`, `Δ = 1e11`, default densities) runs in closed form and
/// writes no densities (its `--plot` shows p_γ,d by delay instead),
/// while `etde majorize`, which needs every density, refuses with the
/// reason and writes nothing.
#[test]
fn far_thresholds_in_commands_that_keep_densities() {
    let dir = tempfile::tempdir().unwrap();
    let job = "[system]\nA = 1.2\nnoise_cov = 1.0\n[network]\ndelivery = 0.7\n\
               [thresholds]\nvalues = [1e11]\ndelays = \"auto\"\n";
    std::fs::write(dir.path().join("job.toml"), job).unwrap();
    let run = |cmd: &str, out: &str| {
        std::process::Command::new(env!("CARGO_BIN_EXE_etde"))
            .args([cmd, "job.toml", "-o", out, "-q", "--plot"])
            .current_dir(dir.path())
            .output()
            .unwrap()
    };
    let ev = run("evolve", "ev.h5");
    assert!(ev.status.success(), "{}", String::from_utf8_lossy(&ev.stderr));
    assert!(dir.path().join("ev_densities.png").exists());
    let f = hdf5::File::open(dir.path().join("ev.h5")).unwrap();
    let p = f.dataset("evolution/p_event").unwrap().read_raw::<f64>().unwrap();
    assert!(p[0] == 0.0 && p[p.len() - 1] > 0.2, "{:?}", &p[p.len() - 3..]);
    // The default run keeps φ_0..φ_k under /density; the closed form none.
    assert!(f.group("density/d_0").is_err(), "densities written in the far-threshold regime");
    let mj = run("majorize", "mj.h5");
    assert_eq!(mj.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&mj.stderr).contains("far-threshold regime"));
    assert!(!dir.path().join("mj.h5").exists());
}

/// Issue 29.1: rates across the far-threshold regime of a = ±1.2, s = 0.7
/// (k from 3e5 to 4e10) meet the oracle's root to 1e-10, in `thresholds`
/// and in `etde rate` alike (0.0105 and 0.015 exited 1 — the horizon
/// settled on a subnormal p_γ,D before the events started — and 0.02 was
/// off by 8.5e-6 relative).
#[test]
fn rates_across_the_far_regime_meet_the_oracle_in_both_commands() {
    let far = [0.0105, 0.015, 0.017, 0.02];
    check_rate_policy(1.2, 0.7, &far, RateOf::Events);
    check_rate_policy(-1.2, 0.7, &far[1..2], RateOf::Events);
    let h = run_etde(
        "rate",
        "[system]\nA = 1.2\nnoise_cov = 1.0\n[network]\ndelivery = 0.7\n[rates]\n\
         values = [0.0105, 0.015, 0.017, 0.02]\n",
    );
    let (delta, n) = (h.vector("rate/delta"), h.vector("rate/event_rate"));
    let src = src(1.2, 0.7);
    for (i, &alpha) in far.iter().enumerate() {
        let k = threshold_for_rate(&src, alpha, RateOf::Events);
        assert!(rel(n[i], alpha) < 1e-10, "etde rate: event rate {:e} for {alpha}", n[i]);
        assert!(rel(delta[i], k) < 1e-10, "etde rate: k {:e} vs oracle {k:e} for {alpha}", delta[i]);
    }
}
