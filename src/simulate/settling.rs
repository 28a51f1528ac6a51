//! Whether a simulated second moment has settled (docs/certificate.md,
//! "The referee").
//!
//! A sample mean `± SE` means something only when the moment exists and
//! the run has reached it. Three diagnostics, each cheap:
//!
//! * **tail index** (Hill) of `‖x − x̂^s‖` from the largest values kept per
//!   replication: the second moment is infinite when the index is below 2;
//!   its standard error by a delete-a-group jackknife over replications
//!   (the largest values of one burst are correlated, so `α/√k` would be
//!   too small);
//! * **drift**: the mean over the second half of the counted periods
//!   against the first half (a moment that grows with the run);
//! * **dominance**: the share of the largest unit (replication or batch)
//!   in the pooled sum (one burst carrying the estimate).
//!
//! A moment does not settle when the tail index is below 2 by more than
//! two standard errors, or the second half exceeds the first by more than
//! `DRIFT_MIN` and four standard errors, or one unit carries more than
//! `min(0.5, 10/units)` of the sum (ten times its share: in a settled run
//! the largest of `U` units exceeds `1/U` by a few coefficients of
//! variation of the unit sums, in a run whose second moment is infinite
//! one burst carries a fixed fraction of the sum however long the run).

use super::engine::{segment_start, SEGMENTS};

/// Smallest relative growth between halves that counts as drift.
pub(crate) const DRIFT_MIN: f64 = 0.25;
/// Standard errors the growth between halves must exceed.
pub(crate) const DRIFT_SIGMAS: f64 = 4.0;
/// How many times the average share (`1/units`) one unit must carry to
/// count as dominance (at most [`DOMINANCE_CAP`]).
pub(crate) const DOMINANCE_FACTOR: f64 = 10.0;
/// Share of one unit that always counts as dominance.
pub(crate) const DOMINANCE_CAP: f64 = 0.5;
/// Standard errors by which the tail index must fall below 2.
pub(crate) const TAIL_SIGMAS: f64 = 2.0;
/// Counted periods per replication below which a run is too short to
/// judge: the diagnostics compare halves and bursts of a run that has not
/// left its start.
pub(crate) const MIN_JUDGED_PERIODS: usize = 100;
/// Largest values kept per loop type and replication.
pub(crate) const TOP_K: usize = 1024;
/// Groups of the jackknife over replications.
pub(crate) const JACKKNIFE_GROUPS: usize = 20;

/// A Hill estimate of the tail index of `‖x − x̂^s‖`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TailIndex {
    /// `α̂` (the second moment is finite when `α > 2`).
    pub value: f64,
    /// Its standard error (jackknife over replication groups, or `α̂/√k`
    /// with fewer than 8 replications).
    pub se: f64,
    /// Order statistics used.
    pub k: usize,
}

/// The diagnostics of one moment.
#[derive(Debug, Clone, PartialEq)]
pub struct MomentSettling {
    /// Whether the moment settled.
    pub settled: bool,
    /// Why not, in words (empty when settled).
    pub reason: String,
    /// Pooled running means over the first 1/8, 1/4, 1/2 and all of the
    /// counted periods (doubling run lengths).
    pub running_mean: [f64; 4],
    /// Mean over the second half / mean over the first half.
    pub half_ratio: f64,
    /// Its standard error.
    pub half_ratio_se: f64,
    /// The largest unit's share of the pooled sum.
    pub largest_share: f64,
    /// The run was too short to judge (fewer than `MIN_JUDGED_PERIODS`
    /// counted periods per replication): not settled, and not said to
    /// diverge either.
    pub too_short: bool,
}

impl MomentSettling {
    /// Diagnostics switched off: reported as settled, every figure NaN.
    pub(crate) fn not_judged() -> Self {
        Self {
            settled: true,
            reason: String::new(),
            running_mean: [f64::NAN; 4],
            half_ratio: f64::NAN,
            half_ratio_se: f64::NAN,
            largest_share: f64::NAN,
            too_short: false,
        }
    }
}

