//! The density evolution of an order-n plant as an exact Gaussian mixture
//! plus quadrature on the balls (src/engine/vector/README.md, "Two
//! deterministic engines": only the part inside the ball needs
//! discretising).
//!
//! Write `T` for "push by A, add N(0, Σw)": `T N(μ, C) = N(Aμ, ACAᵀ + Σw)`
//! exactly. With `Q_m = Σ_{j<m} A^j Σw A^jᵀ`,
//! `φ_d = [(1 − s) T φ_{d−1} + s T(1_{ball_d} φ_{d−1})] / (1 − p_d s)`
//! unrolls to
//! `φ_d = g_d N(0, Q_{d+1}) + Σ_{k<d} Σ_i m_{k,i} N(A^{d−k} x_{k,i}, Q_{d−k})`,
//! where `x_{k,i}` are the quadrature nodes of ball `k + 1` and
//! `m_{k,i} = w_i φ_k(x_{k,i})` (times the normalisations). Nothing leaves a
//! domain (there is none); the only discretisation is the ball quadrature,
//! whose error is estimated by a refined rule. Every term is positive, so
//! densities and probabilities keep their relative accuracy.

use super::ball::BallRule;
use super::plant::VectorPlant;
use crate::error::EtdeError;
use nalgebra::DMatrix;

/// Powers of A and the covariances `Q_m` with what a Gaussian density
/// needs, per age m.
#[derive(Debug, Clone)]
struct Ages {
    a_pow: Vec<DMatrix<f64>>,
    q: Vec<DMatrix<f64>>,
    /// `L_m⁻¹` (`Q_m = L_m L_mᵀ`), m ≥ 1.
    linv: Vec<DMatrix<f64>>,
    /// `L_m⁻¹ A^m`.
    mlin: Vec<DMatrix<f64>>,
    /// `1 / ((2π)^{n/2} det L_m)`.
    norm: Vec<f64>,
}

impl Ages {
    fn new(plant: &VectorPlant) -> Self {
        let n = plant.n();
        let id = DMatrix::identity(n, n);
        Self {
            a_pow: vec![id.clone()],
            q: vec![DMatrix::zeros(n, n)],
            linv: vec![id.clone()],
            mlin: vec![id],
            norm: vec![f64::NAN],
        }
    }

    fn ensure(&mut self, plant: &VectorPlant, m: usize) -> Result<(), EtdeError> {
        let n = plant.n();
        while self.q.len() <= m {
            let k = self.q.len();
            let prev = &self.a_pow[k - 1];
            let q = &self.q[k - 1] + prev * plant.noise_cov() * prev.transpose();
            let a_pow = prev * plant.a();
            if q.iter().chain(a_pow.iter()).any(|x| !x.is_finite()) {
                return Err(EtdeError::Numerics(format!(
                    "A^{k} or its covariance overflows (ρ(A) = {}): shorten the horizon",
                    plant.spectral_radius()
                )));
            }
            let l = q.clone().cholesky().map(|c| c.l()).ok_or_else(|| {
                EtdeError::Numerics(format!("the covariance Q_{k} lost positive definiteness in rounding"))
            })?;
            let det: f64 = (0..n).map(|i| l[(i, i)]).product();
            let linv = l.try_inverse().ok_or_else(|| EtdeError::Numerics(format!("Q_{k} is singular")))?;
            self.mlin.push(&linv * &a_pow);
            self.linv.push(linv);
            self.norm.push(1.0 / ((std::f64::consts::TAU).powf(n as f64 / 2.0) * det));
            self.q.push(q);
            self.a_pow.push(a_pow);
        }
        Ok(())
    }
}

/// The filter of one step with total mass `mass` and `inside` of it in the
/// ball: the event probability and the normaliser `(1 − s) mass + s inside`
/// of `(1 − s) T φ + s T(1_ball φ)`; `d` (the new delay) names the step in
/// the error when nothing is left.
pub(crate) fn filter(mass: f64, inside: f64, s: f64, d: usize) -> Result<(f64, f64), EtdeError> {
    let p = ((mass - inside) / mass).clamp(0.0, 1.0);
    let denom = (1.0 - s) * mass + s * inside.min(mass);
    if !(denom > 0.0 && denom.is_finite()) {
        return Err(EtdeError::Numerics(format!(
            "step d = {d}: every event is delivered (s = {s}) and no mass is inside the ball: the filtered density vanishes"
        )));
    }
    Ok((p, denom))
}

