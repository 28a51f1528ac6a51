//! One step of the density evolution, `φ_{d−1} → φ_d`.
//!
//! With `q_d = ∫_{|x|≤Δ} φ_{d−1}`, `p = 1 − q_d`, `c_in = 1/(1 − p s)` and
//! `c_out = (1 − s) c_in`, the filtered density is
//! `φ^e = c_out φ_{d−1} + (c_in − c_out) φ_{d−1}·1_{|x|≤Δ}` and
//! `φ_d(y) = ∫ φ^e(x) N(y − A x; Σw) dx`, whose transform is
//! `Φ_d(ω) = exp(−Σw ω²/2) [c_out Φ_{d−1}(Aω) + (c_in − c_out) Ψ(Aω)]`,
//! `Ψ(ν) = ∫_{−Δ}^{Δ} φ_{d−1}(x) e^{−iνx} dx`.
//!
//! * `Φ_{d−1}` comes from a real FFT of the grid samples (trapezoid rule,
//!   spectrally accurate for the smooth `φ_{d−1}`). The new grid's
//!   half-width is `|A|·L·r` (`r` a power of two, by zero padding), so
//!   `Φ_{d−1}(Aω_m)` is exactly a sample of that FFT: no resampling.
//! * `Ψ` (the only non-smooth piece) is integrated by composite
//!   Gauss–Legendre panels on `[−Δ, Δ]`, with `φ_{d−1}` at the nodes from its
//!   trigonometric interpolant. This keeps spectral accuracy at the cut,
//!   where a plain grid sum is first order (src/engine/scalar/README.md,
//!   "Why not a plain grid").
//! * The Gaussian convolution is a product with the analytic characteristic
//!   function, and one inverse real FFT gives `φ_d` on the new grid.

use super::params::EvolutionParams;
use super::window::Window;
use crate::error::EtdeError;
use crate::par::Par;
use etde_kernels::fft::{ForwardTransform, InverseTransform};
use etde_kernels::{normal, spectral, Complex64, GaussLegendre, Grid1, Panels, SpectralPlanner};
use std::f64::consts::PI;

/// A 1-D density sampled on a grid, with its first two moments (carried by
/// an exact recursion, not read off the grid).
#[derive(Debug, Clone)]
pub struct Density1 {
    /// The grid.
    pub grid: Grid1,
    /// Samples `φ(x_k)`.
    pub values: Vec<f64>,
    /// `∫ x φ`.
    pub mean: f64,
    /// `∫ x² φ`.
    pub second_moment: f64,
    /// Band limit of the samples: the trigonometric interpolant uses the
    /// modes up to this frequency (the noise's band limit, widened by the
    /// taper for a windowed density).
    pub band: f64,
    /// `Some(X₁)` for a windowed density (`|A| > 1`, long horizons): the
    /// samples equal `φ` on `|x| ≤ X₁` and are tapered to zero beyond; the
    /// far part is carried by `mean` and `second_moment` only.
    pub resolved: Option<f64>,
}

impl Density1 {
    /// A density resolved on its whole grid, with band limit `band`.
    pub fn new(grid: Grid1, values: Vec<f64>, mean: f64, second_moment: f64, band: f64) -> Self {
        Self { grid, values, mean, second_moment, band, resolved: None }
    }

    /// Radius up to which the samples are the density (the grid's
    /// half-width when not windowed).
    pub fn resolved_radius(&self) -> f64 {
        self.resolved.unwrap_or(self.grid.half_width())
    }

    /// Variance `∫ x² φ − (∫ x φ)²`.
    pub fn variance(&self) -> f64 {
        self.second_moment - self.mean * self.mean
    }
}

/// What one step needs besides the previous density.
#[derive(Debug, Clone, Copy)]
pub struct StepSpec {
    /// Plant coefficient `A`.
    pub a: f64,
    /// Threshold `Δ_d > 0`.
    pub delta: f64,
    /// Delivery probability `s ∈ (0, 1]`.
    pub delivery: f64,
    /// The new grid must reach at least this half-width.
    pub min_half_width: f64,
    /// The resolved window, for `|A| > 1` on long horizons: a new grid
    /// wider than the window is cut down to it with a smooth taper.
    pub window: Option<Window>,
}

/// Zero padding beyond which the pushed transform is summed directly
/// (small `|A|`) instead of read off a padded FFT.
const MAX_PADDING: usize = 8;

