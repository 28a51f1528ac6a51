//! FFT-friendly sizes.

/// The smallest even number `≥ n` of the form `2^a·3^b` (`a ≥ 1`).
///
/// Such lengths keep real FFTs fast: rustfft (under realfft) has radix-2
/// and radix-3 butterflies, and larger prime factors fall back to slower
/// algorithms (Rader, Bluestein).
pub fn next_smooth(n: usize) -> usize {
    let n = n.max(2);
    let mut best = usize::MAX;
    let mut p3 = 1usize;
    while p3 < 2 * n {
        let mut v = 2 * p3;
        while v < n {
            v *= 2;
        }
        best = best.min(v);
        p3 = match p3.checked_mul(3) {
            Some(p) => p,
            None => break,
        };
    }
    best
}

#[cfg(test)]
mod tests {
    use super::next_smooth;

    fn is_smooth_even(mut v: usize) -> bool {
        if !v.is_multiple_of(2) {
            return false;
        }
        while v.is_multiple_of(2) {
            v /= 2;
        }
        while v.is_multiple_of(3) {
            v /= 3;
        }
        v == 1
    }

    #[test]
    fn smallest_smooth_even_at_least_n() {
        for n in 0..3000 {
            let s = next_smooth(n);
            assert!(s >= n && is_smooth_even(s), "n = {n}, s = {s}");
            // Slow oracle: scan upwards.
            let mut t = n.max(2);
            while !is_smooth_even(t) {
                t += 1;
            }
            assert_eq!(s, t, "n = {n}");
        }
    }
}
