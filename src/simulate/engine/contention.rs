//! One CSMA period's outcome for the nodes with an event: who is
//! delivered. The persistence is common to all nodes, so given `k`
//! pending nodes the delivered set is exchangeable: its size `S` follows
//! from a dynamic program over the attempts and, given `S`, it is a
//! uniformly random `S`-subset of the pending nodes.
//!
//! * Up to [`JOINT_MAX`] pending nodes the delivered set is drawn whole: an
//!   alias table over the `2^k` subsets of the pending list (subset `c`,
//!   bit `j` for the `j`-th pending node, has probability
//!   `P(S = |c|) / C(k, |c|)`) turns one 64-bit word into the set.
//! * Above, one uniform draws `S` from its distribution and `S` more pick
//!   the subset.
//! * Above [`SUBSET_TABLE_MAX_NODES`] nodes (where the `O(M²)` tables of
//!   `S` would be large) each attempt is drawn on its own: one uniform
//!   decides nobody / which single sender / collision.
//!
//! All three are exactly the protocol's distribution (to the 2^-52
//! resolution of the words that draw them).

use super::branchless::opaque;
use crate::model::network::coupled::contention::{attempt_success, delivered_count};
use etde_kernels::rng::BatchStream;

/// Largest pending count whose delivered set is drawn whole.
pub(crate) const JOINT_MAX: usize = 12;
// The alias indices are u16 and the word's top JOINT_MAX bits pick a column.
const _: () = assert!(JOINT_MAX <= 15);

/// Largest network that uses the tables of `S`.
pub(crate) const SUBSET_TABLE_MAX_NODES: usize = 1024;

/// Scale of the acceptance thresholds (53-bit fractions).
const ONE: f64 = (1u64 << 53) as f64;

/// The alias table of the delivered subsets of `k` pending nodes.
#[derive(Debug, Clone, Default)]
struct Joint {
    /// Keep subset `c` when the word's fraction is below `accept[c]`.
    accept: Vec<u64>,
    /// Else take this subset.
    alias: Vec<u16>,
}

/// The outcome tables of one network (persistence per attempt, `M` nodes).
#[derive(Debug, Clone, Default)]
pub struct AttemptTables {
    /// `joint[k]`, `k = 0..=min(M, JOINT_MAX)`.
    joint: Vec<Joint>,
    /// `cdf[k][j] = P(S ≤ j | k pending)` (empty when per-attempt).
    cdf: Vec<Vec<f64>>,
    /// Per attempt `r` and `k`: `[P(no sender), P(≤ 1 sender), k / P(one sender)]`.
    attempts: Vec<Vec<[f64; 3]>>,
}

/// Vose's alias table of the subsets of `k` pending nodes.
fn joint_table(persistence: &[f64], k: usize) -> Joint {
    let counts = delivered_count(k, persistence);
    let n = 1usize << k;
    // Binomial coefficients C(k, j).
    let mut choose = vec![1.0f64; k + 1];
    for j in 1..=k {
        choose[j] = choose[j - 1] * (k + 1 - j) as f64 / j as f64;
    }
    let total: f64 = counts.iter().sum();
    let mut q: Vec<f64> = (0..n)
        .map(|c| counts[c.count_ones() as usize] / total / choose[c.count_ones() as usize] * n as f64)
        .collect();
    let (mut small, mut large): (Vec<usize>, Vec<usize>) = (0..n).partition(|&c| q[c] < 1.0);
    let mut alias: Vec<u16> = (0..n as u16).collect();
    while let (Some(&s), Some(&l)) = (small.last(), large.last()) {
        small.pop();
        alias[s] = l as u16;
        q[l] -= 1.0 - q[s];
        if q[l] < 1.0 {
            large.pop();
            small.push(l);
        }
    }
    // What is left is 1 up to rounding: always kept.
    for c in small.into_iter().chain(large) {
        q[c] = 1.0;
    }
    let accept = q.iter().map(|&v| (v.clamp(0.0, 1.0) * ONE) as u64).collect();
    Joint { accept, alias }
}