/// Hill's estimator on the `k` largest of `x` (squared norms): the tail
/// index of the norm, `2k / Σ_{i<k} ln(x_(i)/x_(k))`.
pub fn hill(sorted_desc: &[f64], k: usize) -> Option<f64> {
    if k == 0 || sorted_desc.len() <= k || sorted_desc[k] <= 0.0 {
        return None;
    }
    let base = sorted_desc[k];
    let sum: f64 = sorted_desc[..k].iter().map(|v| (v / base).ln()).sum();
    (sum > 0.0).then(|| 2.0 * k as f64 / sum)
}

/// The tail index from the per-replication top values (`tops[rep]`) of
/// `samples` counted values (block maxima) in all. The pooled values are sorted once;
/// each jackknife group's estimate walks that order skipping the group.
pub fn tail_index(tops: &[Vec<f64>], samples: u64) -> Option<TailIndex> {
    let k = ((samples / 200) as usize).clamp(25, TOP_K);
    let mut all: Vec<(f64, usize)> =
        tops.iter().enumerate().flat_map(|(r, t)| t.iter().map(move |&v| (v, r))).collect();
    let order = |a: &(f64, usize), b: &(f64, usize)| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1));
    // Only the largest values matter: the top k + 1 of the pool, and of the
    // pool without one jackknife group (at most a group's values more).
    let g = JACKKNIFE_GROUPS.min(tops.len()).max(1);
    let group_values = tops.len().div_ceil(g) * tops.iter().map(Vec::len).max().unwrap_or(0);
    let keep = (k + 1 + group_values).min(all.len());
    if keep < all.len() {
        all.select_nth_unstable_by(keep, order);
        all.truncate(keep);
    }
    all.sort_by(order);
    let values: Vec<f64> = all.iter().take(k + 1).map(|v| v.0).collect();
    let value = hill(&values, k)?;
    let reps = tops.len();
    let se = if reps >= 8 {
        let g = JACKKNIFE_GROUPS.min(reps);
        // The left-out group removes about 1/g of the sample: scale k.
        let kg = (k * (g - 1)).div_ceil(g).max(2);
        let est: Vec<f64> = (0..g)
            .filter_map(|grp| {
                let rest: Vec<f64> =
                    all.iter().filter(|(_, r)| r % g != grp).take(kg + 1).map(|v| v.0).collect();
                hill(&rest, kg)
            })
            .collect();
        let n = est.len() as f64;
        if est.len() < 2 {
            f64::NAN
        } else {
            let mean = est.iter().sum::<f64>() / n;
            ((n - 1.0) / n * est.iter().map(|e| (e - mean).powi(2)).sum::<f64>()).sqrt()
        }
    } else {
        value / (k as f64).sqrt()
    };
    Some(TailIndex { value, se, k })
}

