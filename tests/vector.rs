//! Plants of order n against independent references: closed forms (A = 0,
//! s = 0), a radial (Hankel) reduction of rotation-invariant plants, the
//! scalar engine for 1×1 plants, converged runs of the same engine for its
//! error estimate, and the particle engine within its standard errors.
#![allow(clippy::needless_range_loop)]

mod common;
use common::{etde, plant, radial_oracle, rot};
use etde::engine::scalar::solve;
use etde::engine::scalar::EvolutionRequest;
use etde::engine::vector::VectorRequest;
use etde::engine::vector::{
    evolve_particles, evolve_quadrature, ParticleParams, QuadratureParams, VectorPlant,
};
use etde::engine::Schedule;
use etde::par::Par;
use etde::progress::Progress;
use nalgebra::DMatrix;

#[test]
fn a_zero_gives_the_gaussian_closed_form() {
    // A = 0: φ_d = N(0, σ²I) for every d, whatever the cut.
    let s2 = 0.7f64;
    let p2 = plant(2, &[0.0; 4], &[s2, 0.0, 0.0, s2], None);
    let th = [1.1, 0.6, 1.9, 1.3];
    let r = evolve_quadrature(
        &VectorRequest::new(&p2, Schedule::Thresholds(<[f64]>::to_vec(&th)), 0.45),
        &QuadratureParams::default(),
        Par::Seq,
        &Progress::off(),
    )
    .unwrap();
    for (d, &delta) in th.iter().enumerate() {
        let exact = (-delta * delta / (2.0 * s2)).exp();
        assert!((r.p_event[d] - exact).abs() < 2e-14, "d = {}: {} vs {exact}", d + 1, r.p_event[d]);
        assert!(r.p_event_error[d] < 1e-12);
    }
    for t in &r.cov_trace {
        assert!((t - 2.0 * s2).abs() < 1e-13 * 2.0 * s2, "{t}");
    }
    // n = 3: P(|X| > Δ) = erfc(Δ/√2σ) + √(2/π) (Δ/σ) exp(−Δ²/2σ²).
    let p3 = plant(3, &[0.0; 9], &[s2, 0.0, 0.0, 0.0, s2, 0.0, 0.0, 0.0, s2], None);
    let r = evolve_quadrature(
        &VectorRequest::new(&p3, Schedule::Thresholds(<[f64]>::to_vec(&th)), 0.45),
        &QuadratureParams::default(),
        Par::Rayon,
        &Progress::off(),
    )
    .unwrap();
    let sig = s2.sqrt();
    for (d, &delta) in th.iter().enumerate() {
        let x = delta / sig;
        let exact =
            libm::erfc(x / 2f64.sqrt()) + (2.0 / std::f64::consts::PI).sqrt() * x * (-x * x / 2.0).exp();
        assert!((r.p_event[d] - exact).abs() < 1e-12, "n = 3, d = {}: {} vs {exact}", d + 1, r.p_event[d]);
    }
}

#[test]
fn s_zero_gives_the_unconditioned_gaussian() {
    // s = 0: φ_d = N(0, Q_{d+1}), Q_{m} = Σ_{j<m} A^j Σw A^jᵀ; with A = aR(θ)
    // and Σw = σ²I, Q_m = σ² Σ_{j<m} a^{2j} I.
    let (a, s2) = (1.2f64, 0.5f64);
    let p = plant(2, &rot(a, 0.9), &[s2, 0.0, 0.0, s2], None);
    let th = [1.0, 1.5, 2.0, 2.5, 3.0];
    let r = evolve_quadrature(
        &VectorRequest::new(&p, Schedule::Thresholds(<[f64]>::to_vec(&th)), 0.0),
        &QuadratureParams::default(),
        Par::Seq,
        &Progress::off(),
    )
    .unwrap();
    let q = |m: usize| s2 * (0..m).map(|j| a.powi(2 * j as i32)).sum::<f64>();
    for (k, &delta) in th.iter().enumerate() {
        let exact = (-delta * delta / (2.0 * q(k + 1))).exp();
        assert!((r.p_event[k] / exact - 1.0).abs() < 1e-12, "d = {}: {} vs {exact}", k + 1, r.p_event[k]);
    }
    for (d, t) in r.cov_trace.iter().enumerate() {
        assert!((t / (2.0 * q(d + 1)) - 1.0).abs() < 1e-13, "d = {d}");
    }
    // A general (sheared, singular) plant: tr Cov φ_d = tr Q_{d+1} exactly.
    let am = DMatrix::from_row_slice(2, 2, &[1.1, 0.8, 0.0, 0.0]);
    let qm = DMatrix::from_row_slice(2, 2, &[1.0, 0.3, 0.3, 0.5]);
    let p = VectorPlant::new(am.clone(), qm.clone(), None, "system").unwrap();
    let r = evolve_quadrature(
        &VectorRequest::new(&p, Schedule::Thresholds(<[f64]>::to_vec(&th)), 0.0),
        &QuadratureParams::default(),
        Par::Seq,
        &Progress::off(),
    )
    .unwrap();
    let mut qd = qm.clone();
    let mut ap = am.clone();
    for d in 1..=th.len() {
        qd += &ap * &qm * ap.transpose();
        ap = &ap * &am;
        assert!((r.cov_trace[d] / qd.trace() - 1.0).abs() < 1e-13, "d = {d}");
    }
}

