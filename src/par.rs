//! Parallelism as an explicit argument. Results never depend on it: work
//! is split into independent pieces whose results are combined in a fixed
//! order.

/// How a computation may use threads.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Par {
    /// On the calling thread.
    Seq,
    /// On rayon's global pool.
    #[default]
    Rayon,
}

impl Par {
    /// `f(0), f(1), …, f(n − 1)` in order, in parallel under [`Par::Rayon`].
    pub fn map_indexed<T: Send>(self, n: usize, f: impl Fn(usize) -> T + Sync + Send) -> Vec<T> {
        match self {
            Par::Seq => (0..n).map(f).collect(),
            Par::Rayon => {
                use rayon::prelude::*;
                (0..n).into_par_iter().map(f).collect()
            }
        }
    }

    /// Run `a` and `b`, in parallel under [`Par::Rayon`].
    pub fn join<A, B, RA, RB>(self, a: A, b: B) -> (RA, RB)
    where
        A: FnOnce() -> RA + Send,
        B: FnOnce() -> RB + Send,
        RA: Send,
        RB: Send,
    {
        match self {
            Par::Seq => (a(), b()),
            Par::Rayon => rayon::join(a, b),
        }
    }
}