impl AttemptTables {
    /// Tables for up to `nodes` pending nodes.
    pub fn new(persistence: &[f64], nodes: usize) -> Self {
        let joint = (0..=nodes.min(JOINT_MAX)).map(|k| joint_table(persistence, k)).collect();
        if nodes > SUBSET_TABLE_MAX_NODES {
            let attempts = persistence
                .iter()
                .map(|&pa| {
                    (0..=nodes)
                        .map(|k| {
                            let p0 = (1.0 - pa).powi(k as i32);
                            let p1 = attempt_success(k, pa);
                            [p0, p0 + p1, if p1 > 0.0 { k as f64 / p1 } else { 0.0 }]
                        })
                        .collect()
                })
                .collect();
            return Self { joint, cdf: Vec::new(), attempts };
        }
        let cdf = (0..=nodes)
            .map(|k| {
                let mut acc = 0.0;
                let mut out: Vec<f64> = delivered_count(k, persistence)
                    .into_iter()
                    .map(|p| {
                        acc += p;
                        acc
                    })
                    .collect();
                if let Some(last) = out.last_mut() {
                    *last = f64::INFINITY; // guard against rounding
                }
                out
            })
            .collect();
        Self { joint, cdf, attempts: Vec::new() }
    }
}

/// Resolve one period: `pending[..len]` are the nodes with an event (in
/// increasing order; `events`, where given, is their set as a bit mask,
/// for networks of at most 64 nodes); the delivered ones are set in
/// `delivered` (which the caller cleared). `fixed`: the check mode, each
/// event delivered with this probability independently (no contention).
#[inline]
pub(super) fn resolve(
    pending: &mut [usize],
    len: usize,
    events: Option<u64>,
    delivered: &mut [bool],
    tables: &AttemptTables,
    fixed: Option<f64>,
    rng: &mut BatchStream,
) {
    if len == 0 {
        return;
    }
    if let Some(s) = fixed {
        for &i in &pending[..len] {
            if rng.uniform() < s {
                delivered[i] = true;
            }
        }
        return;
    }
    if let Some(t) = tables.joint.get(len) {
        let w = rng.next_u64();
        let c = (w >> (64 - len)) as usize;
        let frac = (w << len) >> 11;
        // Keep `c` or take its alias, without a branch (a coin flip).
        let keep = opaque(u64::from(frac < t.accept[c])).wrapping_neg() as usize;
        let mut set = (c & keep) | (usize::from(t.alias[c]) & !keep);
        if let Some(events) = events {
            // Bit j of the set is the j-th pending node: deposited on the
            // event mask, the set is a mask of nodes, written to every
            // node's flag in one pass of fixed length.
            let got = deposit(set as u64, events);
            for (i, d) in delivered.iter_mut().enumerate() {
                *d = (got >> i) & 1 != 0;
            }
            return;
        }
        while set != 0 {
            delivered[pending[set.trailing_zeros() as usize]] = true;
            set &= set - 1;
        }
        return;
    }
    if tables.cdf.is_empty() {
        resolve_attempts(pending, len, delivered, tables, rng);
        return;
    }
    let cdf = &tables.cdf[len];
    let u = rng.uniform();
    let mut count = 0;
    while u >= cdf[count] {
        count += 1;
    }
    for t in 0..count {
        let pick = t + ((rng.uniform() * (len - t) as f64) as usize).min(len - t - 1);
        pending.swap(t, pick);
        delivered[pending[t]] = true;
    }
}

/// The low bits of `set` deposited, lowest first, at the set bits of
/// `mask` (BMI2's `pdep`, where the CPU has it).
#[inline]
fn deposit(set: u64, mask: u64) -> u64 {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("bmi2") {
        // SAFETY: the CPU has BMI2 (checked just above).
        return unsafe { pdep(set, mask) };
    }
    deposit_portable(set, mask)
}

/// `pdep`.
///
/// # Safety
/// The CPU must have BMI2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "bmi2")]
unsafe fn pdep(set: u64, mask: u64) -> u64 {
    std::arch::x86_64::_pdep_u64(set, mask)
}

