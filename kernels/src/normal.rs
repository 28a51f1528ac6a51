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

/// `∫_{−r}^{r} x² N(0, var)(x) dx` in closed form.
pub fn central_second_moment(r: f64, var: f64) -> f64 {
    if r <= 0.0 {
        return 0.0;
    }
    var * (central_mass(r, var) - 2.0 * r * pdf(r, var))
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
}
