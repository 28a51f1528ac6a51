//! Slow, obvious implementations used as test oracles and bench baselines.

use crate::sum::KahanSum;
use crate::{normal, Complex64, Grid1};

/// `Σ_q c_q e^{−iνx_q}` with one `sin_cos` per term.
pub fn direct_transform(xs: &[f64], cs: &[f64], nu: f64) -> Complex64 {
    let mut acc = Complex64::new(0.0, 0.0);
    for (&x, &c) in xs.iter().zip(cs) {
        let (s, co) = (nu * x).sin_cos();
        acc += Complex64::new(c * co, -c * s);
    }
    acc
}

/// Direct O(N·M) evaluation of `∫ f(x) N(y − a x; var) dx` by the trapezoid
/// rule on `grid`, at each `y` of `ys`.
pub fn direct_gaussian_convolution(grid: Grid1, f: &[f64], a: f64, var: f64, ys: &[f64]) -> Vec<f64> {
    let h = grid.h();
    ys.iter()
        .map(|&y| {
            let mut acc = KahanSum::default();
            for (k, &fk) in f.iter().enumerate() {
                acc.add(h * fk * normal::pdf(y - a * grid.x(k), var));
            }
            acc.value()
        })
        .collect()
}