/// [`deposit`] bit by bit.
fn deposit_portable(mut set: u64, mut mask: u64) -> u64 {
    let mut out = 0;
    while mask != 0 {
        let low = mask & mask.wrapping_neg();
        if set & 1 != 0 {
            out |= low;
        }
        set >>= 1;
        mask &= mask - 1;
    }
    out
}

/// Each attempt on its own (networks above `SUBSET_TABLE_MAX_NODES`).
fn resolve_attempts(
    pending: &mut [usize],
    mut len: usize,
    delivered: &mut [bool],
    tables: &AttemptTables,
    rng: &mut BatchStream,
) {
    for row in &tables.attempts {
        if len == 0 {
            break;
        }
        let [p0, p01, scale] = row[len];
        let u = rng.uniform();
        if u >= p0 && u < p01 {
            let which = (((u - p0) * scale) as usize).min(len - 1);
            delivered[pending[which]] = true;
            pending[which] = pending[len - 1];
            len -= 1;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::network::exact;

    #[test]
    fn deposit_is_pdep() {
        // Against the definition: bit j of `set` lands on the j-th set bit of `mask`.
        let mut x = 0x9e37_79b9_7f4a_7c15u64;
        for _ in 0..20_000 {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            let (set, mask) = (x & 0xfff, x.rotate_left(29) & x.rotate_left(7));
            let bits: Vec<u32> = (0..64).filter(|b| (mask >> b) & 1 == 1).collect();
            let want = bits
                .iter()
                .enumerate()
                .filter(|(j, _)| (set >> j) & 1 == 1)
                .fold(0u64, |o, (_, &b)| o | 1 << b);
            assert_eq!(deposit(set, mask), want, "set {set:#x} mask {mask:#x}");
            assert_eq!(deposit_portable(set, mask), want);
        }
    }

    #[test]
    fn delivered_count_matches_the_exact_intra_period_model() {
        // With k pending nodes (all others certain to have an event), the
        // tagged node's delivery probability is E[S]/k; the exact model's DP
        // with τ = 1 for every node gives the same number.
        let pa = [0.4, 0.55, 0.3, 0.4];
        for k in 1..=8 {
            let dist = delivered_count(k, &pa);
            assert!((dist.iter().sum::<f64>() - 1.0).abs() < 1e-14);
            let es: f64 = dist.iter().enumerate().map(|(j, p)| j as f64 * p).sum();
            let s = exact::state(&pa, &vec![1.0; k]).delivery[0];
            assert!((es / k as f64 - s).abs() < 1e-14, "k = {k}: {} vs {s}", es / k as f64);
        }
    }

    #[test]
    fn joint_tables_give_each_subset_its_probability() {
        // The probability the alias table gives subset c (its own column's
        // acceptance plus the rejections of the columns aliased to it),
        // against P(S = |c|) / C(k, |c|) from the dynamic program.
        let pa = [0.4; 10];
        for k in 0..=JOINT_MAX {
            let t = joint_table(&pa, k);
            let n = 1usize << k;
            let mut got = vec![0.0; n];
            for c in 0..n {
                let keep = t.accept[c] as f64 / ONE;
                got[c] += keep / n as f64;
                got[usize::from(t.alias[c])] += (1.0 - keep) / n as f64;
            }
            let counts = delivered_count(k, &pa);
            let mut by_size = vec![0.0; k + 1];
            let mut range = vec![(f64::INFINITY, f64::NEG_INFINITY); k + 1];
            for (c, &p) in got.iter().enumerate() {
                let size = c.count_ones() as usize;
                by_size[size] += p;
                range[size] = (range[size].0.min(p), range[size].1.max(p));
            }
            for (size, (lo, hi)) in range.into_iter().enumerate() {
                assert!(hi - lo < 1e-14, "k = {k}: subsets of size {size} differ ({lo} to {hi})");
            }
            for (j, (&a, &b)) in by_size.iter().zip(&counts).enumerate() {
                assert!((a - b).abs() < 1e-13, "k = {k}, S = {j}: {a} vs {b}");
            }
        }
    }
}