/// Diagnostics of one step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepReport {
    /// `p_γ,d = P_{φ_{d−1}}(|x| > Δ_d)`.
    pub p_event: f64,
    /// Quadrature nodes on `[−Δ, Δ]`.
    pub nodes: usize,
    /// Retained modes of `φ_d`.
    pub modes: usize,
    /// Zero-padding factor `r` of the forward FFT (1 when the pushed
    /// transform was summed directly).
    pub padding: usize,
    /// Whether `Δ_d` lay beyond the grid cell and was clipped to it (then
    /// `p_event` is the mass outside the cell, exact to the bound on the
    /// mass outside the grid).
    pub clipped: bool,
    /// Whether the new density was cut down to the resolved window.
    pub windowed: bool,
    /// `∫ x² φ_{d−1}(x) (1 − s·1{|x| > Δ_d}) dx = (1 − s) E_{d−1}[x²] +
    /// s ∫_{|x|≤Δ_d} x² φ_{d−1}`: the squared error that survives the
    /// period's update (a delivered event resets it to 0), as mass-weighted
    /// second moment of `φ_{d−1}` (not renormalised).
    pub undelivered_second_moment: f64,
}

/// Reusable state for steps with one noise variance: plan cache, the
/// Gauss–Legendre rule and work buffers.
#[derive(Debug)]
pub struct Stepper {
    params: EvolutionParams,
    noise_var: f64,
    omega_cut: f64,
    planner: SpectralPlanner,
    rule: GaussLegendre,
    padded: Vec<f64>,
    spectrum: Vec<Complex64>,
    psi: Vec<Complex64>,
    scratch: Vec<Complex64>,
    phi_nodes: Vec<f64>,
    coeffs: Vec<f64>,
    cut_nodes: Vec<f64>,
    cut_weights: Vec<f64>,
    /// `exp(−Σw (m dω)²/2)` for the last `dω` (computed once per grid).
    gauss: (f64, Vec<f64>),
    /// The window's taper on the last windowed grid.
    taper: Option<(Grid1, Window, Vec<f64>)>,
    /// The rotations of the interpolation at the cut nodes, of the cut's
    /// transform and of the direct sum, kept between steps on the same
    /// grid and ball.
    /// The last two: the even interpolation and the cosine transform of
    /// the class-resolved step.
    rotations: [spectral::Rotations; 5],
    /// Threads the step's kernels may split over (results never depend
    /// on it).
    par: Par,
}

impl Stepper {
    /// A stepper for noise variance `noise_var > 0`.
    pub fn new(params: EvolutionParams, noise_var: f64) -> Result<Self, EtdeError> {
        params.validate()?;
        Ok(Self {
            params,
            noise_var,
            omega_cut: normal::band_limit(noise_var, params.band_eps),
            planner: SpectralPlanner::new(),
            rule: GaussLegendre::new(params.panel_nodes)?,
            padded: Vec::new(),
            spectrum: Vec::new(),
            psi: Vec::new(),
            scratch: Vec::new(),
            phi_nodes: Vec::new(),
            coeffs: Vec::new(),
            cut_nodes: Vec::new(),
            cut_weights: Vec::new(),
            gauss: (f64::NAN, Vec::new()),
            taper: None,
            rotations: Default::default(),
            par: Par::Seq,
        })
    }

    /// The same stepper with its kernels split over `par`'s threads when
    /// they are large ([`super::parts`]): the same bits, in less time on
    /// otherwise idle threads.
    pub fn with_par(mut self, par: Par) -> Self {
        self.par = par;
        self
    }

    /// `exp(−Σw (m dω)²/2)`, `m = 0..len`, cached for the last `dω`.
    fn gauss_factors(&mut self, dw: f64, len: usize) -> &[f64] {
        if self.gauss.0.to_bits() != dw.to_bits() || self.gauss.1.len() < len {
            let q = self.noise_var;
            self.gauss = (dw, (0..len).map(|m| normal::char_fn(m as f64 * dw, q)).collect());
        }
        &self.gauss.1[..len]
    }

    /// The cut quadrature of the last step: nodes `x_q` on `[−Δ, Δ]`, weights
    /// `w_q` and the values `φ_{d−1}(x_q)` (from the interpolant).
    pub(crate) fn last_cut(&self) -> (&[f64], &[f64], &[f64]) {
        (&self.cut_nodes, &self.cut_weights, &self.phi_nodes)
    }

    /// The settings.
    pub fn params(&self) -> &EvolutionParams {
        &self.params
    }

