//! Quadrature on the unit ball of Rⁿ (n = 1, 2, 3), high order for smooth
//! integrands: Gauss–Legendre in the radius (with the rⁿ⁻¹ Jacobian in the
//! weights) times the trapezoid rule in the periodic angle (n = 2), or
//! Gauss–Legendre in cos θ times the trapezoid rule in the azimuth
//! (n = 3); n = 1 is Gauss–Legendre on [−1, 1]. The rule maps onto the
//! ellipsoid `{xᵀWx ≤ Δ²}` by `x = Δ L⁻ᵀ u` with `W = L Lᵀ`.

use crate::error::EtdeError;
use etde_kernels::{GaussLegendre, Panels};
use nalgebra::DMatrix;

/// A rule on the unit ball: points (row-major, n per point) and weights.
#[derive(Debug, Clone)]
pub struct BallRule {
    n: usize,
    points: Vec<f64>,
    weights: Vec<f64>,
}

fn gl01(k: usize) -> Result<(Vec<f64>, Vec<f64>), EtdeError> {
    let gl = GaussLegendre::new(k)?;
    let p = Panels::new(0.0, 1.0, 1, &gl)?;
    Ok((p.nodes().to_vec(), p.weights().to_vec()))
}

impl BallRule {
    /// A rule with `radial` Gauss–Legendre nodes in the radius and
    /// `angular` nodes around the circle (n = 2; n = 3 uses `angular / 2`
    /// in cos θ and `angular` in the azimuth).
    pub fn new(n: usize, radial: usize, angular: usize) -> Result<Self, EtdeError> {
        let mut points = Vec::new();
        let mut weights = Vec::new();
        match n {
            1 => {
                let gl = GaussLegendre::new(2 * radial)?;
                let p = Panels::new(-1.0, 1.0, 1, &gl)?;
                points.extend_from_slice(p.nodes());
                weights.extend_from_slice(p.weights());
            }
            2 => {
                let (r, wr) = gl01(radial)?;
                let h = std::f64::consts::TAU / angular as f64;
                for (ri, wi) in r.iter().zip(&wr) {
                    for j in 0..angular {
                        let t = h * j as f64;
                        points.extend_from_slice(&[ri * t.cos(), ri * t.sin()]);
                        weights.push(wi * ri * h);
                    }
                }
            }
            3 => {
                let (r, wr) = gl01(radial)?;
                let gl = GaussLegendre::new((angular / 2).max(2))?; // cos θ
                let pc = Panels::new(-1.0, 1.0, 1, &gl)?;
                let h = std::f64::consts::TAU / angular as f64;
                for (ri, wi) in r.iter().zip(&wr) {
                    for (c, wc) in pc.nodes().iter().zip(pc.weights()) {
                        let s = (1.0 - c * c).max(0.0).sqrt();
                        for j in 0..angular {
                            let t = h * j as f64;
                            points.extend_from_slice(&[ri * s * t.cos(), ri * s * t.sin(), ri * c]);
                            weights.push(wi * ri * ri * wc * h);
                        }
                    }
                }
            }
            _ => {
                return Err(EtdeError::Unsupported(format!(
                    "ball quadrature in {n} dimensions (n = 1, 2, 3; use numerics.method = \"particles\")"
                )))
            }
        }
        Ok(Self { n, points, weights })
    }

    /// Number of points.
    pub fn len(&self) -> usize {
        self.weights.len()
    }

    /// Whether the rule has no points (never for a built rule).
    pub fn is_empty(&self) -> bool {
        self.weights.is_empty()
    }

    /// The points and weights on `{xᵀWx ≤ Δ²}`, `W = L Lᵀ`.
    pub(crate) fn on_ellipsoid(&self, delta: f64, weight: &DMatrix<f64>) -> (Vec<f64>, Vec<f64>) {
        let n = self.n;
        let l = weight.clone().cholesky().map(|c| c.l()).unwrap_or_else(|| DMatrix::identity(n, n));
        // x = Δ L^{-T} u.
        let lt_inv = l.transpose().try_inverse().unwrap_or_else(|| DMatrix::identity(n, n));
        let det_l: f64 = (0..n).map(|i| l[(i, i)]).product();
        let scale = delta.powi(n as i32) / det_l;
        let mut pts = vec![0.0; self.points.len()];
        for (u, x) in self.points.chunks_exact(n).zip(pts.chunks_exact_mut(n)) {
            for i in 0..n {
                x[i] = delta * (0..n).map(|j| lt_inv[(i, j)] * u[j]).sum::<f64>();
            }
        }
        (pts, self.weights.iter().map(|w| w * scale).collect())
    }
}

