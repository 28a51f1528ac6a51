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