    /// Frequency beyond which every `φ_d`, `d ≥ 0`, has a transform below
    /// `band_eps`.
    pub(crate) fn omega_cut(&self) -> f64 {
        self.omega_cut
    }

    /// The grid used for a density on `[−half_width, half_width)`.
    pub(crate) fn grid_for(&self, half_width: f64) -> Result<Grid1, EtdeError> {
        self.grid_with(half_width, self.params.oversample)
    }

    fn grid_with(&self, half_width: f64, oversample: f64) -> Result<Grid1, EtdeError> {
        let modes = self.omega_cut * half_width / PI;
        let want = oversample * 2.0 * (modes.ceil() + 1.0);
        // Checked before any allocation or size arithmetic: an overflowing
        // variance gives an infinite half-width here, never a loop.
        if !(want.is_finite() && want <= self.params.max_points as f64) {
            return Err(EtdeError::Limit {
                key: "numerics.max_points".into(),
                needed: want,
                limit: self.params.max_points as f64,
                msg: format!(
                    "a grid of half-width {half_width:.4e} needs {want:.3e} points, more than numerics.max_points = {}; \
                     lower thresholds.delays, or raise numerics.max_points",
                    self.params.max_points
                ),
            });
        }
        let n = etde_kernels::next_smooth((want as usize).max(self.params.min_points));
        // A step holds about eight buffers of this length (samples, padded
        // samples, spectra, scratch), complex ones counting twice.
        let bytes = 96.0 * n as f64;
        if bytes > self.params.max_memory as f64 {
            return Err(EtdeError::Limit {
                key: "numerics.max_memory".into(),
                needed: bytes,
                limit: self.params.max_memory as f64,
                msg: format!(
                    "a grid of {n} points needs about {} for one step, more than numerics.max_memory = {}; \
                     lower numerics.max_points (or numerics.window_points)",
                    crate::limits::human_bytes(bytes),
                    crate::limits::human_bytes(self.params.max_memory as f64)
                ),
            });
        }
        if n > self.params.max_points {
            return Err(EtdeError::Limit {
                key: "numerics.max_points".into(),
                needed: n as f64,
                limit: self.params.max_points as f64,
                msg: format!(
                    "a grid of half-width {half_width:.4e} needs {n} points, more than numerics.max_points = {}; \
                     lower thresholds.delays, or raise numerics.max_points",
                    self.params.max_points
                ),
            });
        }
        Ok(Grid1::with_half_width(n, half_width)?)
    }

    fn modes_for(&self, half_width: f64) -> usize {
        (self.omega_cut * half_width / PI).ceil() as usize
    }

    /// `φ_0 = N(0, Σw)` on a grid of the given half-width.
    pub(crate) fn initial(&self, half_width: f64) -> Result<Density1, EtdeError> {
        let grid = self.grid_for(half_width)?;
        let values = grid.points().iter().map(|&x| normal::pdf(x, self.noise_var)).collect();
        Ok(Density1::new(grid, values, 0.0, self.noise_var, self.omega_cut))
    }

    /// Advance `prev = φ_{d−1}` to `φ_d`.
    pub fn step(&mut self, prev: &Density1, spec: &StepSpec) -> Result<(Density1, StepReport), EtdeError> {
        self.step_with_transforms(prev, spec, None)
    }

    /// As [`Self::step`], with pre-built transforms (for benchmarks that
    /// hold plans fixed).
    pub(crate) fn step_with_transforms(
        &mut self,
        prev: &Density1,
        spec: &StepSpec,
        plans: Option<(&ForwardTransform, &InverseTransform)>,
    ) -> Result<(Density1, StepReport), EtdeError> {
        let (fwd, inv) = match plans {
            Some((f, i)) => (Some(f), Some(i)),
            None => (None, None),
        };
        let layout = self.layout(prev, spec, inv)?;
        let padded_grid = self.forward(prev, layout.padding, fwd)?;
        let cut = self.cut_moments(prev, spec, padded_grid)?;
        let filter = Filter::new(&cut, spec.delivery);
        let f_len = self.push(prev, spec.a, &layout, padded_grid, cut.clipped)?;
        let mut out_spec = self.combine(spec.a, &layout, f_len, &filter);
        let values = self.inverse(layout.grid, &mut out_spec, inv)?;
        let samples = self.window(&layout, spec.window, values)?;
        let (mean, second_moment) = self.moments(prev, spec.a, &cut, &filter)?;
        let windowed = samples.resolved.is_some();
        let next = Density1 {
            grid: samples.grid,
            values: samples.values,
            mean,
            second_moment,
            band: samples.band,
            resolved: samples.resolved,
        };
        let report = StepReport {
            p_event: filter.p_event,
            nodes: self.cut_nodes.len(),
            modes: layout.modes,
            padding: layout.padding,
            clipped: cut.clipped,
            windowed,
            undelivered_second_moment: (1.0 - spec.delivery) * prev.second_moment + spec.delivery * cut.q2,
        };
        Ok((next, report))
    }