#[test]
fn rotation_invariant_plants_match_a_radial_reduction() {
    for (a, theta, s2, s) in [(1.3f64, 0.7f64, 1.0f64, 0.45f64), (0.8, 2.1, 0.6, 0.9), (-1.1, 0.3, 1.4, 0.2)]
    {
        let th = [1.0, 1.3, 0.9, 1.6, 1.2, 1.4];
        let p = plant(2, &rot(a, theta), &[s2, 0.0, 0.0, s2], None);
        let r = evolve_quadrature(
            &VectorRequest::new(&p, Schedule::Thresholds(<[f64]>::to_vec(&th)), s),
            &QuadratureParams::default(),
            Par::Rayon,
            &Progress::off(),
        )
        .unwrap();
        let (po, to) = radial_oracle(a, s2, &th, s);
        for d in 0..th.len() {
            let err = (r.p_event[d] - po[d]).abs();
            assert!(err < 1e-10, "a = {a}, d = {}: {} vs {} ({err:e})", d + 1, r.p_event[d], po[d]);
            assert!(
                err <= r.p_event_error[d].max(1e-13) * 10.0,
                "estimate {:e} vs {err:e}",
                r.p_event_error[d]
            );
        }
        for d in 0..=th.len() {
            let rel = (r.cov_trace[d] / to[d] - 1.0).abs();
            assert!(rel < 1e-10, "a = {a}, d = {d}: {} vs {} ({rel:e})", r.cov_trace[d], to[d]);
        }
    }
}

#[test]
fn one_by_one_plants_match_the_scalar_engine() {
    use etde::engine::scalar::{EvolutionParams, EvolutionProblem};
    for (a, q, s) in [(1.7f64, 0.8f64, 0.4f64), (-0.6, 1.3, 0.85), (2.0, 1.0, 0.4)] {
        let th = vec![1.0, 1.4, 0.8, 1.2, 1.1, 1.5];
        let p = plant(1, &[a], &[q], None);
        let r = evolve_quadrature(
            &VectorRequest::new(&p, Schedule::Thresholds(<[f64]>::to_vec(&th)), s),
            &QuadratureParams::default(),
            Par::Seq,
            &Progress::off(),
        )
        .unwrap();
        let pb = EvolutionProblem { a, noise_var: q, thresholds: th.clone(), delivery: s };
        let e = solve(
            &EvolutionRequest::from(&pb).params(EvolutionParams::default()),
            Par::Seq,
            &Progress::off(),
        )
        .map(|e| e.result)
        .unwrap();
        for d in 0..th.len() {
            assert!(
                (r.p_event[d] - e.p_event[d]).abs() < 1e-12,
                "a = {a}, d = {}: {} vs {}",
                d + 1,
                r.p_event[d],
                e.p_event[d]
            );
        }
        for d in 0..=th.len() {
            assert!((r.cov_trace[d] / e.variance_predicted[d] - 1.0).abs() < 1e-12, "a = {a}, d = {d}");
        }
    }
}

/// A sheared, rotated plant with correlated noise and an elliptic trigger.
fn sheared() -> VectorPlant {
    plant(2, &[1.1, 0.6, -0.3, 0.9], &[1.0, 0.4, 0.4, 0.6], Some(&[1.0, 0.2, 0.2, 1.5]))
}

