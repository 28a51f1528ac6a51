//! `φ_d` of an order-n plant (n = 2, 3) on a lattice in a fitted frame,
//! one step at a time.
//!
//! State: the spectrum `H` of lattice values `h` with `f = G_a ∗ h`, where
//! `f(u) = |det L| φ(L u)` is the density in lattice units and `G_a` the
//! gridding Gaussian. A step from frame `L` to `A L`:
//!
//! 1. `Δ`'s ellipse carries Gauss–Legendre × trapezoid nodes `y_p` (the cut
//!    is exact: the integrand on the ellipse is smooth); `φ(y_p)` is
//!    interpolated from `h` with `G_a` (spectrally accurate), masses
//!    `μ_p = w_p φ(y_p)`, `p_γ = 1 − Σ μ_p`.
//! 2. The push is free: in the frame `A L` the samples keep their values
//!    and the nodes their lattice coordinates.
//! 3. The masses are spread with `G_a` and transformed; with the noise in
//!    lattice units `C = (AL)⁻¹ Σw (AL)⁻ᵀ` (full covariance),
//!    `H' = [(1 − s) H e^{−νᵀCν/2} + s Ŝ e^{−νᵀ(C − 2a²I)ν/2}] / (1 − s p_γ)`
//!    (`Ŝ ≈ Ĝ_a P̂` for the point masses P, and `H = F / Ĝ_a`). Both
//!    multipliers are ≤ 1 (`C ≥ c² I ≥ 2a² I`), so rounding is never
//!    amplified.
//! 4. `h` and `f` come back by two inverse transforms: `h` for the next
//!    step's interpolation, `f` for moments and the mass at the box's edge.
//!
//! When the pushed frame no longer resolves the noise or its box no longer
//! holds the density (`Frame::serves`), `f` is interpolated onto a new
//! fitted frame (`Frame::fit`) first.

use super::frame::{Frame, Hold};
use super::memory::{Budget, KEPT_BYTES};
use super::params::GridParams;
use super::stencil::Stencil;
use crate::engine::vector::ball::BallRule;
use crate::engine::vector::VectorPlant;
use crate::error::EtdeError;
use etde_kernels::sum::KahanSum;
use etde_kernels::{Complex64, FftnPlanner, RealFftN};
use nalgebra::DMatrix;

/// Cells of the box's edge layer whose mass is reported as left behind.
const EDGE: usize = 2;

/// `φ_d` on a lattice.
#[derive(Debug, Clone)]
pub struct GridDensity {
    plant: VectorPlant,
    ainv: DMatrix<f64>,
    params: GridParams,
    stencil: Stencil,
    frame: Frame,
    plan: RealFftN,
    spec: Vec<Complex64>,
    h: Vec<f64>,
    f: Vec<f64>,
    mean: Vec<f64>,
    cov: DMatrix<f64>,
    g: f64,
    q: DMatrix<f64>,
    d: usize,
    horizon: usize,
    regrids: usize,
    edge_mass: f64,
    trace_noise: f64,
    /// Work buffers (a real lattice, two spectra, FFT scratch), kept
    /// between steps.
    buf: Buffers,
    /// What this run may hold (checked before each lattice is allocated).
    budget: Budget,
}

#[derive(Debug, Clone, Default)]
struct Buffers {
    real: Vec<f64>,
    spec_a: Vec<Complex64>,
    spec_b: Vec<Complex64>,
    scratch: Vec<Complex64>,
}

impl Buffers {
    fn fit(&mut self, plan: &RealFftN) {
        let z = Complex64::new(0.0, 0.0);
        self.real.resize(plan.real_len(), 0.0);
        self.spec_a.resize(plan.spectrum_len(), z);
        self.spec_b.resize(plan.spectrum_len(), z);
        self.scratch.resize(plan.scratch_len(), z);
    }
}

fn err(e: etde_kernels::KernelError) -> EtdeError {
    EtdeError::Numerics(format!("order-n grid FFT: {e}"))
}

/// Lattice coordinate of index `j` on an axis of `n` cells.
fn coord(j: usize, n: usize) -> f64 {
    j as f64 - (n / 2) as f64
}

