//! Compensated summation (Kahan–Babuška, also called Neumaier's): the
//! error of each addition is carried in a second accumulator.

/// Kahan–Babuška compensated summation.
#[derive(Debug, Default, Clone, Copy)]
pub struct KahanSum {
    sum: f64,
    c: f64,
}

impl KahanSum {
    /// Add one term.
    #[inline]
    pub fn add(&mut self, x: f64) {
        let t = self.sum + x;
        if self.sum.abs() >= x.abs() {
            self.c += (self.sum - t) + x;
        } else {
            self.c += (x - t) + self.sum;
        }
        self.sum = t;
    }

    /// The compensated sum.
    #[inline]
    pub fn value(&self) -> f64 {
        self.sum + self.c
    }
}

/// Kahan sum of a slice.
pub fn kahan_sum(xs: &[f64]) -> f64 {
    let mut k = KahanSum::default();
    xs.iter().for_each(|&x| k.add(x));
    k.value()
}