/// Points (n per point), weights and each point's panel.
pub type Shells = (Vec<f64>, Vec<f64>, Vec<usize>);

/// A rule on the ball of radius `edges.last()` (W = I) with radial panels
/// between the `edges` (Gauss–Legendre, `per_panel` nodes each), so that
/// the masses inside every edge radius are partial sums: points, weights
/// and each point's panel.
pub fn shells(n: usize, edges: &[f64], per_panel: usize, angular: usize) -> Result<Shells, EtdeError> {
    let gl = GaussLegendre::new(per_panel)?;
    // Directions on the unit sphere and their weights.
    let mut dirs = Vec::new();
    let mut dw = Vec::new();
    let h = std::f64::consts::TAU / angular as f64;
    match n {
        1 => {
            dirs.extend_from_slice(&[1.0, -1.0]);
            dw.extend_from_slice(&[1.0, 1.0]);
        }
        2 => {
            for j in 0..angular {
                let t = h * j as f64;
                dirs.extend_from_slice(&[t.cos(), t.sin()]);
                dw.push(h);
            }
        }
        3 => {
            let gc = GaussLegendre::new((angular / 2).max(2))?;
            let pc = Panels::new(-1.0, 1.0, 1, &gc)?;
            for (c, wc) in pc.nodes().iter().zip(pc.weights()) {
                let sn = (1.0 - c * c).max(0.0).sqrt();
                for j in 0..angular {
                    let t = h * j as f64;
                    dirs.extend_from_slice(&[sn * t.cos(), sn * t.sin(), *c]);
                    dw.push(wc * h);
                }
            }
        }
        _ => return Err(EtdeError::Unsupported(format!("radial CDFs by quadrature in {n} dimensions"))),
    }
    let (mut pts, mut wts, mut panel) = (Vec::new(), Vec::new(), Vec::new());
    let mut lo = 0.0;
    for (k, &hi) in edges.iter().enumerate() {
        let p = Panels::new(lo, hi, 1, &gl)?;
        for (r, wr) in p.nodes().iter().zip(p.weights()) {
            for (u, w) in dirs.chunks_exact(n).zip(&dw) {
                pts.extend(u.iter().map(|x| x * r));
                wts.push(w * wr * r.powi(n as i32 - 1));
                panel.push(k);
            }
        }
        lo = hi;
    }
    Ok((pts, wts, panel))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rules_integrate_polynomials_and_gaussians_on_balls() {
        // Volume of the unit ball and ∫|x|² over it.
        for (n, vol, m2) in [
            (1usize, 2.0, 2.0 / 3.0),
            (2, std::f64::consts::PI, std::f64::consts::PI / 2.0),
            (3, 4.0 / 3.0 * std::f64::consts::PI, 4.0 * std::f64::consts::PI / 5.0),
        ] {
            let r = BallRule::new(n, 12, 24).unwrap();
            let v: f64 = r.weights.iter().sum();
            let s: f64 = r
                .points
                .chunks(n)
                .zip(&r.weights)
                .map(|(p, w)| w * p.iter().map(|x| x * x).sum::<f64>())
                .sum();
            assert!((v - vol).abs() < 1e-13 * vol, "n = {n}: {v} vs {vol}");
            assert!((s - m2).abs() < 1e-13 * m2, "n = {n}: {s} vs {m2}");
        }
        // P(|X| ≤ Δ) for X ~ N(0, I₂) is 1 − exp(−Δ²/2): a smooth integrand
        // converges spectrally.
        let r = BallRule::new(2, 20, 40).unwrap();
        let (x, w) = r.on_ellipsoid(1.7, &DMatrix::identity(2, 2));
        let p: f64 = x
            .chunks(2)
            .zip(&w)
            .map(|(p, w)| w * (-(p[0] * p[0] + p[1] * p[1]) / 2.0).exp() / std::f64::consts::TAU)
            .sum();
        let exact = 1.0 - (-1.7f64 * 1.7 / 2.0).exp();
        assert!((p - exact).abs() < 4e-15, "{p} vs {exact}");
        // An ellipse xᵀWx ≤ Δ² has area πΔ²/sqrt(det W).
        let wm = DMatrix::from_row_slice(2, 2, &[2.0, 0.5, 0.5, 1.0]);
        let (_, w) = r.on_ellipsoid(1.5, &wm);
        let area: f64 = w.iter().sum();
        let exact = std::f64::consts::PI * 2.25 / (1.75f64).sqrt();
        assert!((area - exact).abs() < 1e-13 * exact);
    }
}
