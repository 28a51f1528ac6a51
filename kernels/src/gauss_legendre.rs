//! Gauss–Legendre rules and composite panels.

use crate::KernelError;

/// An `n`-point Gauss–Legendre rule on `[−1, 1]` (exact for polynomials of
/// degree `≤ 2n − 1`).
#[derive(Debug, Clone)]
pub struct GaussLegendre {
    nodes: Vec<f64>,
    weights: Vec<f64>,
}

impl GaussLegendre {
    /// The rule with `n ≥ 1` nodes, by Newton iteration on `P_n`.
    pub fn new(n: usize) -> Result<Self, KernelError> {
        if n == 0 || n > 512 {
            return Err(KernelError::OutOfRange {
                what: "Gauss-Legendre nodes",
                value: n as f64,
                range: "1..=512",
            });
        }
        let mut nodes = vec![0.0; n];
        let mut weights = vec![0.0; n];
        let nf = n as f64;
        for i in 0..n.div_ceil(2) {
            // Tricomi's initial guess for the i-th largest root.
            let mut x = (std::f64::consts::PI * (i as f64 + 0.75) / (nf + 0.5)).cos();
            let mut dp = 1.0;
            for _ in 0..100 {
                let (p, d) = legendre_and_derivative(n, x);
                dp = d;
                let dx = p / d;
                x -= dx;
                if dx.abs() < 1e-16 {
                    break;
                }
            }
            let (_, d) = legendre_and_derivative(n, x);
            dp = if d.is_finite() { d } else { dp };
            let w = 2.0 / ((1.0 - x * x) * dp * dp);
            nodes[i] = -x;
            nodes[n - 1 - i] = x;
            weights[i] = w;
            weights[n - 1 - i] = w;
        }
        if n % 2 == 1 {
            nodes[n / 2] = 0.0;
        }
        Ok(Self { nodes, weights })
    }

    /// Nodes in `[−1, 1]`, increasing.
    pub fn nodes(&self) -> &[f64] {
        &self.nodes
    }

    /// Weights (sum to 2).
    pub fn weights(&self) -> &[f64] {
        &self.weights
    }
}

fn legendre_and_derivative(n: usize, x: f64) -> (f64, f64) {
    let (mut p0, mut p1) = (1.0, x);
    for k in 2..=n {
        let kf = k as f64;
        let p2 = ((2.0 * kf - 1.0) * x * p1 - (kf - 1.0) * p0) / kf;
        p0 = p1;
        p1 = p2;
    }
    if n == 0 {
        return (1.0, 0.0);
    }
    let d = n as f64 * (x * p1 - p0) / (x * x - 1.0);
    (p1, d)
}

/// Composite Gauss–Legendre nodes and weights on `[a, b]`: `panels` equal
/// panels of one rule each.
#[derive(Debug, Clone)]
pub struct Panels {
    nodes: Vec<f64>,
    weights: Vec<f64>,
}

impl Panels {
    /// `panels ≥ 1` equal panels of `rule` on `[a, b]` (`a ≤ b`).
    pub fn new(a: f64, b: f64, panels: usize, rule: &GaussLegendre) -> Result<Self, KernelError> {
        if !(a.is_finite() && b.is_finite() && a <= b) {
            return Err(KernelError::OutOfRange {
                what: "panel interval length b − a",
                value: b - a,
                range: "[0, ∞), finite ends",
            });
        }
        let panels = panels.max(1);
        let w = (b - a) / panels as f64;
        let q = rule.nodes().len();
        let mut nodes = Vec::with_capacity(panels * q);
        let mut weights = Vec::with_capacity(panels * q);
        for p in 0..panels {
            let lo = a + p as f64 * w;
            let mid = lo + 0.5 * w;
            for (t, wt) in rule.nodes().iter().zip(rule.weights()) {
                nodes.push(mid + 0.5 * w * t);
                weights.push(0.5 * w * wt);
            }
        }
        Ok(Self { nodes, weights })
    }

    /// Quadrature nodes.
    pub fn nodes(&self) -> &[f64] {
        &self.nodes
    }

    /// Quadrature weights.
    pub fn weights(&self) -> &[f64] {
        &self.weights
    }

    /// `Σ w_q f(x_q)`.
    pub fn integrate(&self, f: impl Fn(f64) -> f64) -> f64 {
        self.nodes.iter().zip(&self.weights).map(|(&x, &w)| w * f(x)).sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exact_for_polynomials_up_to_degree_2n_minus_1() {
        for n in 1..=40 {
            let gl = GaussLegendre::new(n).unwrap();
            for deg in 0..=(2 * n - 1) {
                let got: f64 = gl.nodes().iter().zip(gl.weights()).map(|(x, w)| w * x.powi(deg as i32)).sum();
                let exact = if deg % 2 == 1 { 0.0 } else { 2.0 / (deg as f64 + 1.0) };
                assert!((got - exact).abs() < 2e-14, "n={n} deg={deg} got={got}");
            }
        }
    }

    #[test]
    fn panels_integrate_smooth_function() {
        let gl = GaussLegendre::new(12).unwrap();
        let p = Panels::new(-1.0, 2.0, 5, &gl).unwrap();
        let got = p.integrate(|x| (3.0 * x).cos());
        let exact = ((6.0f64).sin() + (3.0f64).sin()) / 3.0;
        assert!((got - exact).abs() < 1e-15);
    }

    #[test]
    fn known_three_point_rule() {
        let gl = GaussLegendre::new(3).unwrap();
        let r = (0.6f64).sqrt();
        assert!((gl.nodes()[2] - r).abs() < 1e-16);
        assert!((gl.weights()[1] - 8.0 / 9.0).abs() < 1e-15);
    }
}
