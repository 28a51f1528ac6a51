//! Progress lines with an estimate of the time left for the order-n
//! engines, whose steps cost unequal amounts (the mixture's step d costs
//! about d times the first).

use std::time::Instant;

/// Work done against the whole run's, timed from the start.
pub(crate) struct Eta {
    start: Instant,
    total: f64,
    done: f64,
}

impl Eta {
    /// A run of `total` work units.
    pub(crate) fn new(total: f64) -> Self {
        Self { start: Instant::now(), total, done: 0.0 }
    }

    /// `work` more units done, now at delay `d` of `len`: one progress line
    /// (to `progress`) with the time left at the rate so far.
    pub(crate) fn step(
        &mut self,
        progress: &crate::progress::Progress,
        what: &str,
        work: f64,
        d: usize,
        len: usize,
    ) {
        self.done += work;
        let elapsed = self.start.elapsed().as_secs_f64();
        let left =
            if self.done > 0.0 { elapsed * (self.total - self.done).max(0.0) / self.done } else { 0.0 };
        progress.report(&format!("{what} (about {left:.0} s left): delay"), d, Some(len));
    }
}

/// The mixture engine's work up to delay `len`: step d evaluates about d
/// parts of nodes.
pub(crate) fn mixture_work(len: usize) -> f64 {
    let l = len as f64;
    l * (l + 1.0) / 2.0
}