    /// The layout of the step from `prev` (shared by every density on
    /// `prev`'s grid).
    pub(crate) fn layout_of(&self, prev: &Density1, spec: &StepSpec) -> Result<Layout, EtdeError> {
        self.layout(prev, spec, None)
    }

    /// `prev`'s pieces pushed to `layout`'s frequencies.
    pub(crate) fn pushed(
        &mut self,
        prev: &Density1,
        spec: &StepSpec,
        layout: &Layout,
    ) -> Result<Pushed, EtdeError> {
        let padded_grid = self.forward(prev, layout.padding, None)?;
        let cut = self.cut_moments(prev, spec, padded_grid)?;
        let full_len = self.push(prev, spec.a, layout, padded_grid, cut.clipped)?;
        let keep = (layout.modes + 1).min(self.spectrum.len());
        Ok(Pushed {
            full: self.spectrum[..keep].to_vec(),
            full_len: full_len.min(keep),
            cut: self.psi.clone(),
            moments: cut,
            nodes: self.cut_nodes.len(),
        })
    }

    /// [`Self::pushed`] for several *even* densities on one grid (every
    /// density of the class-resolved evolution is even: `φ_0` is, and the
    /// ball, the push and the noise keep it so): the cut quadrature on
    /// `[0, Δ]` only, the interpolation and the cosine transform made once
    /// for all of them. Falls back to [`Self::pushed`] per density where
    /// the threshold is clipped to the cell or the pushed transform is
    /// summed directly (`|A| < 1/8`).
    pub(crate) fn pushed_even(
        &mut self,
        prevs: &[&Density1],
        spec: &StepSpec,
        layout: &Layout,
    ) -> Result<Vec<Pushed>, EtdeError> {
        let first = prevs[0];
        let clipped = spec.delta > first.grid.half_width();
        if layout.direct || clipped || spec.a == 0.0 || first.resolved.is_some_and(|x1| spec.delta > x1) {
            return prevs.iter().map(|p| self.pushed(p, spec, layout)).collect();
        }
        let keep = layout.modes + 1;
        let mut spectra = Vec::with_capacity(prevs.len());
        let mut padded_grid = first.grid;
        let mut band: f64 = 0.0;
        for p in prevs {
            padded_grid = self.forward(p, layout.padding, None)?;
            spectra.push(self.spectrum.clone());
            band = band.max(p.band);
        }
        let de = spec.delta;
        let kappa = band + spec.a.abs() * self.omega_cut;
        let panels = ((de * kappa) / self.params.panel_phase).ceil().max(1.0) as usize;
        let quad = Panels::new(0.0, de, panels, &self.rule)?;
        let interp_modes =
            ((band * padded_grid.half_width() / PI).ceil() as usize).min(padded_grid.n() / 2 - 1);
        let refs: Vec<&[Complex64]> = spectra.iter().map(|v| v.as_slice()).collect();
        let mut values = vec![Vec::new(); prevs.len()];
        spectral::interpolate_even_with(
            &mut self.rotations[3],
            &refs,
            padded_grid,
            interp_modes,
            quad.nodes(),
            &mut values,
        )?;
        let coeffs: Vec<Vec<f64>> =
            values.iter().map(|v| quad.weights().iter().zip(v).map(|(w, f)| w * f).collect()).collect();
        let mut psi = vec![Vec::new(); prevs.len()];
        spectral::cosine_transform_with(
            &mut self.rotations[4],
            quad.nodes(),
            &coeffs,
            padded_grid.frequency_step(),
            keep,
            &mut psi,
        )?;
        let full_len = (padded_grid.n() / 2).min(keep);
        Ok(spectra
            .into_iter()
            .zip(coeffs.iter().zip(psi))
            .map(|(full, (c, psi))| {
                let q0 = 2.0 * c.iter().sum::<f64>();
                let q2 = 2.0 * c.iter().zip(quad.nodes()).map(|(c, x)| c * x * x).sum::<f64>();
                Pushed {
                    full: full[..keep.min(full.len())].to_vec(),
                    full_len: full_len.min(full.len()),
                    cut: psi.into_iter().map(|v| Complex64::new(2.0 * v, 0.0)).collect(),
                    moments: CutMoments { clipped: false, q0, q1: 0.0, q2 },
                    nodes: 2 * quad.nodes().len(),
                }
            })
            .collect())
    }