#[test]
fn the_error_estimate_covers_the_actual_error_at_1e_9() {
    let p = sheared();
    let th = [1.2, 1.0, 1.4, 1.1, 1.6, 1.3];
    let r = evolve_quadrature(
        &VectorRequest::new(&p, Schedule::Thresholds(<[f64]>::to_vec(&th)), 0.5),
        &QuadratureParams::default(),
        Par::Rayon,
        &Progress::off(),
    )
    .unwrap();
    let fine = QuadratureParams { radial: 30, per_sigma: 6.0, refine: 1.25 };
    let f = evolve_quadrature(
        &VectorRequest::new(&p, Schedule::Thresholds(<[f64]>::to_vec(&th)), 0.5),
        &fine,
        Par::Rayon,
        &Progress::off(),
    )
    .unwrap();
    for d in 0..th.len() {
        let err = (r.p_event[d] - f.p_event[d]).abs();
        assert!(r.p_event_error[d] < 1e-9, "d = {}: estimate {:e}", d + 1, r.p_event_error[d]);
        assert!(
            err <= r.p_event_error[d] + 1e-15,
            "d = {}: error {err:e} > estimate {:e}",
            d + 1,
            r.p_event_error[d]
        );
    }
    for d in 0..=th.len() {
        let err = (r.cov_trace[d] - f.cov_trace[d]).abs();
        assert!(r.cov_trace_error[d] < 1e-9 * r.cov_trace[d]);
        assert!(
            err <= r.cov_trace_error[d] + 1e-15 * f.cov_trace[d],
            "d = {d}: {err:e} vs {:e}",
            r.cov_trace_error[d]
        );
    }
    // Lemma 4: tr Cov φ_d ≤ tr P̂_d.
    for d in 0..=th.len() {
        assert!(r.cov_trace[d] <= r.bound_trace[d], "d = {d}");
    }
}

#[test]
fn particles_agree_with_quadrature_within_their_standard_errors() {
    let p = sheared();
    let th = [1.2, 1.0, 1.4, 1.1, 1.6];
    let q = evolve_quadrature(
        &VectorRequest::new(&p, Schedule::Thresholds(<[f64]>::to_vec(&th)), 0.5),
        &QuadratureParams::default(),
        Par::Rayon,
        &Progress::off(),
    )
    .unwrap();
    let pp = ParticleParams { particles: 20_000, replications: 16, seed: 7 };
    let m = evolve_particles(
        &VectorRequest::new(&p, Schedule::Thresholds(<[f64]>::to_vec(&th)), 0.5),
        &pp,
        Par::Rayon,
    )
    .unwrap();
    for d in 0..th.len() {
        let z = (m.p_event[d] - q.p_event[d]) / m.p_event_se[d];
        assert!(z.abs() < 4.0, "d = {}: {} ± {} vs {}", d + 1, m.p_event[d], m.p_event_se[d], q.p_event[d]);
        assert!(m.p_event_se[d] < 2e-3);
    }
    for d in 0..=th.len() {
        let z = (m.cov_trace[d] - q.cov_trace[d]) / m.cov_trace_se[d];
        assert!(z.abs() < 4.0, "d = {d}: {} ± {} vs {}", m.cov_trace[d], m.cov_trace_se[d], q.cov_trace[d]);
    }
    // The same bits on one thread.
    let seq = evolve_particles(
        &VectorRequest::new(&p, Schedule::Thresholds(<[f64]>::to_vec(&th)), 0.5),
        &pp,
        Par::Seq,
    )
    .unwrap();
    assert_eq!(
        seq.p_event.iter().map(|x| x.to_bits()).collect::<Vec<_>>(),
        m.p_event.iter().map(|x| x.to_bits()).collect::<Vec<_>>()
    );
    // Any n: a 4-D plant runs and respects Lemma 4 within its errors.
    let a4 = [0.9, 0.3, 0.0, 0.0, 0.0, 0.8, 0.2, 0.0, 0.0, 0.0, 1.1, 0.1, 0.1, 0.0, 0.0, 0.7];
    let mut q4 = [0.0; 16];
    for i in 0..4 {
        q4[i * 5] = 1.0;
    }
    let p4 = plant(4, &a4, &q4, None);
    let m4 = evolve_particles(
        &VectorRequest::new(&p4, Schedule::Thresholds(<[f64]>::to_vec(&[2.0, 2.2, 2.4])), 0.6),
        &ParticleParams { particles: 5000, replications: 8, seed: 3 },
        Par::Rayon,
    )
    .unwrap();
    for d in 0..=3 {
        assert!(m4.cov_trace[d] <= m4.bound_trace[d] + 4.0 * m4.cov_trace_se[d]);
    }
}