/// Angular frequencies per axis of a spectrum of `shape` (the last axis
/// holds `0..=N/2`).
fn freqs(shape: &[usize]) -> Vec<Vec<f64>> {
    let k = shape.len();
    (0..k)
        .map(|a| {
            let n = shape[a];
            let len = if a + 1 == k { n / 2 + 1 } else { n };
            (0..len)
                .map(|m| {
                    let mm = if a + 1 < k && m >= n / 2 { m as f64 - n as f64 } else { m as f64 };
                    std::f64::consts::TAU * mm / n as f64
                })
                .collect()
        })
        .collect()
}

/// Call `f(index, k, ν)` for every spectrum sample, in storage order (`k`
/// the per-axis indices, `ν` the angular frequencies).
fn for_each_freq(shape: &[usize], mut f: impl FnMut(usize, &[usize; 3], &[f64; 3])) {
    let nu = freqs(shape);
    let mut idx = 0;
    match shape.len() {
        2 => {
            for (i, &a) in nu[0].iter().enumerate() {
                for (j, &b) in nu[1].iter().enumerate() {
                    f(idx, &[i, j, 0], &[a, b, 0.0]);
                    idx += 1;
                }
            }
        }
        _ => {
            for (i, &a) in nu[0].iter().enumerate() {
                for (j, &b) in nu[1].iter().enumerate() {
                    for (k, &c) in nu[2].iter().enumerate() {
                        f(idx, &[i, j, k], &[a, b, c]);
                        idx += 1;
                    }
                }
            }
        }
    }
}

/// Per-axis tables `exp(t ν²)` of a spectrum of `shape`.
fn gauss_tables(shape: &[usize], t: f64) -> Vec<Vec<f64>> {
    freqs(shape).iter().map(|v| v.iter().map(|nu| (t * nu * nu).exp()).collect()).collect()
}

fn table_product(t: &[Vec<f64>], k: &[usize; 3]) -> f64 {
    match t.len() {
        2 => t[0][k[0]] * t[1][k[1]],
        _ => t[0][k[0]] * t[1][k[1]] * t[2][k[2]],
    }
}

/// Lattice points' coordinates, in storage order.
fn for_each_cell(shape: &[usize], mut f: impl FnMut(usize, &[f64; 3])) {
    let mut idx = 0;
    match shape.len() {
        2 => {
            for i in 0..shape[0] {
                for j in 0..shape[1] {
                    f(idx, &[coord(i, shape[0]), coord(j, shape[1]), 0.0]);
                    idx += 1;
                }
            }
        }
        _ => {
            for i in 0..shape[0] {
                for j in 0..shape[1] {
                    for k in 0..shape[2] {
                        f(idx, &[coord(i, shape[0]), coord(j, shape[1]), coord(k, shape[2])]);
                        idx += 1;
                    }
                }
            }
        }
    }
}

fn quad(c: &DMatrix<f64>, nu: &[f64; 3], n: usize) -> f64 {
    let mut q = 0.0;
    for i in 0..n {
        for j in 0..n {
            q += c[(i, j)] * nu[i] * nu[j];
        }
    }
    q
}

fn gaussian_cells(shape: &[usize], cov: &DMatrix<f64>, n: usize) -> Result<Vec<f64>, EtdeError> {
    let chol = cov.clone().cholesky().ok_or_else(|| {
        EtdeError::Numerics("order-n grid: a lattice covariance is not positive definite".into())
    })?;
    let l = chol.l();
    let det: f64 = (0..n).map(|i| l[(i, i)]).product();
    let inv = chol.inverse();
    let norm = 1.0 / (std::f64::consts::TAU.powf(n as f64 / 2.0) * det);
    let mut out = vec![0.0; shape.iter().product()];
    for_each_cell(shape, |i, u| out[i] = norm * (-0.5 * quad(&inv, u, n)).exp());
    Ok(out)
}

impl GridDensity {
    /// `φ_0 = N(0, Σw)` on a fitted lattice for `horizon` steps. A must be
    /// invertible (the push moves the frame); n = 2 or 3.
    pub fn new(plant: &VectorPlant, params: &GridParams, horizon: usize) -> Result<Self, EtdeError> {
        Self::within(plant, params, horizon, Budget::alone(params.max_memory))
    }