    /// The density on `layout`'s grid whose transform is
    /// `exp(−Σw ω²/2) Σ_t [f_t Φ_t(Aω) + c_t Ψ_t(Aω)]` for the terms
    /// `(f_t, c_t, pieces_t)`, windowed like a step's; its moments are the
    /// caller's.
    pub(crate) fn assemble(
        &mut self,
        a: f64,
        layout: &Layout,
        window: Option<Window>,
        terms: &[(f64, f64, &Pushed)],
    ) -> Result<(Grid1, Vec<f64>, f64, Option<f64>), EtdeError> {
        let dw = layout.grid.frequency_step();
        let mut out_spec = vec![Complex64::new(0.0, 0.0); layout.grid.spectrum_len()];
        self.gauss_factors(dw, out_spec.len());
        let g = &self.gauss.1;
        if a == 0.0 {
            let total: f64 = terms
                .iter()
                .map(|(f, c, p)| {
                    f * p.full.first().map_or(0.0, |z| z.re) + c * p.cut.first().map_or(0.0, |z| z.re)
                })
                .sum();
            for (m, z) in out_spec.iter_mut().enumerate().take(layout.modes + 1) {
                *z = Complex64::new(total * g[m], 0.0);
            }
        } else {
            for (m, z) in out_spec.iter_mut().enumerate().take(layout.modes + 1) {
                let mut e = Complex64::new(0.0, 0.0);
                for (f, c, p) in terms {
                    let full = if m < p.full_len { p.full[m] } else { Complex64::new(0.0, 0.0) };
                    let cut = p.cut.get(m).copied().unwrap_or_default();
                    e += full * *f + cut * *c;
                }
                if a < 0.0 {
                    e = e.conj();
                }
                *z = e * g[m];
            }
        }
        let values = self.inverse(layout.grid, &mut out_spec, None)?;
        let s = self.window(layout, window, values)?;
        Ok((s.grid, s.values, s.band, s.resolved))
    }

    /// Domain of the new grid: `|A|·L·r`, `r` a power of two; beyond
    /// [`MAX_PADDING`] (small `|A|`) the pushed transform is summed directly
    /// on a grid of the needed width instead of padding the FFT.
    #[inline]
    fn layout(
        &self,
        prev: &Density1,
        spec: &StepSpec,
        inv: Option<&InverseTransform>,
    ) -> Result<Layout, EtdeError> {
        let a = spec.a;
        let abs_a = a.abs();
        let l = prev.grid.half_width();
        let mut r = 1usize;
        let base = abs_a * l;
        let mut direct = false;
        if a != 0.0 {
            while base * (r as f64) < spec.min_half_width {
                if r >= MAX_PADDING {
                    direct = true;
                    r = 1;
                    break;
                }
                r *= 2;
            }
        }
        let windowed =
            matches!(spec.window, Some(w) if a != 0.0 && !direct && base * r as f64 > w.half_width());
        let oversample = if windowed { self.params.oversample.max(2.0) } else { self.params.oversample };
        let new_l = if a == 0.0 || direct { spec.min_half_width } else { base * r as f64 };
        let grid = match inv {
            Some(inv) => inv.grid(),
            None => self.grid_with(new_l, oversample)?,
        };
        let modes = self.modes_for(grid.half_width()).min(grid.n() / 2 - 1);
        Ok(Layout { padding: r, direct, windowed, grid, modes })
    }

