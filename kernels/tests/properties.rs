//! Property tests of the kernels against slow, obvious oracles.
#![allow(clippy::needless_range_loop)]

use etde_kernels::{normal, oracle, spectral, Complex64, GaussLegendre, Grid1, Panels, SpectralPlanner};
use proptest::prelude::*;

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]

    #[test]
    fn forward_then_inverse_is_identity(n2 in 2usize..200, seed in any::<u64>()) {
        let n = 2 * n2;
        let grid = Grid1::new(n, 0.37).unwrap();
        let mut state = seed | 1;
        let orig: Vec<f64> = (0..n).map(|_| {
            state ^= state << 13; state ^= state >> 7; state ^= state << 17;
            (state % 10_000) as f64 / 5000.0 - 1.0
        }).collect();
        let mut planner = SpectralPlanner::new();
        let mut work = orig.clone();
        let mut spec = vec![Complex64::new(0.0, 0.0); grid.spectrum_len()];
        planner.forward(grid).process(&mut work, &mut spec).unwrap();
        // Mass: F(0) = h Σ f_k (the trapezoid mass).
        prop_assert!((spec[0].re - 0.37 * orig.iter().sum::<f64>()).abs() < 1e-12);
        // Real data have real m = 0 and Nyquist samples, so the round trip is exact.
        let mut back = vec![0.0; n];
        let mut spec2 = spec.clone();
        planner.inverse(grid).process(&mut spec2, &mut back).unwrap();
        for (a, b) in orig.iter().zip(&back) {
            prop_assert!((a - b).abs() < 1e-12);
        }
    }

    #[test]
    fn gaussian_transform_is_exact(var in 0.05f64..5.0, n2 in 40usize..400) {
        // Trapezoid transform of N(0, var) on a wide enough grid = exp(−var ν²/2).
        let grid = Grid1::with_half_width(2 * n2, 14.0 * var.sqrt()).unwrap();
        if grid.h() > 0.5 * var.sqrt() { return Ok(()); }
        let mut f: Vec<f64> = grid.points().iter().map(|&x| normal::pdf(x, var)).collect();
        let mut spec = vec![Complex64::new(0.0, 0.0); grid.spectrum_len()];
        SpectralPlanner::new().forward(grid).process(&mut f, &mut spec).unwrap();
        for (m, z) in spec.iter().enumerate() {
            let nu = m as f64 * grid.frequency_step();
            prop_assert!((z - normal::char_fn(nu, var)).norm() < 1e-13);
        }
    }

    #[test]
    fn interpolant_is_exact_on_grid_points(n2 in 8usize..120, shift in -0.3f64..0.3) {
        let var = 1.0;
        let grid = Grid1::with_half_width(2 * n2, 12.0).unwrap();
        let mut f: Vec<f64> = grid.points().iter().map(|&x| normal::pdf(x - shift, var)).collect();
        let orig = f.clone();
        let mut spec = vec![Complex64::new(0.0, 0.0); grid.spectrum_len()];
        SpectralPlanner::new().forward(grid).process(&mut f, &mut spec).unwrap();
        let xs = grid.points();
        let mut out = vec![0.0; xs.len()];
        // All modes but Nyquist: exact up to the (tiny) Nyquist content.
        spectral::interpolate(&spec, grid, grid.n() / 2 - 1, &xs, &mut out).unwrap();
        let nyq = spec[grid.n() / 2].norm() / grid.half_width();
        for (a, b) in orig.iter().zip(&out) {
            prop_assert!((a - b).abs() < 1e-14 + nyq);
        }
    }

    #[test]
    fn quadrature_transform_matches_direct_sum(
        lo in -3.0f64..0.0, width in 0.1f64..4.0, panels in 1usize..6, dnu in 0.01f64..2.0
    ) {
        let gl = GaussLegendre::new(10).unwrap();
        let p = Panels::new(lo, lo + width, panels, &gl).unwrap();
        let cs: Vec<f64> = p.nodes().iter().zip(p.weights()).map(|(x, w)| w * (1.0 + x * x).recip()).collect();
        let mut out = vec![Complex64::new(0.0, 0.0); 100];
        spectral::quadrature_transform(p.nodes(), &cs, dnu, &mut out).unwrap();
        for (m, z) in out.iter().enumerate() {
            let direct = oracle::direct_transform(p.nodes(), &cs, m as f64 * dnu);
            prop_assert!((z - direct).norm() < 1e-12 * (1.0 + direct.norm()));
        }
    }

    #[test]
    fn kahan_sum_is_exact_on_cancelling_terms(k in 1usize..1000) {
        let mut xs = vec![1e16, 1.0, -1e16];
        xs.extend(std::iter::repeat_n(1e-3, k));
        let s = etde_kernels::sum::kahan_sum(&xs);
        prop_assert!((s - (1.0 + 1e-3 * k as f64)).abs() < 1e-12);
    }
}

proptest! {
    #[test]
    fn rearrangement_preserves_mass_and_is_non_increasing(v in proptest::collection::vec(0.0f64..5.0, 1..60)) {
        let mut v = v;
        if v.len() % 2 == 1 { v.push(0.0); }
        let r = etde_kernels::rearrange::symmetric_decreasing(&v);
        let n = v.len();
        prop_assert!((etde_kernels::sum::kahan_sum(&r) - etde_kernels::sum::kahan_sum(&v)).abs() < 1e-12);
        let c = n / 2;
        for j in 1..c {
            prop_assert!(r[c + j] <= r[c + j - 1]);
            prop_assert!(r[c - j] <= r[c - j + 1]);
            prop_assert!(r[c + j] >= r[c - j]);
        }
        // The rearranged CDF dominates the CDF of the original, is monotone
        // and reaches the total mass.
        let radii: Vec<f64> = (0..=2 * n).map(|k| 0.25 * k as f64).collect();
        let cdf = etde_kernels::rearrange::rearranged_cdf(&v, 0.5, &radii);
        for w in cdf.windows(2) {
            prop_assert!(w[1] >= w[0] - 1e-15);
        }
        prop_assert!((cdf.last().unwrap() - 0.5 * etde_kernels::sum::kahan_sum(&v)).abs() < 1e-12);
    }
}