    /// As [`Self::new`], holding at most what `budget` allows (with the
    /// other run beside it); a lattice over it is refused before it is
    /// allocated.
    pub fn within(
        plant: &VectorPlant,
        params: &GridParams,
        horizon: usize,
        budget: Budget,
    ) -> Result<Self, EtdeError> {
        params.validate()?;
        let n = plant.n();
        if !(2..=3).contains(&n) {
            return Err(EtdeError::Unsupported(format!(
                "numerics.method = \"grid\" for a plant of order {n}: grids are built for n = 2, 3 (and the scalar engine \
                 for n = 1); use \"quadrature\" or \"particles\""
            )));
        }
        let det = plant.a().determinant();
        let scale = plant.a().abs().max().max(f64::MIN_POSITIVE).powi(n as i32);
        let ainv = plant.a().clone().try_inverse().filter(|_| det.abs() > crate::tolerances::GRID_SINGULAR_DET * scale).ok_or_else(|| {
            EtdeError::Unsupported(format!(
                "numerics.method = \"grid\" needs an invertible A (det A = {det:e}): the lattice moves with A; \
                 the quadrature engine (numerics.method = \"quadrature\") takes any A"
            ))
        })?;
        let stencil = Stencil::new(params.gridding, params.stencil);
        let hold = Hold { cov: plant.noise_cov().clone(), weight: 1.0, gauss: plant.noise_cov().clone() };
        let frame = Frame::fit(plant, &ainv, &hold, params, stencil.reach(), horizon, &|v| v)?;
        budget.check(frame.shape(), 0, 0)?;
        let plan = FftnPlanner::new().plan(frame.shape()).map_err(err)?;
        // h_0 = N(0, L⁻¹ Σw L⁻ᵀ − a² I) in lattice units, sampled exactly.
        let c0 = frame.in_cells(plant.noise_cov()) - DMatrix::identity(n, n) * stencil.var();
        let mut h = gaussian_cells(frame.shape(), &c0, n)?;
        let mut spec = vec![Complex64::new(0.0, 0.0); plan.spectrum_len()];
        plan.forward(&mut h, &mut spec).map_err(err)?;
        let mut me = Self {
            plant: plant.clone(),
            ainv,
            params: *params,
            stencil,
            frame,
            plan,
            spec,
            h,
            f: Vec::new(),
            mean: vec![0.0; n],
            cov: plant.noise_cov().clone(),
            g: 1.0,
            q: plant.noise_cov().clone(),
            d: 0,
            horizon,
            regrids: 0,
            edge_mass: 0.0,
            trace_noise: 0.0,
            buf: Buffers::default(),
            budget,
        };
        me.refresh()?;
        Ok(me)
    }

    /// The plant.
    pub fn plant(&self) -> &VectorPlant {
        &self.plant
    }

    /// The current delay d.
    pub fn delay(&self) -> usize {
        self.d
    }

    /// Lattice points one interpolation reads (the stencil's cube).
    pub(crate) fn stencil_points(&self) -> usize {
        let side = 2 * self.stencil.reach().max(0) as usize + 1;
        side.pow(self.plant.n() as u32)
    }

    /// The current frame.
    pub fn frame(&self) -> &Frame {
        &self.frame
    }

    /// New frames made so far (not counting the first).
    pub fn regrids(&self) -> usize {
        self.regrids
    }

    /// A copy to keep for outputs: the lattice values and moments, without
    /// the spectrum, `f` and the work buffers (an eighth of the memory);
    /// its bytes count against this run's budget from now on.
    pub fn keep(&mut self) -> Self {
        self.budget.kept += KEPT_BYTES * self.h.len() as f64;
        Self {
            spec: Vec::new(),
            f: Vec::new(),
            buf: Buffers::default(),
            plant: self.plant.clone(),
            ainv: self.ainv.clone(),
            frame: self.frame.clone(),
            plan: self.plan.clone(),
            h: self.h.clone(),
            mean: self.mean.clone(),
            cov: self.cov.clone(),
            q: self.q.clone(),
            ..*self
        }
    }

    /// The largest mass found in the box's edge layer (two cells) over the
    /// steps so far: what the periodic lattice may have wrapped around.
    pub fn edge_mass(&self) -> f64 {
        self.edge_mass
    }

    /// Total mass (1 up to rounding).
    fn mass(&self) -> f64 {
        self.spec[0].re
    }