    /// Forward FFT of the zero-padded samples into `spectrum`:
    /// `Φ_{d−1}(π m / (rL))`. Returns the padded grid.
    #[inline]
    fn forward(
        &mut self,
        prev: &Density1,
        r: usize,
        fwd: Option<&ForwardTransform>,
    ) -> Result<Grid1, EtdeError> {
        let n = prev.grid.n();
        let padded_grid = Grid1::new(n * r, prev.grid.h())?;
        self.padded.clear();
        self.padded.resize(n * r, 0.0);
        let off = (n * r - n) / 2;
        self.padded[off..off + n].copy_from_slice(&prev.values);
        self.spectrum.resize(padded_grid.spectrum_len(), Complex64::new(0.0, 0.0));
        let owned_fwd;
        let fwd = match fwd {
            Some(f) if f.grid() == padded_grid => f,
            _ => {
                owned_fwd = self.planner.forward(padded_grid);
                &owned_fwd
            }
        };
        self.scratch.resize(fwd.scratch_len(), Complex64::new(0.0, 0.0));
        fwd.process_with_scratch(&mut self.padded, &mut self.spectrum, &mut self.scratch)?;
        Ok(padded_grid)
    }

    /// The cut integrals of `φ_{d−1}`. A windowed density is exact only
    /// inside its resolved radius; a full grid is clipped to its cell (the
    /// mass beyond is within the outside-mass bound).
    #[inline]
    fn cut_moments(
        &mut self,
        prev: &Density1,
        spec: &StepSpec,
        padded_grid: Grid1,
    ) -> Result<CutMoments, EtdeError> {
        if let Some(x1) = prev.resolved {
            if spec.delta > x1 {
                return Err(EtdeError::Numerics(format!(
                    "threshold {:e} lies beyond the resolved window |x| <= {x1:.4e} of the long-horizon grid; \
                     raise numerics.window_points",
                    spec.delta
                )));
            }
        }
        if spec.delta > prev.grid.half_width() {
            Ok(self.cell_moments(prev))
        } else {
            self.cut_quadrature(prev, spec, padded_grid)
        }
    }

    /// The cut covers the whole cell: its piece is the whole density (up to
    /// the mass outside the cell), so `Ψ = Φ_{d−1}` and the integrals are
    /// grid sums, O(n) instead of a quadrature of the whole cell.
    #[inline]
    fn cell_moments(&mut self, prev: &Density1) -> CutMoments {
        let h = prev.grid.h();
        let (mut q0, mut q1, mut q2) = (0.0, 0.0, 0.0);
        for (k, &v) in prev.values.iter().enumerate() {
            let x = prev.grid.x(k);
            q0 += h * v;
            q1 += h * v * x;
            q2 += h * v * x * x;
        }
        self.cut_nodes.clear();
        self.cut_weights.clear();
        self.phi_nodes.clear();
        self.coeffs.clear();
        CutMoments { clipped: true, q0, q1, q2 }
    }

    /// `φ_{d−1}` at Gauss–Legendre nodes on `[−Δ, Δ]` (from its
    /// trigonometric interpolant), the weighted values `coeffs` and the cut
    /// integrals.
    #[inline]
    fn cut_quadrature(
        &mut self,
        prev: &Density1,
        spec: &StepSpec,
        padded_grid: Grid1,
    ) -> Result<CutMoments, EtdeError> {
        let de = spec.delta;
        let kappa = prev.band + spec.a.abs() * self.omega_cut;
        let panels = ((2.0 * de * kappa) / self.params.panel_phase).ceil().max(1.0) as usize;
        let quad = Panels::new(-de, de, panels, &self.rule)?;
        let interp_modes =
            ((prev.band * padded_grid.half_width() / PI).ceil() as usize).min(padded_grid.n() / 2 - 1);
        self.phi_nodes.resize(quad.nodes().len(), 0.0);
        super::parts::interpolate(
            self.par,
            &mut self.rotations[0],
            &self.spectrum,
            padded_grid,
            interp_modes,
            quad.nodes(),
            &mut self.phi_nodes,
        )?;
        self.coeffs.clear();
        self.coeffs.extend(quad.weights().iter().zip(&self.phi_nodes).map(|(w, f)| w * f));
        self.cut_nodes.clear();
        self.cut_nodes.extend_from_slice(quad.nodes());
        self.cut_weights.clear();
        self.cut_weights.extend_from_slice(quad.weights());
        let (mut q0, mut q1, mut q2) = (0.0, 0.0, 0.0);
        for (&x, &c) in self.cut_nodes.iter().zip(&self.coeffs) {
            q0 += c;
            q1 += c * x;
            q2 += c * x * x;
        }
        Ok(CutMoments { clipped: false, q0, q1, q2 })
    }

