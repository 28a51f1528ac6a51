//! `[numerics]`: the evolution's accuracy settings and the one rule of
//! `numerics.max_memory`, read by every command that sizes memory.

use super::job::JobFile;
use super::range::{bytes, int_in};
use crate::engine::scalar::EvolutionParams;
use crate::error::EtdeError;
use crate::tolerances as tol;

/// `numerics.max_memory` in bytes: in `[2^20, 2^60]` (else an error naming
/// the key), default half the machine ([`tol::default_max_memory`]). The
/// one rule for every command.
pub fn max_memory(job: &JobFile) -> Result<u64, EtdeError> {
    match job.numerics.as_ref().and_then(|n| n.max_memory) {
        None => Ok(tol::default_max_memory()),
        Some(v) => bytes("numerics.max_memory", v),
    }
}

/// The evolution's `[numerics]` (defaults in `etde::tolerances`).
pub(crate) fn numerics(job: &JobFile) -> Result<EvolutionParams, EtdeError> {
    let mut p = EvolutionParams::default();
    if let Some(n) = &job.numerics {
        if let Some(v) = n.panel_nodes {
            p.panel_nodes = int_in("numerics.panel_nodes", v, 2, 64)?;
        }
        if let Some(v) = n.panel_phase {
            p.panel_phase = v;
        }
        if let Some(v) = n.domain_sigmas {
            p.domain_sigmas = v;
        }
        if let Some(v) = n.band_eps {
            p.band_eps = v;
        }
        if let Some(v) = n.oversample {
            p.oversample = v;
        }
        if let Some(v) = n.min_points {
            p.min_points = int_in("numerics.min_points", v, 8, 1 << 26)?;
        }
        if let Some(v) = n.max_points {
            p.max_points = int_in("numerics.max_points", v, 8, 1 << 27)?;
        }
        if let Some(v) = n.window_points {
            p.window_points = int_in("numerics.window_points", v, 64, 1 << 22)?;
        }
        if let Some(v) = n.horizon_tol {
            p.horizon_tol = v;
        }
        if let Some(v) = n.max_delays {
            p.max_delays = int_in("numerics.max_delays", v, 1, tol::MAX_DELAYS_LIMIT as i64)?;
        }
        p.max_memory = max_memory(job)?;
    }
    p.validate()?;
    Ok(p)
}