    /// `h` and `f` from the spectrum; moments and the edge mass from `f`.
    fn refresh(&mut self) -> Result<(), EtdeError> {
        let n = self.plant.n();
        let shape = self.frame.shape().to_vec();
        let a2 = self.stencil.var();
        self.buf.fit(&self.plan);
        let Buffers { spec_a: work, spec_b: gwork, scratch, .. } = &mut self.buf;
        work.copy_from_slice(&self.spec);
        let tables = gauss_tables(&shape, -0.5 * a2);
        let spec = &self.spec;
        for_each_freq(&shape, |i, k, _| gwork[i] = spec[i] * table_product(&tables, k));
        self.h.resize(self.plan.real_len(), 0.0);
        self.f.resize(self.plan.real_len(), 0.0);
        self.plan.inverse_with_scratch(work, &mut self.h, scratch).map_err(err)?;
        self.plan.inverse_with_scratch(gwork, &mut self.f, scratch).map_err(err)?;
        // Moments in lattice units (trapezoid sums: spectral for smooth f),
        // a row at a time along the last axis; rows go into Neumaier sums
        // (lattices reach 10⁶ cells).
        let mut m0 = KahanSum::default();
        let mut m1 = [KahanSum::default(); 3];
        let mut m2 = [[KahanSum::default(); 3]; 3];
        let mut edge = 0.0;
        let mut edge_cells = 0usize;
        let last = shape[n - 1];
        let ul: Vec<f64> = (0..last).map(|j| coord(j, last)).collect();
        let rows = self.f.len() / last;
        for r in 0..rows {
            let row = &self.f[r * last..(r + 1) * last];
            let (mut s0, mut s1, mut s2) = (0.0, 0.0, 0.0);
            for (v, u) in row.iter().zip(&ul) {
                s0 += v;
                s1 += v * u;
                s2 += v * u * u;
            }
            // Leading coordinates of the row.
            let (lead, lead_idx): ([f64; 2], [usize; 2]) = if n == 2 {
                ([coord(r, shape[0]), 0.0], [r, EDGE])
            } else {
                let (i, j) = (r / shape[1], r % shape[1]);
                ([coord(i, shape[0]), coord(j, shape[1])], [i, j])
            };
            let k = n - 1;
            m0.add(s0);
            m1[k].add(s1);
            m2[k][k].add(s2);
            for a in 0..k {
                m1[a].add(lead[a] * s0);
                m2[k][a].add(lead[a] * s1);
                for b in 0..=a {
                    m2[a][b].add(lead[a] * lead[b] * s0);
                }
            }
            let edge_row = (0..k).any(|a| lead_idx[a] < EDGE || lead_idx[a] + EDGE >= shape[a]);
            if edge_row {
                edge += row.iter().map(|v| v.abs()).sum::<f64>();
                edge_cells += last;
            } else {
                edge += row[..EDGE].iter().chain(&row[last - EDGE..]).map(|v| v.abs()).sum::<f64>();
                edge_cells += 2 * EDGE;
            }
        }
        // Σ_cells |x|² = Σ_cells uᵀ(LᵀL)u in closed form over the box.
        let gram = self.frame.l().transpose() * self.frame.l();
        let total: f64 = shape.iter().map(|&k| k as f64).product();
        let s1: Vec<f64> = shape.iter().map(|&k| (0..k).map(|j| coord(j, k)).sum()).collect();
        let s2: Vec<f64> = shape.iter().map(|&k| (0..k).map(|j| coord(j, k).powi(2)).sum()).collect();
        let mut r4 = 0.0;
        for a in 0..n {
            r4 += gram[(a, a)] * s2[a] * total / shape[a] as f64;
            for b in 0..n {
                if a != b {
                    r4 += gram[(a, b)] * s1[a] * s1[b] * total / (shape[a] * shape[b]) as f64;
                }
            }
        }
        let m0 = m0.value();
        let mean_u: Vec<f64> = (0..n).map(|a| m1[a].value() / m0).collect();
        let mut cu = DMatrix::zeros(n, n);
        for a in 0..n {
            for b in 0..=a {
                let c = m2[a][b].value() / m0 - mean_u[a] * mean_u[b];
                cu[(a, b)] = c;
                cu[(b, a)] = c;
            }
        }
        let l = self.frame.l();
        self.cov = l * cu * l.transpose();
        self.mean = (0..n).map(|i| (0..n).map(|j| l[(i, j)] * mean_u[j]).sum()).collect();
        self.edge_mass = self.edge_mass.max(edge);
        // Rounding noise per cell (the edge layer holds nothing else) times
        // Σ |x|²: a bound on what it adds to Σ f |x|² by the triangle
        // inequality, and a floor of a few ulps per cell-sum of the lattice.
        self.trace_noise = edge / edge_cells.max(1) as f64 * r4
            + 4.0 * f64::EPSILON * (shape.iter().product::<usize>() as f64).sqrt() * self.cov.trace();
        Ok(())
    }

