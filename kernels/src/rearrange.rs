//! Symmetric decreasing rearrangement of densities sampled on a centred
//! grid, and the distribution of the norm under the rearranged density.

/// Positions of a centred grid (`x_k = (k − n/2) h`) ordered by `|x_k|`,
/// the positive side first at equal `|x|`.
fn positions_by_radius(n: usize) -> Vec<usize> {
    let c = n / 2;
    let mut order = Vec::with_capacity(n);
    order.push(c);
    for j in 1..=c {
        if c + j < n {
            order.push(c + j);
        }
        order.push(c - j);
    }
    order
}

/// The symmetric decreasing rearrangement `φ*` of grid samples: the same
/// values (so the same mass), placed in decreasing order outwards from 0.
pub fn symmetric_decreasing(values: &[f64]) -> Vec<f64> {
    let mut sorted = values.to_vec();
    sorted.sort_by(|a, b| b.total_cmp(a));
    let mut out = vec![0.0; values.len()];
    for (v, pos) in sorted.into_iter().zip(positions_by_radius(values.len())) {
        out[pos] = v;
    }
    out
}

/// `F*(r) = ∫_{|x| ≤ r} φ*`: the largest mass that a set of measure `2r`
/// can hold (level sets filled from the top), for grid samples of spacing
/// `h`; linear in `r` within one cell.
pub fn rearranged_cdf(values: &[f64], h: f64, radii: &[f64]) -> Vec<f64> {
    let mut sorted = values.to_vec();
    sorted.sort_by(|a, b| b.total_cmp(a));
    let mut cum = Vec::with_capacity(sorted.len() + 1);
    let mut acc = 0.0;
    cum.push(0.0);
    for v in &sorted {
        acc += v.max(0.0) * h;
        cum.push(acc);
    }
    radii
        .iter()
        .map(|&r| {
            let cells = (2.0 * r / h).max(0.0);
            let m = cells.floor() as usize;
            if m >= sorted.len() {
                return acc;
            }
            cum[m] + (cells - m as f64) * sorted[m].max(0.0) * h
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rearrangement_of_a_bimodal_density() {
        let n = 8;
        let v = [0.0, 1.0, 3.0, 0.5, 0.2, 3.0, 1.0, 0.0];
        let r = symmetric_decreasing(&v);
        assert!((r[n / 2] - 3.0).abs() < 1e-15);
        assert!((r.iter().sum::<f64>() - v.iter().sum::<f64>()).abs() < 1e-14);
        // Non-increasing in |x|.
        for j in 1..n / 2 {
            assert!(r[n / 2 + j] <= r[n / 2 + j - 1] && r[n / 2 - j] <= r[n / 2 - j + 1]);
        }
        let cdf = rearranged_cdf(&v, 1.0, &[0.5, 1.0, 100.0]);
        for (a, b) in cdf.iter().zip([3.0, 6.0, 8.7]) {
            assert!((a - b).abs() < 1e-14, "{a} vs {b}");
        }
    }
}
