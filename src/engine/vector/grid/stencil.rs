//! The Gaussian that moves values between the lattice and points off it:
//! interpolation `f(u) = Σ_j h_j G_a(u − u_j)` of `f = G_a ∗ h` (the
//! trapezoid rule, spectrally accurate since `h` is smooth), and its
//! adjoint, spreading a point mass `m δ(u − p)` as `m G_a(u_j − p)`.
//! Separable: `G_a` is a product of 1-D Gaussians, cut at `r` cells.
//! Lattice index `j` on an axis of `N` points sits at `u = j − N/2`.

/// Per-axis weights of the stencil around a point.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Stencil {
    a: f64,
    r: i64,
    /// `exp(−(2i+1)/(2a²))`, `i = 0..2r`: the weights' ratios follow
    /// `w_{i+1} = w_i · exp(−z_0/a²) · g_i` (two exponentials per axis).
    g: [f64; 64],
}

/// First (unwrapped) index and the weights along one axis.
pub(crate) struct Axis {
    pub(crate) start: i64,
    pub(crate) w: [f64; 64],
    pub(crate) len: usize,
}

impl Stencil {
    /// Gaussian of standard deviation `a` cells, cut at `radius · a`.
    pub(crate) fn new(a: f64, radius: f64) -> Self {
        let r = ((a * radius).ceil() as i64).clamp(1, 31);
        let mut g = [0.0; 64];
        for (i, gi) in g.iter_mut().enumerate() {
            *gi = (-(2.0 * i as f64 + 1.0) / (2.0 * a * a)).exp();
        }
        Self { a, r, g }
    }

    /// Cells from the centre to the stencil's edge.
    pub(crate) fn reach(&self) -> i64 {
        self.r
    }

    /// `σ²` of the gridding Gaussian.
    pub(crate) fn var(&self) -> f64 {
        self.a * self.a
    }

    pub(crate) fn axis(&self, u: f64, n: usize) -> Axis {
        let t = u + (n / 2) as f64;
        let c = t.round() as i64;
        let start = c - self.r;
        let len = (2 * self.r + 1) as usize;
        let mut w = [0.0; 64];
        let k = 1.0 / ((std::f64::consts::TAU).sqrt() * self.a);
        let inv = 0.5 / (self.a * self.a);
        // z_i = z_0 + i; exp(−z_i²/2a²) by the ratio recurrence.
        let z0 = start as f64 - t;
        let f = (-z0 / (self.a * self.a)).exp();
        let mut v = k * (-z0 * z0 * inv).exp();
        for (i, wi) in w.iter_mut().enumerate().take(len) {
            *wi = v;
            v *= f * self.g[i];
        }
        Axis { start, w, len }
    }

    /// Whether the whole stencil around `u` lies inside the lattice.
    pub(crate) fn inside(&self, u: &[f64], shape: &[usize]) -> bool {
        u.iter().zip(shape).all(|(&x, &n)| {
            let t = x + (n / 2) as f64;
            t.is_finite() && t.round() as i64 - self.r >= 0 && t.round() as i64 + self.r < n as i64
        })
    }

    /// `f(u)` from the lattice values `h` (row-major, `shape`); 0 when the
    /// stencil would leave the lattice (the box holds `cover` standard
    /// deviations, so the density there is below its tail).
    pub(crate) fn interp(&self, h: &[f64], shape: &[usize], u: &[f64]) -> f64 {
        if !self.inside(u, shape) {
            return 0.0;
        }
        match shape.len() {
            2 => {
                let (x, y) = (self.axis(u[0], shape[0]), self.axis(u[1], shape[1]));
                let mut acc = 0.0;
                for i in 0..x.len {
                    let row = &h[(x.start as usize + i) * shape[1] + y.start as usize..][..y.len];
                    let s: f64 = row.iter().zip(&y.w[..y.len]).map(|(a, b)| a * b).sum();
                    acc += x.w[i] * s;
                }
                acc
            }
            _ => {
                let (x, y, z) =
                    (self.axis(u[0], shape[0]), self.axis(u[1], shape[1]), self.axis(u[2], shape[2]));
                let mut acc = 0.0;
                for i in 0..x.len {
                    let mut si = 0.0;
                    for j in 0..y.len {
                        let off = ((x.start as usize + i) * shape[1] + y.start as usize + j) * shape[2]
                            + z.start as usize;
                        let row = &h[off..][..z.len];
                        let s: f64 = row.iter().zip(&z.w[..z.len]).map(|(a, b)| a * b).sum();
                        si += y.w[j] * s;
                    }
                    acc += x.w[i] * si;
                }
                acc
            }
        }
    }