    /// The pushed transforms at the new grid's frequencies: `Φ_{d−1}(|A|ω_m)`
    /// in `spectrum` (summed directly when `direct`) and `Ψ(|A|ω_m)` in
    /// `psi`. Returns how many leading entries of `spectrum` are valid.
    #[inline]
    fn push(
        &mut self,
        prev: &Density1,
        a: f64,
        layout: &Layout,
        padded_grid: Grid1,
        clipped: bool,
    ) -> Result<usize, EtdeError> {
        let psi_len = if a == 0.0 { 1 } else { layout.modes + 1 };
        let dw = layout.grid.frequency_step();
        let push_step = if layout.direct { a.abs() * dw } else { padded_grid.frequency_step() };
        if layout.direct {
            // Φ_{d−1}(|A| ω_m) by the trapezoid sum over the samples (the
            // same sum the FFT evaluates at its own frequencies).
            let h = prev.grid.h();
            let xs = prev.grid.points();
            let cs: Vec<f64> = prev.values.iter().map(|v| v * h).collect();
            let mut f = vec![Complex64::new(0.0, 0.0); psi_len];
            super::parts::transform(self.par, &mut self.rotations[2], &xs, &cs, push_step, &mut f)?;
            self.spectrum.clear();
            self.spectrum.extend_from_slice(&f);
        }
        let f_len = if layout.direct { psi_len } else { padded_grid.n() / 2 };
        self.psi.resize(psi_len, Complex64::new(0.0, 0.0));
        if clipped {
            for (m, z) in self.psi.iter_mut().enumerate() {
                *z = self.spectrum.get(m).filter(|_| m < f_len).copied().unwrap_or_default();
            }
        } else {
            super::parts::transform(
                self.par,
                &mut self.rotations[1],
                &self.cut_nodes,
                &self.coeffs,
                push_step,
                &mut self.psi,
            )?;
        }
        Ok(f_len)
    }

    /// The new transform on the new grid:
    /// `exp(−Σw ω²/2) [c_out Φ_{d−1}(Aω) + (c_in − c_out) Ψ(Aω)]`.
    #[inline]
    fn combine(&mut self, a: f64, layout: &Layout, f_len: usize, filter: &Filter) -> Vec<Complex64> {
        let (c_out, c_diff) = (filter.c_out, filter.c_diff);
        let dw = layout.grid.frequency_step();
        let mut out_spec = vec![Complex64::new(0.0, 0.0); layout.grid.spectrum_len()];
        self.gauss_factors(dw, out_spec.len());
        let g = &self.gauss.1;
        if a == 0.0 {
            let total = c_out * self.spectrum[0].re + c_diff * self.psi[0].re;
            for (m, z) in out_spec.iter_mut().enumerate().take(layout.modes + 1) {
                *z = Complex64::new(total * g[m], 0.0);
            }
        } else {
            for (m, (z, psi)) in out_spec.iter_mut().zip(&self.psi).enumerate() {
                let f = self.spectrum.get(m).filter(|_| m < f_len).copied().unwrap_or_default();
                let mut e = f * c_out + psi * c_diff;
                if a < 0.0 {
                    e = e.conj();
                }
                *z = e * g[m];
            }
        }
        out_spec
    }

    /// One inverse real FFT: `φ_d` on `grid`.
    #[inline]
    fn inverse(
        &mut self,
        grid: Grid1,
        out_spec: &mut [Complex64],
        inv: Option<&InverseTransform>,
    ) -> Result<Vec<f64>, EtdeError> {
        let mut values = vec![0.0; grid.n()];
        let owned_inv;
        let inv = match inv {
            Some(i) => i,
            None => {
                owned_inv = self.planner.inverse(grid);
                &owned_inv
            }
        };
        self.scratch.resize(inv.scratch_len(), Complex64::new(0.0, 0.0));
        inv.process_with_scratch(out_spec, &mut values, &mut self.scratch)?;
        Ok(values)
    }

    /// Long horizons: keep the central window, tapered.
    #[inline]
    fn window(
        &mut self,
        layout: &Layout,
        window: Option<Window>,
        values: Vec<f64>,
    ) -> Result<Samples, EtdeError> {
        let mut out = Samples { grid: layout.grid, values, band: self.omega_cut, resolved: None };
        if let (true, Some(w)) = (layout.windowed, window) {
            let hh = out.grid.h();
            let want = etde_kernels::next_smooth((2.0 * w.half_width() / hh).ceil() as usize);
            if want < out.grid.n() {
                let cut = (out.grid.n() - want) / 2;
                let sub = Grid1::new(want, hh)?;
                if self.taper.as_ref().is_none_or(|(g, tw, _)| *g != sub || *tw != w) {
                    self.taper = Some((sub, w, (0..want).map(|k| w.taper(sub.x(k))).collect()));
                }
                let taper = self.taper.as_ref().map_or(&[][..], |(_, _, t)| t.as_slice());
                out.values = out.values[cut..cut + want].iter().zip(taper).map(|(v, t)| v * t).collect();
                out.grid = sub;
                out.band = self.omega_cut * w.band_factor();
                out.resolved = Some(w.resolved());
            }
        }
        Ok(out)
    }

