//! Standard normals by the ziggurat of Marsaglia and Tsang (2000) with 256
//! layers, in the form of Doornik (2005) that `rand_distr` also uses: one
//! 64-bit word gives the layer (its low 8 bits) and a signed uniform (its
//! high 52 bits); about 98.5 % of words are accepted by one multiply and one
//! compare, which [`fast`] does for a whole batch; the rest finish one by
//! one in [`finish`], drawing more words.

use std::sync::OnceLock;

/// Layers.
const LAYERS: usize = 256;
/// Right edge of the base layer (the tail starts here).
pub(crate) const R: f64 = 3.654_152_885_361_009;
/// Area of every layer (base layer with its tail included).
const V: f64 = 0.004_928_673_233_99;

/// Layer edges `x[0..=256]` (`x[0] = V / f(R)`, the base layer's width with
/// its tail; `x[1] = R`; `x[256] = 0`) and the density at them.
#[derive(Debug)]
pub(crate) struct Tables {
    pub(crate) x: [f64; LAYERS + 1],
    pub(crate) f: [f64; LAYERS + 1],
}

/// `exp(−x²/2)` (the unnormalised density). `libm`'s `exp` and `log`
/// (pure Rust) rather than the platform's, so the tables and the draws are
/// the same bits on every machine, whatever its C library.
#[inline]
fn pdf(x: f64) -> f64 {
    libm::exp(-0.5 * x * x)
}

/// The tables, computed on first use by the recurrence
/// `x[i+1] = sqrt(−2 ln(V / x[i] + f(x[i])))` (equal areas).
pub(crate) fn tables() -> &'static Tables {
    static T: OnceLock<Tables> = OnceLock::new();
    T.get_or_init(|| {
        let mut x = [0.0; LAYERS + 1];
        x[0] = V / pdf(R);
        x[1] = R;
        for i in 1..LAYERS - 1 {
            x[i + 1] = (-2.0 * libm::log(V / x[i] + pdf(x[i]))).sqrt();
        }
        x[LAYERS] = 0.0;
        let f = std::array::from_fn(|i| pdf(x[i]));
        Tables { x, f }
    })
}

/// Layer and `x = u · x[layer]` of one word (`u` uniform on `[−1, 1)`).
#[inline(always)]
fn candidate(t: &Tables, w: u64) -> (usize, f64, f64) {
    let i = (w & 0xff) as usize;
    let u = f64::from_bits((w >> 12) | 0x4000_0000_0000_0000) - 3.0;
    (i, u, u * t.x[i])
}

/// The fast path over a batch: `out[j]` is word `j`'s candidate; the
/// indices of the words it rejects fill `rejected` from the front, and
/// their count is returned (`rejected` as long as `words`, at most 2^16).
#[inline]
pub(crate) fn fast(t: &Tables, words: &[u64], out: &mut [f64], rejected: &mut [u16]) -> usize {
    let mut count = 0;
    for (j, (o, &w)) in out.iter_mut().zip(words).enumerate() {
        let (i, _, x) = candidate(t, w);
        *o = x;
        rejected[count] = j as u16;
        count += usize::from(x.abs() >= t.x[i + 1]);
    }
    count
}

/// Uniform on the open interval `(0, 1)` from one word.
#[inline]
fn open01(w: u64) -> f64 {
    ((w >> 11) as f64 + 0.5) * (1.0 / (1u64 << 53) as f64)
}

/// The draw whose first word `w` the fast path rejected, finished with
/// further words from `next`: the wedge test, or the tail beyond `R`
/// (Marsaglia's method), and new words as long as they are rejected.
pub(crate) fn finish(t: &Tables, w: u64, next: &mut impl FnMut() -> u64) -> f64 {
    let (mut i, mut u, mut x) = candidate(t, w);
    loop {
        if i == 0 {
            return tail(u, next);
        }
        let v = super::lanes::unit_interval(next());
        if t.f[i + 1] + (t.f[i] - t.f[i + 1]) * v < pdf(x) {
            return x;
        }
        (i, u, x) = candidate(t, next());
        if x.abs() < t.x[i + 1] {
            return x;
        }
    }
}

/// A normal beyond `R` with the sign of `u`.
fn tail(u: f64, next: &mut impl FnMut() -> u64) -> f64 {
    loop {
        let x = libm::log(open01(next())) / R;
        let y = libm::log(open01(next()));
        if -2.0 * y >= x * x {
            return if u < 0.0 { x - R } else { R - x };
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    #[allow(clippy::excessive_precision)] // the published digits, as printed there
    fn tables_match_rand_distrs_published_ones() {
        // Values from rand_distr 0.6's ziggurat_tables.rs (ZIG_NORM_X,
        // generated there by its own script): an independent computation.
        let t = tables();
        for (i, want) in [
            (0, 3.910_757_959_537_090_045),
            (2, 3.449_278_298_560_964_462),
            (15, 2.732_685_359_042_827_056),
            (252, 0.375_121_332_850_465_727),
            (255, 0.215_241_895_913_273_806),
        ] {
            assert!((t.x[i] - want).abs() < 1e-12 * want, "x[{i}] = {} vs {want}", t.x[i]);
        }
        assert!(t.x.windows(2).all(|w| w[0] > w[1]));
    }
}
