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
        Self { a, r }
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
        for (i, wi) in w.iter_mut().enumerate().take(len) {
            let z = (start + i as i64) as f64 - t;
            *wi = k * (-z * z * inv).exp();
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
                let (x, y, z) = (self.axis(u[0], shape[0]), self.axis(u[1], shape[1]), self.axis(u[2], shape[2]));
                let mut acc = 0.0;
                for i in 0..x.len {
                    let mut si = 0.0;
                    for j in 0..y.len {
                        let off = ((x.start as usize + i) * shape[1] + y.start as usize + j) * shape[2] + z.start as usize;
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
                let (x, y, z) = (self.axis(u[0], shape[0]), self.axis(u[1], shape[1]), self.axis(u[2], shape[2]));
                for i in 0..x.len {
                    for j in 0..y.len {
                        let c = m * x.w[i] * y.w[j];
                        let off = ((x.start as usize + i) * shape[1] + y.start as usize + j) * shape[2] + z.start as usize;
                        let row = &mut s[off..][..z.len];
                        row.iter_mut().zip(&z.w[..z.len]).for_each(|(v, w)| *v += c * w);
                    }
                }
            }
        }
        true
    }
}