    /// Rounding estimate of `tr Cov φ_d` from the lattice's noise floor.
    pub(crate) fn trace_noise(&self) -> f64 {
        self.trace_noise
    }

    /// Mean and covariance of `φ_d` (trapezoid sums on the lattice).
    pub fn moments(&self) -> (Vec<f64>, DMatrix<f64>) {
        (self.mean.clone(), self.cov.clone())
    }

    /// `φ_d` at x-space points (n per point).
    pub fn density(&self, xs: &[f64]) -> Vec<f64> {
        use rayon::prelude::*;
        let n = self.plant.n();
        let linv = self.frame.linv();
        let shape = self.frame.shape();
        let cell = self.frame.cell();
        xs.par_chunks(n)
            .map(|x| {
                let mut u = [0.0; 3];
                for i in 0..n {
                    u[i] = (0..n).map(|j| linv[(i, j)] * x[j]).sum();
                }
                self.stencil.interp(&self.h, shape, &u[..n]) / cell
            })
            .collect()
    }

    /// `∫_{xᵀWx ≤ Δ²} φ_d` by the ball rule.
    pub fn inside(&self, delta: f64, weight: &DMatrix<f64>, rule: &BallRule) -> f64 {
        let (x, w) = rule.on_ellipsoid(delta, weight);
        self.density(&x).iter().zip(&w).map(|(f, w)| f * w).sum()
    }

    /// Interpolate `f` onto a fitted frame.
    fn regrid(&mut self) -> Result<(), EtdeError> {
        let n = self.plant.n();
        let hold = Hold { cov: self.cov.clone(), weight: self.g, gauss: self.q.clone() };
        let ahead = self.horizon.saturating_sub(self.d).max(1);
        let old_l = self.frame.l().clone();
        let old_linv = self.frame.linv().clone();
        // Turn the new axes so that old cells per new cell, L⁻¹ L̃, are upper
        // triangular: the resampling then runs as 1-D passes.
        let orient = |v: DMatrix<f64>| -> DMatrix<f64> {
            let (_, q) = super::frame::rq(&(&old_linv * &v));
            v * q.transpose()
        };
        let frame =
            Frame::fit(&self.plant, &self.ainv, &hold, &self.params, self.stencil.reach(), ahead, &orient)?;
        self.budget.check(frame.shape(), self.frame.points(), self.d + 1)?;
        let plan = FftnPlanner::new().plan(frame.shape()).map_err(err)?;
        // x = L̃ ũ, old u = L⁻¹ L̃ ũ; f̃ = f_old(u) |det L̃| / |det L|.
        let mut map = &old_linv * frame.l();
        for i in 0..n {
            for j in 0..i {
                debug_assert!(
                    map[(i, j)].abs() < crate::tolerances::TRIANGULAR_TOL * (1.0 + map.abs().max()),
                    "not triangular: {map}"
                );
                map[(i, j)] = 0.0;
            }
        }
        let _ = old_l;
        let ratio = frame.cell() / self.frame.cell();
        let shape = frame.shape().to_vec();
        let mut samples =
            super::stencil::resample(&self.stencil, &self.h, self.frame.shape(), &shape, &map, ratio);
        let mut spec = vec![Complex64::new(0.0, 0.0); plan.spectrum_len()];
        plan.forward(&mut samples, &mut spec).map_err(err)?;
        // H = F / Ĝ_a (the amplified rounding at high frequencies is damped
        // by the next step's noise multiplier, and by the stencil in
        // interpolation; moments come from f, never from this h).
        let a2 = self.stencil.var();
        let lift = gauss_tables(&shape, 0.5 * a2);
        for_each_freq(&shape, |i, k, _| spec[i] *= table_product(&lift, k));
        self.frame = frame;
        self.plan = plan;
        self.spec = spec;
        self.regrids += 1;
        let keep_edge = self.edge_mass;
        self.refresh()?;
        self.edge_mass = keep_edge.max(self.edge_mass);
        Ok(())
    }