#[test]
fn bad_matrices_are_refused_naming_the_key() {
    type Case = (DMatrix<f64>, DMatrix<f64>, Option<DMatrix<f64>>, &'static str);
    let cases: Vec<Case> = vec![
        (DMatrix::zeros(2, 3), DMatrix::identity(2, 2), None, "system.A"),
        (
            DMatrix::identity(2, 2),
            DMatrix::from_row_slice(2, 2, &[1.0, 0.5, 0.0, 1.0]),
            None,
            "system.noise_cov",
        ),
        (
            DMatrix::identity(2, 2),
            DMatrix::from_row_slice(2, 2, &[1.0, 2.0, 2.0, 1.0]),
            None,
            "system.noise_cov",
        ),
        (DMatrix::identity(2, 2), DMatrix::identity(3, 3), None, "system.noise_cov"),
        (
            DMatrix::identity(2, 2),
            DMatrix::identity(2, 2),
            Some(DMatrix::from_row_slice(2, 2, &[1.0, 0.0, 0.0, -1.0])),
            "system.trigger_weight",
        ),
        (
            DMatrix::from_row_slice(2, 2, &[1.0, f64::NAN, 0.0, 1.0]),
            DMatrix::identity(2, 2),
            None,
            "system.A",
        ),
    ];
    for (a, q, w, key) in cases {
        let e = VectorPlant::new(a, q, w, "system").unwrap_err().to_string();
        assert!(e.contains(key), "{key}: {e}");
    }
    // Jordan blocks, rotations, singular A: accepted, ρ(A) right.
    let j = plant(2, &[1.0, 1.0, 0.0, 1.0], &[1.0, 0.0, 0.0, 1.0], None);
    assert!((j.spectral_radius() - 1.0).abs() < 1e-12);
    let r = plant(2, &rot(1.5, 0.4), &[1.0, 0.0, 0.0, 1.0], None);
    assert!((r.spectral_radius() - 1.5).abs() < 1e-12);
    let z = plant(2, &[0.0; 4], &[1.0, 0.0, 0.0, 1.0], None);
    assert!(z.spectral_radius().abs() < 1e-300);
}

const ORDER2: &str = "[system]\nA = [[1.1, 0.6], [-0.3, 0.9]]\nnoise_cov = [[1.0, 0.4], [0.4, 0.6]]\n\
    trigger_weight = [[1.0, 0.2], [0.2, 1.5]]\n[network]\npersistence = 1.0\nbusy = 0.5\n\
    [thresholds]\nvalues = [1.2, 1.0, 1.4, 1.1, 1.6, 1.3]\n";

#[test]
fn evolve_runs_order_n_jobs_end_to_end() {
    let t = tempfile::tempdir().unwrap();
    std::fs::write(t.path().join("q.toml"), ORDER2).unwrap();
    let (code, out, err) = etde(t.path(), &["evolve", "q.toml", "-o", "q.h5"]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("n = 2") && out.contains("method quadrature"), "{out}");
    let f = hdf5::File::open(t.path().join("q.h5")).unwrap();
    let p: Vec<f64> = f.dataset("evolution/p_event").unwrap().read_raw().unwrap();
    let e: Vec<f64> = f.dataset("evolution/p_event_error_estimate").unwrap().read_raw().unwrap();
    assert_eq!(p.len(), 6);
    assert!(e.iter().all(|&x| x < 1e-9));
    assert_eq!(f.dataset("density/d_2/phi").unwrap().shape(), vec![81, 81]);
    assert_eq!(f.dataset("evolution/covariance").unwrap().shape(), vec![7, 2, 2]);
    let pi: Vec<f64> = f.dataset("markov/pi_idle").unwrap().read_raw().unwrap();
    let tail: f64 = f.dataset("markov/tail_mass").unwrap().read_scalar().unwrap();
    assert!((pi.iter().sum::<f64>() + tail - 1.0).abs() < 1e-12);
    // The same job by particles: within 4 standard errors, `_se` datasets.
    std::fs::write(
        t.path().join("p.toml"),
        format!(
            "{ORDER2}[numerics]\nmethod = \"particles\"\nparticles = 20000\nreplications = 8\nseed = 5\n"
        ),
    )
    .unwrap();
    let (code, out, err) = etde(t.path(), &["evolve", "p.toml", "-o", "p.h5"]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("± SE"), "{out}");
    let g = hdf5::File::open(t.path().join("p.h5")).unwrap();
    let pp: Vec<f64> = g.dataset("evolution/p_event").unwrap().read_raw().unwrap();
    let se: Vec<f64> = g.dataset("evolution/p_event_se").unwrap().read_raw().unwrap();
    for d in 0..6 {
        assert!(((pp[d] - p[d]) / se[d]).abs() < 4.0, "d = {}: {} ± {} vs {}", d + 1, pp[d], se[d], p[d]);
    }
    // A 3-D plant: 2-D marginals.
    std::fs::write(
        t.path().join("c.toml"),
        "[system]\nA = [[0.9, 0.2, 0.0], [0.0, 1.05, 0.3], [0.1, 0.0, 0.8]]\nnoise_cov = [[1.0, 0.0, 0.0], [0.0, 0.8, 0.1], [0.0, 0.1, 0.9]]\n\
         [network]\npersistence = 1.0\nbusy = 0.4\n[thresholds]\nvalues = [1.5, 1.7, 1.6]\n[output]\ndensities = [2]\n",
    )
    .unwrap();
    let (code, _, err) = etde(t.path(), &["evolve", "-q", "c.toml", "-o", "c.h5"]);
    assert_eq!(code, 0, "{err}");
    let c = hdf5::File::open(t.path().join("c.h5")).unwrap();
    for name in ["phi_x1x2", "phi_x1x3", "phi_x2x3"] {
        assert_eq!(c.dataset(&format!("density/d_2/{name}")).unwrap().shape(), vec![81, 81]);
    }
    let e: Vec<f64> = c.dataset("evolution/p_event_error_estimate").unwrap().read_raw().unwrap();
    assert!(e.iter().all(|&x| x < 1e-6), "{e:?}");
}

#[test]
fn order_n_input_errors_name_their_keys() {
    let t = tempfile::tempdir().unwrap();
    let net = "[network]\npersistence = 1.0\nbusy = 0.5\n[thresholds]\nvalues = [1.0]\n";
    let cases = [
        ("[system]\nA = [[1.0, 0.0], [0.0]]\nnoise_cov = [[1.0, 0.0], [0.0, 1.0]]\n", "system.A"),
        ("[system]\nA = [[1.0, 0.0], [0.0, 1.0]]\nnoise_cov = [[1.0, 0.5], [0.0, 1.0]]\n", "system.noise_cov"),
        ("[system]\nA = [[1.0, 0.0], [0.0, 1.0]]\nnoise_cov = [[1.0, 2.0], [2.0, 1.0]]\n", "system.noise_cov"),
        ("[system]\nA = [[1.0, 0.0], [0.0, 1.0]]\nnoise_cov = [[1.0, 0.0], [0.0, 1.0]]\ntrigger_weight = [[1.0, 0.0], [0.0, 0.0]]\n", "system.trigger_weight"),
        ("[system]\nA = [[1.0, 0.0], [0.0, 1.0]]\nnoise_cov = [[1.0, 0.0], [0.0, 1.0]]\n[numerics]\nmethod = \"fast\"\n", "numerics.method"),
        ("[system]\nA = [[1.0, 0.0], [0.0, 1.0]]\nnoise_cov = [[1.0, 0.0], [0.0, 1.0]]\n[majorize]\nradius_points = 10\n", "[majorize]"),
        ("[system]\nA = [[1.0, 0.0], [0.0, 1.0]]\nnoise_cov = [[1.0, 0.0], [0.0, 1.0]]\n[numerics]\nmethod = \"particles\"\nreplications = 1\n", "numerics.replications"),
    ];
    for (k, (sys, key)) in cases.iter().enumerate() {
        std::fs::write(t.path().join("j.toml"), format!("{sys}{net}")).unwrap();
        let (code, _, err) = etde(t.path(), &["evolve", "j.toml", "-o", "j.h5"]);
        assert_eq!(code, 2, "case {k}: {err}");
        assert!(err.contains(key), "case {k}: {key} not in {err}");
        assert!(!t.path().join("j.h5").exists());
    }
}

#[test]
fn thresholds_hit_their_targets_and_agree_with_closed_forms_and_particles() {
    // A = 0, Σw = σ²I₂: Δ_d = σ √(−2 ln p_γ,d) exactly.
    let s2 = 0.8f64;
    let p0 = plant(2, &[0.0; 4], &[s2, 0.0, 0.0, s2], None);
    let targets = [0.8, 0.5, 0.3, 0.9];
    let r = evolve_quadrature(
        &VectorRequest::new(&p0, Schedule::Targets(<[f64]>::to_vec(&targets)), 0.4),
        &QuadratureParams::default(),
        Par::Seq,
        &Progress::off(),
    )
    .unwrap();
    for (d, &t) in targets.iter().enumerate() {
        let exact = (s2 * -2.0 * t.ln()).sqrt();
        assert!(
            (r.thresholds[d] - exact).abs() < 1e-12 * exact,
            "d = {}: {} vs {exact}",
            d + 1,
            r.thresholds[d]
        );
        assert!((r.p_event[d] - t).abs() < 1e-13);
        assert!(r.threshold_error[d] < 1e-12);
    }
    // A sheared plant: targets met to rounding, particles' quantiles within 4 SE.
    let p = sheared();
    let targets = [0.8; 6];
    let q = evolve_quadrature(
        &VectorRequest::new(&p, Schedule::Targets(<[f64]>::to_vec(&targets)), 0.5),
        &QuadratureParams::default(),
        Par::Rayon,
        &Progress::off(),
    )
    .unwrap();
    let m = evolve_particles(
        &VectorRequest::new(&p, Schedule::Targets(<[f64]>::to_vec(&targets)), 0.5),
        &ParticleParams { particles: 20_000, replications: 16, seed: 11 },
        Par::Rayon,
    )
    .unwrap();
    for d in 0..6 {
        assert!((q.p_event[d] - 0.8).abs() < 1e-12, "d = {}: {}", d + 1, q.p_event[d]);
        assert!(q.threshold_error[d] < 1e-9);
        let z = (m.thresholds[d] - q.thresholds[d]) / m.thresholds_se[d];
        assert!(
            z.abs() < 4.0,
            "d = {}: {} ± {} vs {}",
            d + 1,
            m.thresholds[d],
            m.thresholds_se[d],
            q.thresholds[d]
        );
    }
    // Fed back as given thresholds, they give the targets again.
    let back = evolve_quadrature(
        &VectorRequest::new(&p, Schedule::Thresholds(<[f64]>::to_vec(&q.thresholds)), 0.5),
        &QuadratureParams::default(),
        Par::Rayon,
        &Progress::off(),
    )
    .unwrap();
    for d in 0..6 {
        assert!((back.p_event[d] - 0.8).abs() < 1e-12);
    }
}

#[test]
fn lemma_4_with_the_spectral_radius_fails_for_a_non_normal_plant() {
    // A = [[1.1, 0.6], [−0.3, 0.9]] (ρ = 1.0817, ‖A‖₂ = 1.2769), Σw =
    // [[1, 0.4], [0.4, 0.6]], W = I, constant p_γ = 0.8, s = 0.5:
    // tr Cov φ_1 = 3.5586 > tr P̂_1 = (ρ² + 1) tr Σw = 3.472, on both engines;
    // the ‖A‖₂ recursion bounds it.
    let p = plant(2, &[1.1, 0.6, -0.3, 0.9], &[1.0, 0.4, 0.4, 0.6], None);
    let targets = [0.8; 4];
    let q = evolve_quadrature(
        &VectorRequest::new(&p, Schedule::Targets(<[f64]>::to_vec(&targets)), 0.5),
        &QuadratureParams::default(),
        Par::Rayon,
        &Progress::off(),
    )
    .unwrap();
    assert!(q.cov_trace[1] > q.bound_trace[1] + 0.05, "{} vs {}", q.cov_trace[1], q.bound_trace[1]);
    let m = evolve_particles(
        &VectorRequest::new(&p, Schedule::Targets(<[f64]>::to_vec(&targets)), 0.5),
        &ParticleParams { particles: 20_000, replications: 16, seed: 2 },
        Par::Rayon,
    )
    .unwrap();
    assert!(
        m.cov_trace[1] - 4.0 * m.cov_trace_se[1] > m.bound_trace[1],
        "{} ± {}",
        m.cov_trace[1],
        m.cov_trace_se[1]
    );
    let norm = p.norm_bound_traces(4);
    for d in 0..=4 {
        let second = q.cov_trace[d] + q.mean[d].iter().map(|x| x * x).sum::<f64>();
        assert!(second <= norm[d], "d = {d}: {second} vs {}", norm[d]);
    }
}

#[test]
fn order_n_loops_on_a_csma_network_reach_a_consistent_fixed_point() {
    use etde::model::network::{Csma, NetworkModel};
    let t = tempfile::tempdir().unwrap();
    let job = "[system]\nA = [[1.1, 0.6], [-0.3, 0.9]]\nnoise_cov = [[1.0, 0.4], [0.4, 0.6]]\n\
               [network]\nnodes = 5\npersistence = 0.4\nattempts = 10\nmodel = \"bianchi\"\n\
               [thresholds]\nvalues = [1.2, 1.0, 1.4, 1.1, 1.6, 1.3]\n";
    std::fs::write(t.path().join("j.toml"), job).unwrap();
    let (code, _, err) = etde(t.path(), &["evolve", "-q", "j.toml", "-o", "j.h5"]);
    assert_eq!(code, 0, "{err}");
    let f = hdf5::File::open(t.path().join("j.h5")).unwrap();
    let s: Vec<f64> = f.dataset("network/delivery").unwrap().read_raw().unwrap();
    // Independently: the evolution at that fixed delivery, its τ = π(I,0)/s,
    // and the Bianchi model for five such loops give s back.
    let p = plant(2, &[1.1, 0.6, -0.3, 0.9], &[1.0, 0.4, 0.4, 0.6], None);
    let r = evolve_quadrature(
        &VectorRequest::new(&p, Schedule::Thresholds(<[f64]>::to_vec(&[1.2, 1.0, 1.4, 1.1, 1.6, 1.3])), s[0]),
        &QuadratureParams::default(),
        Par::Seq,
        &Progress::off(),
    )
    .unwrap();
    let pi0 = etde::engine::markov::idle_distribution(&r.p_event, s[0]).pi_idle[0];
    let csma = Csma { persistence: vec![0.4; 10], model: NetworkModel::Bianchi };
    let back = csma.state_types(&[(pi0 / s[0], 5)]).delivery[0];
    assert!((back - s[0]).abs() < 1e-10, "{back} vs {}", s[0]);
    assert!(s[0] > 0.5 && s[0] < 1.0);
}

#[test]
fn the_stability_report_uses_rho_and_for_non_normal_a_also_the_norm() {
    let t = tempfile::tempdir().unwrap();
    let job = "[system]\nA = [[1.1, 0.6], [-0.3, 0.9]]\nnoise_cov = [[1.0, 0.4], [0.4, 0.6]]\n\
               [network]\nnodes = 5\npersistence = 0.4\nattempts = 10\n\
               [policy]\nkind = \"constant\"\np_event = 0.8\n[thresholds]\ndelays = 8\n";
    std::fs::write(t.path().join("j.toml"), job).unwrap();
    let (code, out, err) = etde(t.path(), &["thresholds", "j.toml", "-o", "j.h5"]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("Theorem 2") && out.contains("A is not normal"), "{out}");
    let f = hdf5::File::open(t.path().join("j.h5")).unwrap();
    let s: Vec<f64> = f.dataset("network/delivery").unwrap().read_raw().unwrap();
    let rho = 1.17f64.sqrt(); // eigenvalues 1 ± 0.3 i·√(…): |λ|² = det A = 0.99 + 0.18 = 1.17
    let lhs: f64 = f.dataset("stability/theorem2_lhs").unwrap().read_scalar().unwrap();
    assert!((lhs - (1.0 - 0.8 * s[0]) * rho * rho).abs() < 1e-12, "{lhs}");
    let norm2: f64 = f.dataset("system/norm2").unwrap().read_scalar().unwrap();
    let lhs_n: f64 = f.dataset("norm/stability/theorem2_lhs").unwrap().read_scalar().unwrap();
    assert!((lhs_n - (1.0 - 0.8 * s[0]) * norm2 * norm2).abs() < 1e-12, "{lhs_n}");
}

#[test]
fn majorize_writes_rearranged_cdfs_that_majorize_the_plain_ones() {
    let t = tempfile::tempdir().unwrap();
    // Isotropic and centred at d = 0: the rearrangement is φ_0 itself.
    let job = "[system]\nA = [[1.1, 0.6], [-0.3, 0.9]]\nnoise_cov = [[0.8, 0.0], [0.0, 0.8]]\n\
               [network]\npersistence = 1.0\nbusy = 0.5\n[thresholds]\nvalues = [1.2, 1.0, 1.4]\n";
    std::fs::write(t.path().join("j.toml"), job).unwrap();
    let (code, _, err) = etde(t.path(), &["majorize", "-q", "j.toml", "-o", "j.h5"]);
    assert_eq!(code, 0, "{err}");
    let f = hdf5::File::open(t.path().join("j.h5")).unwrap();
    let get = |p: &str| -> Vec<f64> { f.dataset(p).unwrap().read_raw().unwrap() };
    // Rows d = 0..3 of R radii each, as in 1-D.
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
        let exact = 1.0 - (-r[k] * r[k] / 1.6).exp();
        assert!((c0[k] - exact).abs() < 1e-3, "r = {}: {} vs {exact}", r[k], c0[k]);
        assert!((c0[k] - exact).abs() <= 10.0 * e0[k] + 1e-6, "estimate {:e}", e0[k]);
    }
    for d in 1..=3 {
        let plain = row(&ball, d);
        let rearr = row(&cdf, d);
        let err = row(&cdf_err, d);
        for k in 0..plain.len() {
            assert!(
                rearr[k] >= plain[k] - 10.0 * err[k] - 1e-6,
                "d = {d}, k = {k}: {} < {}",
                rearr[k],
                plain[k]
            );
            if k > 0 {
                assert!(rearr[k] >= rearr[k - 1]);
            }
        }
    }
}