/// The inverse entries `(C⁻¹_aa, C⁻¹_ab, C⁻¹_bb)` and the normalisation
/// `1 / (2π √det C)` of a 2×2 covariance `[p, r; r, t]`, through the
/// correlation so that nothing overflows for variances up to the largest
/// double (`p t` itself overflows from 1e154 on).
fn block_inverse([p, r, t]: [f64; 3]) -> (f64, f64, f64, f64) {
    let (sp, st) = (p.sqrt(), t.sqrt());
    let rho = r / sp / st;
    let one = 1.0 - rho * rho;
    (1.0 / p / one, -rho / sp / st / one, 1.0 / t / one, 1.0 / (std::f64::consts::TAU * sp * st * one.sqrt()))
}

/// The nodes of one ball and their masses.
#[derive(Debug, Clone)]
struct Part {
    x: Vec<f64>,
    m: Vec<f64>,
    /// `k`: the part holds `1_{ball_{k+1}} φ_k`; its age in `φ_d` is `d − k`.
    k: usize,
}

/// `φ_d` of an order-n plant as a Gaussian mixture.
#[derive(Debug, Clone)]
pub struct Mixture {
    plant: VectorPlant,
    ages: Ages,
    g: f64,
    parts: Vec<Part>,
    d: usize,
}

fn mat_vec(m: &DMatrix<f64>, x: &[f64], out: &mut [f64]) {
    let n = x.len();
    for i in 0..n {
        let mut s = 0.0;
        for j in 0..n {
            s += m[(i, j)] * x[j];
        }
        out[i] = s;
    }
}

impl Mixture {
    /// `φ_0 = N(0, Σw)`.
    pub fn new(plant: &VectorPlant) -> Result<Self, EtdeError> {
        let mut ages = Ages::new(plant);
        ages.ensure(plant, 2)?;
        Ok(Self { plant: plant.clone(), ages, g: 1.0, parts: Vec::new(), d: 0 })
    }

    /// The current delay d.
    pub fn delay(&self) -> usize {
        self.d
    }

    /// The plant.
    pub fn plant(&self) -> &VectorPlant {
        &self.plant
    }

    /// Mixture components: Gaussians with the current count of nodes.
    pub fn components(&self) -> usize {
        1 + self.parts.iter().map(|p| p.m.len()).sum::<usize>()
    }

    /// `φ_d` at the points `ys` (n per point).
    pub fn density(&self, ys: &[f64]) -> Vec<f64> {
        use rayon::prelude::*;
        let n = self.plant.n();
        let d = self.d;
        // Source centres in the whitened coordinates of their age.
        struct Src {
            age: usize,
            v: Vec<f64>,
            c: Vec<f64>,
        }
        let mut srcs = Vec::with_capacity(self.parts.len() + 1);
        srcs.push(Src { age: d + 1, v: vec![0.0; n], c: vec![self.g * self.ages.norm[d + 1]] });
        for p in &self.parts {
            let age = d - p.k;
            let mut v = vec![0.0; p.x.len()];
            for (x, o) in p.x.chunks_exact(n).zip(v.chunks_exact_mut(n)) {
                mat_vec(&self.ages.mlin[age], x, o);
            }
            let c = p.m.iter().map(|m| m * self.ages.norm[age]).collect();
            srcs.push(Src { age, v, c });
        }
        ys.par_chunks(n)
            .map(|y| {
                let mut z = vec![0.0; n];
                let mut total = 0.0;
                let mut last_age = usize::MAX;
                for s in &srcs {
                    if s.age != last_age {
                        mat_vec(&self.ages.linv[s.age], y, &mut z);
                        last_age = s.age;
                    }
                    for (v, c) in s.v.chunks_exact(n).zip(&s.c) {
                        let mut r2 = 0.0;
                        for i in 0..n {
                            let t = z[i] - v[i];
                            r2 += t * t;
                        }
                        total += c * (-0.5 * r2).exp();
                    }
                }
                total
            })
            .collect()
    }

    /// `∫_{xᵀWx ≤ Δ²} φ_d` by the rule (W: the trigger weight, or I for
    /// radial CDFs).
    pub fn inside(&self, delta: f64, weight: &DMatrix<f64>, rule: &BallRule) -> f64 {
        let (x, w) = rule.on_ellipsoid(delta, weight);
        self.density(&x).iter().zip(&w).map(|(f, w)| f * w).sum()
    }

    /// Total mass (1 up to rounding: each step renormalises).
    fn mass(&self) -> f64 {
        self.g + self.parts.iter().map(|p| p.m.iter().sum::<f64>()).sum::<f64>()
    }