    /// One step: `p_{d+1} = P_{φ_d}(xᵀWx > Δ²)`, then `φ_{d+1}` for the
    /// delivery probability `s`. Returns the event probability.
    pub fn step(&mut self, delta: f64, s: f64, rule: &BallRule) -> Result<f64, EtdeError> {
        let n = self.plant.n();
        let hold = Hold { cov: self.cov.clone(), weight: self.g, gauss: self.q.clone() };
        if !self.frame.serves(&self.plant, &self.ainv, &hold, &self.params, self.stencil.reach()) {
            self.regrid()?;
        }
        let (x, w) = rule.on_ellipsoid(delta, self.plant.weight());
        let linv = self.frame.linv().clone();
        let cell = self.frame.cell();
        let shape = self.frame.shape().to_vec();
        let us: Vec<[f64; 3]> = x
            .chunks_exact(n)
            .map(|y| {
                let mut u = [0.0; 3];
                for i in 0..n {
                    u[i] = (0..n).map(|j| linv[(i, j)] * y[j]).sum();
                }
                u
            })
            .collect();
        let mu: Vec<f64> = us
            .iter()
            .zip(&w)
            .map(|(u, w)| w * self.stencil.interp(&self.h, &shape, &u[..n]) / cell)
            .collect();
        let inside: f64 = mu.iter().sum();
        let mass = self.mass();
        let (p, denom) = crate::engine::vector::mixture::filter(mass, inside, s, self.d + 1)?;
        self.buf.fit(&self.plan);
        let Buffers { real: spread, spec_a: sh, scratch, .. } = &mut self.buf;
        spread.iter_mut().for_each(|v| *v = 0.0);
        for (u, &m) in us.iter().zip(&mu) {
            self.stencil.spread(spread, &shape, &u[..n], m);
        }
        self.plan.forward_with_scratch(spread, sh, scratch).map_err(err)?;
        let next = self.frame.pushed(self.plant.a(), &self.ainv)?;
        let c = next.in_cells(self.plant.noise_cov());
        let a2 = self.stencil.var();
        let (keep, add) = ((1.0 - s) / denom, s / denom);
        let spec = &mut self.spec;
        // e^{−νᵀCν/2} along each row of the last axis by the recurrence
        // e_{k+1} = e_k · B · T_k (two exponentials per row), e^{a²|ν|²} by
        // tables; a row whose first factor underflows is done directly.
        let lift = gauss_tables(&shape, a2);
        let nu = freqs(&shape);
        let l = n - 1;
        let last = nu[l].len();
        let dl = std::f64::consts::TAU / shape[l] as f64;
        let cll = c[(l, l)];
        let t: Vec<f64> = (0..last).map(|k| (-0.5 * cll * dl * dl * (2 * k + 1) as f64).exp()).collect();
        let rows = spec.len() / last;
        for r in 0..rows {
            let (lead, lk): ([f64; 2], [usize; 2]) = if n == 2 {
                ([nu[0][r], 0.0], [r, 0])
            } else {
                let (i, j) = (r / nu[1].len(), r % nu[1].len());
                ([nu[0][i], nu[1][j]], [i, j])
            };
            let mut qa = 0.0;
            let mut bl = 0.0;
            let mut lift_lead = 1.0;
            for a in 0..l {
                bl += c[(a, l)] * lead[a];
                lift_lead *= lift[a][lk[a]];
                for b in 0..l {
                    qa += c[(a, b)] * lead[a] * lead[b];
                }
            }
            let first = (-0.5 * qa).exp();
            let bmul = (-bl * dl).exp();
            let row = &mut spec[r * last..(r + 1) * last];
            let srow = &sh[r * last..(r + 1) * last];
            let direct = !(first.is_normal() && bmul.is_normal());
            let mut e = first;
            for k in 0..last {
                let ek = if direct {
                    let nl = nu[l][k];
                    (-0.5 * (qa + 2.0 * bl * nl + cll * nl * nl)).exp()
                } else {
                    e
                };
                row[k] = row[k] * (keep * ek) + srow[k] * (add * ek * lift_lead * lift[l][k]);
                e *= bmul * t[k];
            }
        }
        self.frame = next;
        self.g *= keep;
        self.q = self.plant.a() * &self.q * self.plant.a().transpose() + self.plant.noise_cov();
        self.d += 1;
        self.refresh()?;
        Ok(p)
    }

