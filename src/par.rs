//! Parallelism as an explicit argument. Results never depend on it: work
//! is split into independent pieces whose results are combined in a fixed
//! order.

use crate::error::EtdeError;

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
    pub(crate) fn map_indexed<T: Send>(self, n: usize, f: impl Fn(usize) -> T + Sync + Send) -> Vec<T> {
        match self {
            Par::Seq => (0..n).map(f).collect(),
            Par::Rayon => {
                use rayon::prelude::*;
                (0..n).into_par_iter().map(f).collect()
            }
        }
    }

    /// Threads this may run on: 1 for [`Par::Seq`], the pool's size under
    /// [`Par::Rayon`] (the `--threads` budget inside a command).
    pub fn threads(self) -> usize {
        match self {
            Par::Seq => 1,
            Par::Rayon => rayon::current_num_threads(),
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

/// Work spawned from a [`Par::scope`]: started at once on the calling
/// thread under [`Par::Seq`], queued for the pool under [`Par::Rayon`].
pub(crate) enum Spawner<'a, 's> {
    /// Run each job where it is spawned.
    Seq,
    /// Queue each job on rayon's scope.
    Rayon(&'a rayon::Scope<'s>),
}

impl<'s> Spawner<'_, 's> {
    /// Run `job` (now, or on the pool before the scope ends); it may spawn
    /// more.
    pub(crate) fn spawn(&self, job: impl for<'b> FnOnce(&Spawner<'b, 's>) + Send + 's) {
        match self {
            Spawner::Seq => job(&Spawner::Seq),
            Spawner::Rayon(s) => s.spawn(move |inner| job(&Spawner::Rayon(inner))),
        }
    }
}

impl Par {
    /// Run `work` with a [`Spawner`]; returns once everything spawned has
    /// run. Jobs store their results by index, so the results do not
    /// depend on the order they ran in.
    pub(crate) fn scope<'s>(self, work: impl for<'b> FnOnce(&Spawner<'b, 's>) + Send + 's) {
        match self {
            Par::Seq => work(&Spawner::Seq),
            Par::Rayon => rayon::scope(move |s| work(&Spawner::Rayon(s))),
        }
    }
}

/// The thread budget: `--threads`, else `SLURM_CPUS_PER_TASK`, else the
/// machine's available parallelism.
pub(crate) fn thread_budget(given: Option<usize>) -> Result<usize, EtdeError> {
    use crate::error::invalid;
    use crate::limits::{check_threads, MAX_THREADS};
    if let Some(t) = given {
        return check_threads("--threads", i64::try_from(t).unwrap_or(i64::MAX));
    }
    if let Ok(v) = std::env::var("SLURM_CPUS_PER_TASK") {
        return match v.trim().parse::<usize>() {
            Ok(t) if (1..=MAX_THREADS).contains(&t) => Ok(t),
            _ => Err(invalid(
                "SLURM_CPUS_PER_TASK",
                v,
                &format!("an integer in [1, {MAX_THREADS}] (or pass --threads)"),
            )),
        };
    }
    Ok(std::thread::available_parallelism().map_or(1, |n| n.get()))
}

/// Run `work` on a pool of `threads` threads (its `Par`: [`Par::Seq`] for
/// one thread, [`Par::Rayon`] on the pool otherwise). Everything the work
/// runs on rayon — also code that asks for [`Par::default`] — runs on that
/// pool, so `threads = 1` uses one core.
pub(crate) fn with_pool<T: Send>(threads: usize, work: impl FnOnce(Par) -> T + Send) -> Result<T, EtdeError> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .thread_name(|i| format!("etde-{i}"))
        .build()
        .map_err(|e| EtdeError::Numerics(format!("cannot start {threads} threads: {e}")))?;
    let par = if threads == 1 { Par::Seq } else { Par::Rayon };
    Ok(pool.install(|| work(par)))
}