    /// Add `m G_a(u_j − u)` to the lattice `s`; false (nothing added)
    /// when the stencil would leave the lattice.
    pub(crate) fn spread(&self, s: &mut [f64], shape: &[usize], u: &[f64], m: f64) -> bool {
        if !self.inside(u, shape) {
            return false;
        }
        match shape.len() {
            2 => {
                let (x, y) = (self.axis(u[0], shape[0]), self.axis(u[1], shape[1]));
                for i in 0..x.len {
                    let c = m * x.w[i];
                    let row = &mut s[(x.start as usize + i) * shape[1] + y.start as usize..][..y.len];
                    row.iter_mut().zip(&y.w[..y.len]).for_each(|(v, w)| *v += c * w);
                }
            }
            _ => {
                let (x, y, z) =
                    (self.axis(u[0], shape[0]), self.axis(u[1], shape[1]), self.axis(u[2], shape[2]));
                for i in 0..x.len {
                    for j in 0..y.len {
                        let c = m * x.w[i] * y.w[j];
                        let off = ((x.start as usize + i) * shape[1] + y.start as usize + j) * shape[2]
                            + z.start as usize;
                        let row = &mut s[off..][..z.len];
                        row.iter_mut().zip(&z.w[..z.len]).for_each(|(v, w)| *v += c * w);
                    }
                }
            }
        }
        true
    }
}

/// `f̃(ũ) = ratio · f(M ũ)` on a whole lattice of `new` cells, `f = G_a ∗ h`
/// from the lattice `h` of `old` cells, for an upper-triangular `M` (old
/// cells per new cell): the stencil sum in three (n = 3) or two 1-D passes
/// along the old axes, last axis first — the same sum as point by point,
/// at `(2r+1)` instead of `(2r+1)ⁿ` operations per point. Old indices
/// outside the lattice contribute nothing.
pub(crate) fn resample(
    st: &Stencil,
    h: &[f64],
    old: &[usize],
    new: &[usize],
    m: &nalgebra::DMatrix<f64>,
    ratio: f64,
) -> Vec<f64> {
    use rayon::prelude::*;
    let n = old.len();
    let c = |j: usize, k: usize| j as f64 - (k / 2) as f64;
    // One 1-D pass: out[o][q][i] = Σ_j src[o][j][i'] w_j(t(q, i)), where the
    // pass axis (length `len_in`) becomes `len_out`; `inner` is the stride
    // block after it; `t` gives the old coordinate for output index q and
    // the trailing (already new) index block.
    fn pass(
        st: &Stencil,
        src: &[f64],
        outer: usize,
        len_in: usize,
        len_out: usize,
        inner: usize,
        t: &(dyn Fn(usize, usize) -> f64 + Sync),
    ) -> Vec<f64> {
        let mut out = vec![0.0; outer * len_out * inner];
        out.par_chunks_mut(len_out * inner).enumerate().for_each(|(o, dst)| {
            let s = &src[o * len_in * inner..(o + 1) * len_in * inner];
            for q in 0..len_out {
                for i in 0..inner {
                    let ax = st.axis(t(q, i), len_in);
                    let mut acc = 0.0;
                    for (k, w) in ax.w[..ax.len].iter().enumerate() {
                        let j = ax.start + k as i64;
                        if j >= 0 && (j as usize) < len_in {
                            acc += s[j as usize * inner + i] * w;
                        }
                    }
                    dst[q * inner + i] = acc;
                }
            }
        });
        out
    }
    if n == 2 {
        let (m11, m12, m22) = (m[(0, 0)], m[(0, 1)], m[(1, 1)]);
        // Axis 1: (j1, j2) → (j1, k2).
        let g1 = pass(st, h, old[0], old[1], new[1], 1, &|q, _| m22 * c(q, new[1]));
        // Axis 0: (j1, k2) → (k1, k2).
        let mut f = pass(st, &g1, 1, old[0], new[0], new[1], &|q, i| m11 * c(q, new[0]) + m12 * c(i, new[1]));
        f.iter_mut().for_each(|v| *v *= ratio);
        return f;
    }
    let (m11, m12, m13, m22, m23, m33) = (m[(0, 0)], m[(0, 1)], m[(0, 2)], m[(1, 1)], m[(1, 2)], m[(2, 2)]);
    let g1 = pass(st, h, old[0] * old[1], old[2], new[2], 1, &|q, _| m33 * c(q, new[2]));
    let g2 = pass(st, &g1, old[0], old[1], new[1], new[2], &|q, i| m22 * c(q, new[1]) + m23 * c(i, new[2]));
    let mut f = pass(st, &g2, 1, old[0], new[0], new[1] * new[2], &|q, i| {
        m11 * c(q, new[0]) + m12 * c(i / new[2], new[1]) + m13 * c(i % new[2], new[2])
    });
    f.iter_mut().for_each(|v| *v *= ratio);
    f
}