    /// The 2-D marginal of `φ_d` on axes `(a, b)` at `xs × ys` (row-major):
    /// the density itself for n = 2; for n = 3 the trapezoid rule along the
    /// third axis (spacing the noise's smallest standard deviation, relative
    /// error ~ exp(−2π²) = 3e-9; out to `cover` standard deviations).
    pub(crate) fn marginal2(&self, a: usize, b: usize, xs: &[f64], ys: &[f64]) -> Vec<f64> {
        let n = self.plant.n();
        let mut pts = Vec::with_capacity(xs.len() * ys.len() * n);
        if n == 2 {
            for &u in xs {
                for &v in ys {
                    let mut p = [0.0; 2];
                    p[a] = u;
                    p[b] = v;
                    pts.extend_from_slice(&p);
                }
            }
            return self.density(&pts);
        }
        let c = 3 - a - b;
        let sig = self.plant.noise_sigma_min();
        let dz = sig; // trapezoid error ~ exp(−2π²) relative for a density smooth at the noise scale
        let half = self.params.cover * self.cov[(c, c)].sqrt();
        let k = (half / dz).ceil() as i64;
        for &u in xs {
            for &v in ys {
                for j in -k..=k {
                    let mut p = [0.0; 3];
                    p[a] = u;
                    p[b] = v;
                    p[c] = self.mean[c] + j as f64 * dz;
                    pts.extend_from_slice(&p);
                }
            }
        }
        let vals = self.density(&pts);
        vals.chunks_exact((2 * k + 1) as usize).map(|z| z.iter().sum::<f64>() * dz).collect()
    }

    /// `F*(r)` of the symmetric decreasing rearrangement at `radius`, from
    /// a lattice `up` times finer per axis than the frame's, cropped to
    /// `cover` standard deviations of φ_d (the rearrangement needs cells of
    /// equal volume, not a particular orientation, so the resampling is
    /// separable): cells sorted by value, cumulative mass against
    /// cumulative volume `ω_n rⁿ` (linear within a cell).
    pub(crate) fn rearranged_cdf(&self, radius: &[f64], up: f64) -> Vec<f64> {
        let n = self.plant.n();
        let cc = self.frame.in_cells(&self.cov);
        let shape: Vec<usize> = (0..n)
            .map(|i| 2 * ((self.params.cover * cc[(i, i)].max(0.0).sqrt() * up).ceil() as usize + 2))
            .collect();
        let m = DMatrix::identity(n, n) / up;
        let k = up.powi(n as i32);
        let vals = super::stencil::resample(&self.stencil, &self.h, self.frame.shape(), &shape, &m, 1.0 / k);
        rearranged(vals, 1.0, self.frame.cell() / k, radius, n)
    }
}

/// `F*(r)`: values sorted decreasing, cumulative mass (`value × cell_mass`)
/// against cumulative volume `ω_n rⁿ` (linear within a cell).
fn rearranged(mut vals: Vec<f64>, cell_mass: f64, cell_vol: f64, radius: &[f64], n: usize) -> Vec<f64> {
    vals.sort_by(|x, y| y.total_cmp(x));
    let omega = match n {
        2 => std::f64::consts::PI,
        _ => 4.0 / 3.0 * std::f64::consts::PI,
    };
    let mut out = Vec::with_capacity(radius.len());
    let (mut mass, mut vol, mut i) = (0.0, 0.0, 0usize);
    for &r in radius {
        let target = omega * r.powi(n as i32);
        while i < vals.len() && vol + cell_vol <= target {
            mass += vals[i].max(0.0) * cell_mass;
            vol += cell_vol;
            i += 1;
        }
        let part = if i < vals.len() {
            vals[i].max(0.0) * cell_mass * ((target - vol) / cell_vol).max(0.0)
        } else {
            0.0
        };
        out.push((mass + part).min(1.0));
    }
    out
}