    /// Exact moment recursion: `(∫ x φ_d, ∫ x² φ_d)`.
    #[inline]
    fn moments(
        &self,
        prev: &Density1,
        a: f64,
        cut: &CutMoments,
        filter: &Filter,
    ) -> Result<(f64, f64), EtdeError> {
        let (c_out, c_diff) = (filter.c_out, filter.c_diff);
        let m1e = c_out * prev.mean + c_diff * cut.q1;
        let m2e = c_out * prev.second_moment + c_diff * cut.q2;
        let second_moment = a * a * m2e + self.noise_var;
        if !second_moment.is_finite() {
            return Err(EtdeError::Numerics(format!(
                "the second moment of the predicted error overflows f64 (A = {a:e}, previous {:e}); \
                 the variance diverges faster than the horizon: lower thresholds.delays",
                prev.second_moment
            )));
        }
        Ok((a * m1e, second_moment))
    }
}

/// Where one step's new density lives.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Layout {
    /// Zero-padding factor `r` of the forward FFT.
    padding: usize,
    /// Whether the pushed transform is summed directly (small `|A|`).
    direct: bool,
    /// Whether the new density is to be cut down to the window.
    windowed: bool,
    /// The new grid, before any windowing.
    grid: Grid1,
    /// Retained modes of `φ_d`.
    modes: usize,
}

/// The cut integrals `q_k = ∫_{|x|≤Δ} x^k φ_{d−1}`, `k = 0, 1, 2`.
#[derive(Debug, Clone, Copy)]
pub(crate) struct CutMoments {
    /// Whether `Δ` lay beyond the grid cell (the integrals are then over
    /// the whole cell).
    pub(crate) clipped: bool,
    pub(crate) q0: f64,
    pub(crate) q1: f64,
    pub(crate) q2: f64,
}

/// One density's two pieces, `φ·1_{|x|≤Δ}` and `φ`, pushed to the next
/// grid's frequencies (before the noise): the class-resolved evolution
/// (`classes.rs`) combines several of them into each new density.
#[derive(Debug, Clone)]
pub(crate) struct Pushed {
    /// `Φ(|A| ω_m)`, valid for `m < full_len`.
    full: Vec<Complex64>,
    full_len: usize,
    /// `Ψ(|A| ω_m)`.
    cut: Vec<Complex64>,
    /// The cut integrals.
    pub(crate) moments: CutMoments,
    /// Quadrature nodes of the cut.
    pub(crate) nodes: usize,
}

impl Pushed {
    /// `P(|x| > Δ)` (0 when the threshold lay beyond the cell).
    pub(crate) fn p_event(&self) -> f64 {
        if self.moments.clipped {
            0.0
        } else {
            (1.0 - self.moments.q0).clamp(0.0, 1.0)
        }
    }
}

/// The event filter's weights: `p_γ,d`, `c_out` and `c_in − c_out`.
#[derive(Debug, Clone, Copy)]
struct Filter {
    p_event: f64,
    c_out: f64,
    c_diff: f64,
}

impl Filter {
    /// Clipped: the mass beyond `Δ` is below the mass outside the cell (its
    /// bound is in the error estimate), so `p_γ,d = 0` to that accuracy.
    #[inline]
    fn new(cut: &CutMoments, s: f64) -> Self {
        let p_event = if cut.clipped { 0.0 } else { (1.0 - cut.q0).clamp(0.0, 1.0) };
        let c_in = 1.0 / (1.0 - p_event * s);
        let c_out = (1.0 - s) * c_in;
        let c_diff = c_in - c_out;
        Self { p_event, c_out, c_diff }
    }
}

/// The new samples after the optional windowing.
#[derive(Debug)]
struct Samples {
    grid: Grid1,
    values: Vec<f64>,
    band: f64,
    resolved: Option<f64>,
}