/// The diagnostics of one moment of one loop type: `segments[rep][j]` the
/// sums over segment `j` of replication `rep`, `members` nodes of the type,
/// `counted` periods per replication, `units` the pooled sums per unit
/// (replication or batch), and the tail index of the type.
pub fn moment(
    segments: &[[f64; SEGMENTS]],
    members: usize,
    counted: usize,
    units: &[f64],
    tail: Option<&TailIndex>,
) -> MomentSettling {
    let len = |a: usize, b: usize| (segment_start(counted, b) - segment_start(counted, a)) as f64;
    let reps = segments.len();
    let per =
        |a: usize, b: usize| -> Vec<f64> { segments.iter().map(|s| s[a..b].iter().sum::<f64>()).collect() };
    let pooled_mean = |a: usize, b: usize| -> f64 {
        per(a, b).iter().sum::<f64>() / (len(a, b) * (members * reps) as f64).max(1.0)
    };
    let running_mean = [
        pooled_mean(0, SEGMENTS / 8),
        pooled_mean(0, SEGMENTS / 4),
        pooled_mean(0, SEGMENTS / 2),
        pooled_mean(0, SEGMENTS),
    ];
    let h = SEGMENTS / 2;
    let (m1, m2) = (pooled_mean(0, h), pooled_mean(h, SEGMENTS));
    let half_ratio = m2 / m1;
    // Units of the ratio's standard error: replications when there are
    // enough, else segments pairs (segment j of the first half with
    // segment h + j of the second).
    let (first, second): (Vec<f64>, Vec<f64>) = if reps >= 8 {
        (per(0, h), per(h, SEGMENTS))
    } else {
        segments.iter().flat_map(|s| (0..h).map(move |j| (s[j], s[h + j]))).unzip()
    };
    let half_ratio_se = ratio_se(&first, &second, half_ratio);
    let total: f64 = units.iter().sum();
    let largest_share = crate::reduce::max_nan(units.iter().copied()) / total;
    let mut why = Vec::new();
    if half_ratio - 1.0 > DRIFT_MIN && half_ratio - 1.0 > DRIFT_SIGMAS * half_ratio_se {
        why.push(format!(
            "grows with the run (second half / first half = {half_ratio:.3} ± {half_ratio_se:.3}; running means {})",
            running_mean.iter().map(|v| format!("{v:.4}")).collect::<Vec<_>>().join(", ")
        ));
    }
    let dominance = DOMINANCE_CAP.min(DOMINANCE_FACTOR / units.len().max(1) as f64);
    if units.len() >= 2 && largest_share > dominance {
        why.push(format!(
            "one of {} units carries {:.1} % of the sum ({:.0} times its share)",
            units.len(),
            100.0 * largest_share,
            largest_share * units.len() as f64
        ));
    }
    if let Some(t) = tail {
        if t.value + TAIL_SIGMAS * t.se < 2.0 {
            why.push(format!("tail index ≈ {:.2} ± {:.2}, variance likely infinite", t.value, t.se));
        }
    }
    if !(m1.is_finite() && m2.is_finite()) {
        why.push("non-finite sums".into());
    }
    let too_short = counted < MIN_JUDGED_PERIODS;
    if too_short {
        why = vec![format!(
            "too short to judge ({counted} periods counted per replication; at least {MIN_JUDGED_PERIODS} are needed)"
        )];
    }
    MomentSettling {
        too_short,
        settled: why.is_empty(),
        reason: why.join("; "),
        running_mean,
        half_ratio,
        half_ratio_se,
        largest_share,
    }
}

/// Standard error of `Σ b / Σ a` (equal lengths on both sides) across
/// units, by the delta method.
fn ratio_se(a: &[f64], b: &[f64], ratio: f64) -> f64 {
    let u = a.len() as f64;
    if a.len() < 2 {
        return f64::NAN;
    }
    let mean_a = a.iter().sum::<f64>() / u;
    let ss: f64 = a.iter().zip(b).map(|(x, y)| (y - ratio * x).powi(2)).sum();
    (ss / (u * (u - 1.0))).sqrt() / mean_a
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hill_recovers_a_pareto_index() {
        // Squared norms of a Pareto(α = 1.5) norm: x = u^{-2/α}; deterministic
        // quantiles keep the test exact up to the estimator's bias.
        let n = 200_000;
        let alpha = 1.5;
        let mut x: Vec<f64> = (1..=n).map(|i| (i as f64 / (n + 1) as f64).powf(-2.0 / alpha)).collect();
        x.sort_by(|a, b| b.total_cmp(a));
        let a = hill(&x, 200).unwrap();
        assert!((a - alpha).abs() < 0.05, "{a}");
    }

    #[test]
    fn a_steady_moment_settles_and_a_growing_one_does_not() {
        let flat: Vec<[f64; SEGMENTS]> =
            (0..10).map(|r| std::array::from_fn(|j| 100.0 + ((r * 7 + j * 3) % 5) as f64)).collect();
        let units: Vec<f64> = flat.iter().map(|s| s.iter().sum()).collect();
        let m = moment(&flat, 1, 800, &units, None);
        assert!(m.settled, "{}", m.reason);
        let grow: Vec<[f64; SEGMENTS]> =
            (0..10).map(|r| std::array::from_fn(|j| 100.0 * 1.5f64.powi(j as i32) + r as f64)).collect();
        let units: Vec<f64> = grow.iter().map(|s| s.iter().sum()).collect();
        let m = moment(&grow, 1, 800, &units, None);
        assert!(!m.settled && m.reason.contains("grows with the run"), "{}", m.reason);
        let heavy = TailIndex { value: 1.6, se: 0.1, k: 200 };
        let m = moment(&flat, 1, 800, &units_of(&flat), Some(&heavy));
        assert!(!m.settled && m.reason.contains("tail index"), "{}", m.reason);
    }

    fn units_of(s: &[[f64; SEGMENTS]]) -> Vec<f64> {
        s.iter().map(|v| v.iter().sum()).collect()
    }
}
