//! Anderson acceleration of a fixed-point iteration `x ← G(x)` (type II,
//! a short memory): the next iterate is the combination of the last
//! `G(x_i)` whose residuals `G(x_i) − x_i` combine to the least norm. For a
//! map that contracts linearly (the coupled network model's laws, ratio
//! 0.44 on a jammed network) it takes a handful of iterations where the
//! plain iteration takes dozens. A step whose residual grows restarts the
//! memory (the plain step is then taken).

/// The accelerator's state: the last iterates and their images.
#[derive(Debug, Clone, Default)]
pub struct Anderson {
    memory: usize,
    xs: Vec<Vec<f64>>,
    gs: Vec<Vec<f64>>,
    last_residual: f64,
}

fn norm2(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum()
}

impl Anderson {
    /// Remember at most `memory` differences.
    pub fn new(memory: usize) -> Self {
        Self { memory, xs: Vec::new(), gs: Vec::new(), last_residual: f64::INFINITY }
    }

    /// The next iterate from `x` and its image `g = G(x)`.
    pub fn step(&mut self, x: &[f64], g: &[f64]) -> Vec<f64> {
        let residual = norm2(&x.iter().zip(g).map(|(a, b)| b - a).collect::<Vec<_>>());
        if residual > 4.0 * self.last_residual || !residual.is_finite() {
            self.xs.clear();
            self.gs.clear();
        }
        self.last_residual = residual;
        self.xs.push(x.to_vec());
        self.gs.push(g.to_vec());
        if self.xs.len() > self.memory + 1 {
            self.xs.remove(0);
            self.gs.remove(0);
        }
        let m = self.xs.len() - 1;
        if m == 0 {
            return g.to_vec();
        }
        let f = |i: usize| -> Vec<f64> { self.gs[i].iter().zip(&self.xs[i]).map(|(a, b)| a - b).collect() };
        let fm = f(m);
        // Differences of residuals and images against the newest.
        let df: Vec<Vec<f64>> = (0..m).map(|i| fm.iter().zip(f(i)).map(|(a, b)| a - b).collect()).collect();
        let dg: Vec<Vec<f64>> =
            (0..m).map(|i| self.gs[m].iter().zip(&self.gs[i]).map(|(a, b)| a - b).collect()).collect();
        // Normal equations (df^T df + εI) γ = df^T fm, small m.
        let mut a = vec![vec![0.0; m]; m];
        let mut rhs = vec![0.0; m];
        for i in 0..m {
            for j in 0..m {
                a[i][j] = df[i].iter().zip(&df[j]).map(|(p, q)| p * q).sum();
            }
            rhs[i] = df[i].iter().zip(&fm).map(|(p, q)| p * q).sum();
        }
        let scale = (0..m).map(|i| a[i][i]).fold(0.0, f64::max);
        for (i, row) in a.iter_mut().enumerate() {
            row[i] += crate::tolerances::ANDERSON_RIDGE * scale + f64::MIN_POSITIVE;
        }
        let Some(gamma) = solve_small(a, rhs) else { return g.to_vec() };
        let mut next = self.gs[m].clone();
        for (i, gi) in gamma.iter().enumerate() {
            for (n, d) in next.iter_mut().zip(&dg[i]) {
                *n -= gi * d;
            }
        }
        next
    }
}

/// Gaussian elimination with partial pivoting (`None` when singular).
fn solve_small(mut a: Vec<Vec<f64>>, mut b: Vec<f64>) -> Option<Vec<f64>> {
    let n = b.len();
    for c in 0..n {
        let p = (c..n).max_by(|&i, &j| a[i][c].abs().total_cmp(&a[j][c].abs()))?;
        if a[p][c] == 0.0 || !a[p][c].is_finite() {
            return None;
        }
        a.swap(c, p);
        b.swap(c, p);
        for r in c + 1..n {
            let f = a[r][c] / a[c][c];
            let (top, bottom) = a.split_at_mut(r);
            for (x, &y) in bottom[0][c..n].iter_mut().zip(&top[c][c..n]) {
                *x -= f * y;
            }
            b[r] -= f * b[c];
        }
    }
    let mut x = vec![0.0; n];
    for r in (0..n).rev() {
        let s: f64 = (r + 1..n).map(|k| a[r][k] * x[k]).sum();
        x[r] = (b[r] - s) / a[r][r];
    }
    Some(x)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_linear_contraction_converges_in_a_few_steps() {
        // G(x) = M x + c with a slow mode (0.9) and a fast one.
        let g = |x: &[f64]| vec![0.9 * x[0] + 0.05 * x[1] + 1.0, 0.2 * x[1] - 0.3];
        let fixed = {
            let x1: f64 = -0.3 / 0.8;
            let x0 = (1.0 + 0.05 * x1) / 0.1;
            [x0, x1] as [f64; 2]
        };
        let mut acc = Anderson::new(3);
        let mut x = vec![0.0, 0.0];
        let mut steps = 0;
        while (x[0] - fixed[0]).abs() + (x[1] - fixed[1]).abs() > 1e-10 {
            let gx = g(&x);
            x = acc.step(&x, &gx);
            steps += 1;
            assert!(steps < 20, "{x:?}");
        }
        // The plain iteration needs about 220 steps for 1e-10.
        assert!(steps <= 8, "{steps} steps");
    }
}