#[test]
fn the_simulator_in_fixed_delivery_check_mode_agrees_with_the_quadrature() {
    // `simulate` (a separate implementation: plant, controller, sensor copy
    // of the predictor, trigger) with network.delivery = s delivers each
    // event with probability s independently: the density evolution's
    // model exactly, so the simulated event frequency per delay must match.
    let t = tempfile::tempdir().unwrap();
    let sys = "[system]\nA = [[1.1, 0.6], [-0.3, 0.9]]\nnoise_cov = [[1.0, 0.4], [0.4, 0.6]]\n";
    let th = "[thresholds]\nvalues = [1.2, 1.0, 1.4, 1.1, 1.6, 1.3]\n";
    std::fs::write(
        t.path().join("s.toml"),
        format!("{sys}[network]\nnodes = 1\ndelivery = 0.5\n{th}[simulate]\nperiods = 100000\nreplications = 32\nseed = 9\nmax_delay = 20\n"),
    )
    .unwrap();
    let (code, _, err) = etde(t.path(), &["simulate", "-q", "s.toml", "-o", "s.h5"]);
    assert_eq!(code, 0, "{err}");
    let f = hdf5::File::open(t.path().join("s.h5")).unwrap();
    let p: Vec<f64> = f.dataset("simulation/p_event").unwrap().read_raw().unwrap();
    let se: Vec<f64> = f.dataset("simulation/p_event_se").unwrap().read_raw().unwrap();
    let q = evolve_quadrature(
        &VectorRequest::new(
            &plant(2, &[1.1, 0.6, -0.3, 0.9], &[1.0, 0.4, 0.4, 0.6], None),
            Schedule::Thresholds(<[f64]>::to_vec(&[1.2, 1.0, 1.4, 1.1, 1.6, 1.3])),
            0.5,
        ),
        &QuadratureParams::default(),
        Par::Rayon,
        &Progress::off(),
    )
    .unwrap();
    for d in 0..6 {
        let z = (p[d] - q.p_event[d]) / se[d];
        assert!(z.abs() < 4.0, "d = {}: simulated {} ± {} vs {}", d + 1, p[d], se[d], q.p_event[d]);
        assert!(se[d] < 3e-3);
    }
}
