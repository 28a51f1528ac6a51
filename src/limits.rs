//! Memory and time estimates that every command checks before it
//! allocates what an input drives (the user guide,
//! `docs/guide/src/reliability.md`: limits before allocation): over the limit is a bad-input error
//! (exit 2) naming the key and the estimate. The limits are numbers here;
//! `numerics.max_memory` of a job is validated in `config::max_memory`
//! (default [`crate::tolerances::default_max_memory`]).

use crate::error::{invalid, EtdeError};

/// Monte Carlo node-periods above which a job is refused: about ten days
/// at the measured 9e7 node-periods per second on two cores.
pub(crate) const MAX_NODE_PERIODS: f64 = 1e14;

/// The most threads a job may ask for (`--threads`, Python's `threads=`,
/// `SLURM_CPUS_PER_TASK`): more is a bad-input error, not a hang while the
/// pool starts them.
pub(crate) const MAX_THREADS: usize = 4096;

/// `threads` checked against `[1, MAX_THREADS]`, the error naming `key`.
pub fn check_threads(key: &str, threads: i64) -> Result<usize, EtdeError> {
    match usize::try_from(threads) {
        Ok(t) if (1..=MAX_THREADS).contains(&t) => Ok(t),
        _ => Err(threads_error(key, threads)),
    }
}

/// The error for a thread count `shown` outside `[1, MAX_THREADS]`.
pub fn threads_error(key: &str, shown: impl std::fmt::Display) -> EtdeError {
    invalid(key, shown, &format!("an integer in [1, {MAX_THREADS}]"))
}

/// Bytes in words people read.
pub(crate) fn human_bytes(b: f64) -> String {
    const UNITS: [&str; 6] = ["bytes", "KiB", "MiB", "GiB", "TiB", "PiB"];
    let mut v = b;
    let mut u = 0;
    while v >= 1024.0 && u + 1 < UNITS.len() {
        v /= 1024.0;
        u += 1;
    }
    if u == 0 {
        format!("{b:.0} bytes")
    } else {
        format!("{v:.1} {}", UNITS[u])
    }
}

/// Refuse `bytes` over `limit`, naming `key` (what drives the size) and
/// what was given.
pub(crate) fn check_memory(
    key: &str,
    given: impl std::fmt::Display,
    bytes: f64,
    limit: u64,
) -> Result<(), EtdeError> {
    if bytes.is_finite() && bytes <= limit as f64 {
        return Ok(());
    }
    Err(invalid(
        key,
        given,
        &format!(
            "a size whose memory fits numerics.max_memory = {} (this needs about {})",
            human_bytes(limit as f64),
            human_bytes(bytes)
        ),
    ))
}

/// Refuse Monte Carlo work over [`MAX_NODE_PERIODS`].
pub(crate) fn check_node_periods(nodes: usize, periods: usize, replications: usize) -> Result<(), EtdeError> {
    let work = nodes as f64 * periods as f64 * replications as f64;
    if work <= MAX_NODE_PERIODS {
        return Ok(());
    }
    Err(invalid(
        "simulate.periods",
        format!("{periods} (x replications {replications} x nodes {nodes} = {work:.1e} node-periods)"),
        &format!(
            "at most {MAX_NODE_PERIODS:.0e} node-periods per run (about ten days on two cores at 9e7/s); \
             lower simulate.periods or simulate.replications, or split the study with etde batch"
        ),
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_in_words_and_refusals_name_the_key() {
        assert_eq!(human_bytes(512.0), "512 bytes");
        assert_eq!(human_bytes(3.0 * 1024.0 * 1024.0 * 1024.0), "3.0 GiB");
        let e = check_memory("region.p_event_points", 100000, 6.4e11, 1 << 30).unwrap_err().to_string();
        assert!(e.contains("region.p_event_points") && e.contains("GiB"), "{e}");
        assert!(check_memory("k", 1, 10.0, 1 << 20).is_ok());
        assert!(check_node_periods(5, 1 << 40, 40).is_err());
        assert!(check_node_periods(5, 20_000, 40).is_ok());
    }
}
