//! The distortion after the update: the time-average squared error once a
//! delivered update has reset it.
//!
//! In a period whose idle state is `d` (the last delivered update was
//! `d + 1` periods ago) the error before the update is `x ~ φ_d`; an event
//! fires when `|x| > Δ_{d+1}` and is delivered with probability `s`, and a
//! delivered update resets the error to 0. The error after the update is
//! therefore `x` with probability `1 − s·1{|x| > Δ_{d+1}}` and 0 otherwise,
//! and its time average is
//!
//! ```text
//! D_after = Σ_{d≥0} π(I,d) U_d,   U_d = (1 − s) E_d[x²] + s ∫_{|x|≤Δ_{d+1}} x² φ_d
//! ```
//!
//! (`U_d` is [`super::StepReport::undelivered_second_moment`] of step
//! `d + 1`). The next period's error is `A·(error after the update) + w`,
//! so the pre-update distortion `D_pre = Σ_d π(I,d) E_d[x²]` (the expected
//! predicted-error variance, up to the squared means, which vanish for the
//! symmetric densities of the engine) satisfies `D_pre = A² D_after + Σw`
//! exactly; with `A = 0` it gives nothing, which is why `D_after` is summed
//! from the `U_d` directly. Beyond `D` the terms are continued by the same
//! horizon bookkeeping as the expected variance ([`super::HorizonMonitor`]).

use super::evolve::EvolutionResult;
use super::horizon::{HorizonMonitor, HorizonValue};

/// `U_d`, `d = 0..D−1` (index `d`): the second moment of `φ_d` that
/// survives the update of the period in idle state `d`.
pub(crate) fn undelivered_second_moments(result: &EvolutionResult) -> Vec<f64> {
    result.steps.iter().map(|s| s.undelivered_second_moment).collect()
}

/// `D_after = Σ_d π(I,d) U_d` with its horizon error (the terms beyond the
/// horizon continued from their asymptotics, as the expected variance's);
/// `None` when the tail is not decided or diverges, or `D < 2`.
pub fn distortion_after_update(result: &EvolutionResult, delivery: f64) -> Option<HorizonValue> {
    let u = undelivered_second_moments(result);
    if u.len() < 2 {
        return None;
    }
    // U_d pairs with π(I,d), d = 0..D−1, whose recursion uses p_γ,1..p_γ,D−1.
    let p = &result.p_event[..u.len() - 1];
    let s = result.deliveries(delivery);
    HorizonMonitor::replay_by_delay(&s[..u.len() - 1], p, &u, None).estimate().expected_variance
}

/// `D_after` of a base and a refined run with its error estimate: the
/// horizon error, plus `|base − refined|`, plus the rounding floor.
pub(crate) fn distortion_after_update_with_error(
    base: &EvolutionResult,
    refined: &EvolutionResult,
    delivery: f64,
) -> Option<HorizonValue> {
    let b = distortion_after_update(base, delivery)?;
    let grid =
        distortion_after_update(refined, delivery).map_or(f64::INFINITY, |f| (f.value - b.value).abs());
    Some(HorizonValue {
        value: b.value,
        error: b.error + grid + crate::tolerances::ROUNDING_FLOOR * b.value.abs(),
    })
}
