//! The normal distribution in closed form (the oracle for everything Gaussian).
//!
//! `erf`/`erfc` come from `libm` (a port of the FreeBSD/musl routines,
//! accurate to about one ulp). statrs's `erfc` was tried first and is off by
//! 2.7e-11 at `1/√2` (0.3173105078901144 against 0.3173105078629141), too
//! coarse for the 1e-10 targets.

use std::f64::consts::{FRAC_1_SQRT_2, PI};

/// The complementary error function (libm, about one ulp).
pub fn erfc(x: f64) -> f64 {
    libm::erfc(x)
}

/// Density of `N(0, var)` at `x`.
pub fn pdf(x: f64, var: f64) -> f64 {
    (-0.5 * x * x / var).exp() / (2.0 * PI * var).sqrt()
}

/// `P(|X| > r)` for `X ~ N(0, var)`, accurate in the far tail.
pub fn two_sided_tail(r: f64, var: f64) -> f64 {
    if r <= 0.0 {
        return 1.0;
    }
    erfc(r * FRAC_1_SQRT_2 / var.sqrt())
}

/// `P(|X| ≤ r)` for `X ~ N(0, var)`.
pub fn central_mass(r: f64, var: f64) -> f64 {
    if r <= 0.0 {
        return 0.0;
    }
    libm::erf(r * FRAC_1_SQRT_2 / var.sqrt())
}

/// `∫_{−r}^{r} x² N(0, var)(x) dx` in closed form; see
/// [`central_second_moment_z`].
pub fn central_second_moment(r: f64, var: f64) -> f64 {
    if r <= 0.0 {
        return 0.0;
    }
    central_second_moment_z(r, r / var.sqrt())
}

/// `∫_{−r}^{r} x² N(0, var)(x) dx` from `r` and `z = r/√var` (so that a
/// variance beyond f64 can be passed through its `z`). For `z ≥ 2` the
/// closed form `(r/z)² [erf(z/√2) − 2zφ(z)]`; below, where that cancels (to
/// `√(2/π) r² z/3` as `z → 0`), the alternating series
/// `√(2/π) r² z Σ_n (−z²/2)^n/(n! (2n+3))`, which keeps the relative
/// accuracy at any small `z` (nothing underflows before `r² z` itself).
pub fn central_second_moment_z(r: f64, z: f64) -> f64 {
    if r <= 0.0 || z <= 0.0 {
        return 0.0;
    }
    if z >= 2.0 {
        let scale = r / z;
        return scale * scale * (libm::erf(z * FRAC_1_SQRT_2) - 2.0 * z * pdf(z, 1.0));
    }
    let z2 = z * z;
    let (mut term, mut sum) = (1.0, 0.0);
    for n in 0..60 {
        let t = term / (2 * n + 3) as f64;
        sum += t;
        if t.abs() <= 1e-17 * sum.abs() {
            break;
        }
        term *= -0.5 * z2 / (n + 1) as f64;
    }
    (2.0 / PI).sqrt() * r * r * z * sum
}

/// Characteristic function `E e^{−iνX} = exp(−var·ν²/2)` of `N(0, var)`.
pub fn char_fn(nu: f64, var: f64) -> f64 {
    (-0.5 * var * nu * nu).exp()
}

/// The frequency beyond which `char_fn(·, var) < eps`.
pub fn band_limit(var: f64, eps: f64) -> f64 {
    (2.0 * (1.0 / eps).ln() / var).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn known_values() {
        // P(|Z| > 1) for Z ~ N(0,1): erfc(1/√2), 0.31731050786291415 (mpmath, 30 digits: 0.3173105078629141028;
        // the public reference table gives 0.31731050786291415).
        let v = two_sided_tail(1.0, 1.0);
        assert!((v - 0.317_310_507_862_914_1).abs() < 3e-16, "{v}");
        // Far tail keeps relative accuracy: P(|Z| > 10) = 1.5239706e-23.
        let t = two_sided_tail(10.0, 1.0);
        assert!((t / 1.523_970_604_832_105e-23 - 1.0).abs() < 1e-12, "{t}");
        assert!((central_mass(1.0, 1.0) + v - 1.0).abs() < 1e-16);
    }

    #[test]
    fn second_moment_matches_quadrature() {
        // Slow oracle: midpoint rule with 2e5 cells.
        let (r, var) = (1.3, 2.5);
        let m = 200_000;
        let hh = 2.0 * r / m as f64;
        let mut acc = 0.0;
        for k in 0..m {
            let x = -r + (k as f64 + 0.5) * hh;
            acc += x * x * pdf(x, var) * hh;
        }
        assert!((acc - central_second_moment(r, var)).abs() < 1e-10);
    }

    #[test]
    fn second_moment_keeps_its_relative_accuracy() {
        // Where the closed form still has its digits (z = 1.5, 1.9, just below
        // the switch at 2) the series agrees with it.
        for z in [1.5, 1.9, 2.0 - 1e-12] {
            let series = central_second_moment(z, 1.0);
            let closed = central_mass(z, 1.0) - 2.0 * z * pdf(z, 1.0);
            assert!((series / closed - 1.0).abs() < 1e-14, "z = {z}: {series} {closed}");
        }
        // Small z: the leading term √(2/π) z³/3 (next term −z⁵/10 relative z²·3/10).
        let z = 1e-6;
        let m = central_second_moment(z, 1.0);
        let lead = (2.0 / PI).sqrt() * z * z * z / 3.0;
        assert!((m / lead - 1.0).abs() < 1e-12, "{m} {lead}");
        // z³ below the smallest double while r² z is not (a far threshold
        // late in a long horizon): r = 60, var = 1e300.
        let (r, var) = (60.0, 1e300_f64);
        let want = (2.0 / PI).sqrt() * r * r * (r / var.sqrt()) / 3.0;
        let got = central_second_moment(r, var);
        assert!(got > 0.0 && (got / want - 1.0).abs() < 1e-14, "{got:e} vs {want:e}");
        // And through z alone, for a variance beyond f64 (1e400).
        let got = central_second_moment_z(r, r * 1e-200);
        let want = (2.0 / PI).sqrt() * r * r * r * 1e-200 / 3.0;
        assert!((got / want - 1.0).abs() < 1e-14, "{got:e} vs {want:e}");
        // Slow oracle at z = 0.5: midpoint rule, 2e5 cells (error ~1e-12 relative).
        let (r, var) = (0.5, 1.0);
        let mm = 200_000;
        let hh = 2.0 * r / mm as f64;
        let acc: f64 = (0..mm).map(|k| -r + (k as f64 + 0.5) * hh).map(|x| x * x * pdf(x, var) * hh).sum();
        assert!((acc / central_second_moment(r, var) - 1.0).abs() < 1e-9);
    }
}