    /// Mean and covariance of `φ_d` (exact for the mixture).
    pub fn moments(&self) -> (Vec<f64>, DMatrix<f64>) {
        let n = self.plant.n();
        let d = self.d;
        let mut mean = vec![0.0; n];
        let mut second = &self.ages.q[d + 1] * self.g;
        let mut y = vec![0.0; n];
        for p in &self.parts {
            let age = d - p.k;
            let mut msum = 0.0;
            for (x, &m) in p.x.chunks_exact(n).zip(&p.m) {
                mat_vec(&self.ages.a_pow[age], x, &mut y);
                msum += m;
                for i in 0..n {
                    mean[i] += m * y[i];
                    for j in 0..n {
                        second[(i, j)] += m * y[i] * y[j];
                    }
                }
            }
            second += &self.ages.q[age] * msum;
        }
        let mass = self.mass();
        let mut cov = second / mass;
        for v in mean.iter_mut() {
            *v /= mass;
        }
        for i in 0..n {
            for j in 0..n {
                cov[(i, j)] -= mean[i] * mean[j];
            }
        }
        (mean, cov)
    }

    /// One step: `p_{d+1} = P_{φ_d}(xᵀWx > Δ²)`, then `φ_{d+1}` for the
    /// delivery probability `s`. Returns the event probability.
    pub fn step(&mut self, delta: f64, s: f64, rule: &BallRule) -> Result<f64, EtdeError> {
        self.ages.ensure(&self.plant, self.d + 2)?;
        let (x, w) = rule.on_ellipsoid(delta, self.plant.weight());
        let f = self.density(&x);
        let mu: Vec<f64> = f.iter().zip(&w).map(|(f, w)| f * w).collect();
        let inside: f64 = mu.iter().sum();
        let mass = self.mass();
        let (p, denom) = filter(mass, inside, s, self.d + 1)?;
        let keep = (1.0 - s) / denom;
        self.g *= keep;
        for p in &mut self.parts {
            p.m.iter_mut().for_each(|m| *m *= keep);
        }
        self.parts.retain(|p| p.m.iter().any(|&m| m > 0.0));
        if s > 0.0 {
            let c = s / denom;
            self.parts.push(Part { x, m: mu.iter().map(|m| m * c).collect(), k: self.d });
        }
        self.d += 1;
        Ok(p)
    }

    /// The 2-D marginal of `φ_d` on axes `(a, b)` at the grid `xs × ys`
    /// (row-major, `xs` along the first axis): exact marginals of the
    /// mixture's Gaussians.
    pub(crate) fn marginal2(&self, a: usize, b: usize, xs: &[f64], ys: &[f64]) -> Vec<f64> {
        use rayon::prelude::*;
        let n = self.plant.n();
        let d = self.d;
        let sub = |q: &DMatrix<f64>| [q[(a, a)], q[(a, b)], q[(b, b)]];
        // Per age: the 2×2 block's inverse entries and normalisation.
        let block = |age: usize| block_inverse(sub(&self.ages.q[age]));
        // (mean along a, mean along b, mass, block of its age)
        type Comp = (f64, f64, f64, (f64, f64, f64, f64));
        let mut comps: Vec<Comp> = vec![(0.0, 0.0, self.g, block(d + 1))];
        let mut y = vec![0.0; n];
        for p in &self.parts {
            let age = d - p.k;
            let bl = block(age);
            for (x, &m) in p.x.chunks_exact(n).zip(&p.m) {
                mat_vec(&self.ages.a_pow[age], x, &mut y);
                comps.push((y[a], y[b], m, bl));
            }
        }
        let mass = self.mass();
        xs.par_iter()
            .flat_map_iter(|&u| {
                let comps = &comps;
                ys.iter().map(move |&v| {
                    comps
                        .iter()
                        .map(|&(ma, mb, m, (iaa, iab, ibb, nrm))| {
                            let (du, dv) = (u - ma, v - mb);
                            m * nrm * (-0.5 * (iaa * du * du + 2.0 * iab * du * dv + ibb * dv * dv)).exp()
                        })
                        .sum::<f64>()
                        / mass
                })
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::block_inverse;

    #[test]
    fn block_inverse_stays_finite_for_huge_variances() {
        // C = s [1, ρ; ρ, 1]: C⁻¹ = [1, −ρ; −ρ, 1] / (s (1 − ρ²)), √det C = s √(1 − ρ²).
        for s in [1.0, 1e200, 1e300, 1e-300] {
            let (aa, ab, bb, nrm) = block_inverse([s, 0.5 * s, s]);
            let want = 1.0 / (s * 0.75);
            for (got, w) in [(aa, want), (ab, -0.5 * want), (bb, want)] {
                assert!((got / w - 1.0).abs() < 1e-14, "s = {s}: {got} vs {w}");
            }
            let wn = 1.0 / (std::f64::consts::TAU * s * 0.75f64.sqrt());
            assert!((nrm / wn - 1.0).abs() < 1e-14, "s = {s}: {nrm} vs {wn}");
        }
    }
}
