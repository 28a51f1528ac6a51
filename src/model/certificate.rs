//! The real-network stability certificate (docs/certificate.md).
//!
//! The paper's model treats each loop's deliveries as independent across
//! periods with the contention at its mean. The certificate does not: it
//! bounds every period's delivery probability from below by the
//! *worst-contention delivery* `s_worst`, the probability that a pending
//! loop is delivered in a period in which every other loop of the network
//! contends from the first attempt. A coupling argument (same coins per
//! node and attempt) shows that adding a contender never helps a pending
//! node, so in the real protocol, whatever the history, a loop with an
//! event is delivered with probability `≥ s_worst`. With thresholds bounded
//! by `Δ_max` a quadratic Lyapunov function then gives
//! `E[e_{k+1}ᵀPe_{k+1} | past] ≤ (1 − s_worst) e_kᵀAᵀPAe_k + c`, so the coupled
//! network is mean-square stable when the *worst-contention ratio*
//! `r = (1 − s_worst) ρ(A)² < 1` (for order n a `P ≻ 0` with
//! `(1 − s_worst) AᵀPA ≺ P` exists exactly then).

use crate::model::network::{bianchi, exact, Csma};

/// Where the worst-contention delivery comes from.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum WorstSource {
    /// CSMA with `nodes` loops: the protocol with every other loop pending
    /// from the first attempt (computed exactly; no decoupling).
    Csma {
        /// `M`.
        nodes: usize,
        /// Bianchi's analogue (every other node's `τ = 1` in the decoupled
        /// model), for comparison; the certificate does not use it.
        bianchi: f64,
    },
    /// A fixed delivery (or busy) probability: deliveries are independent
    /// by the job's assumption, so `s_worst = s`.
    Fixed,
}

/// The worst-contention delivery of a loop.
#[derive(Debug, Clone, PartialEq)]
pub struct WorstContention {
    /// `s_worst`.
    pub delivery: f64,
    /// Where it comes from.
    pub source: WorstSource,
}

impl WorstContention {
    /// For a CSMA network of `nodes` loops with common per-attempt
    /// persistence: the exact protocol with the other `M − 1` loops pending
    /// from attempt 1 (the exact intra-period model with every `τ = 1`).
    pub fn csma(csma: &Csma, nodes: usize) -> Self {
        let types = [(1.0, nodes.max(1))];
        let delivery = exact::state_types(&csma.persistence, &types).delivery[0];
        let bianchi = bianchi::state_types(&csma.persistence, &types).delivery[0];
        Self { delivery, source: WorstSource::Csma { nodes, bianchi } }
    }

    /// For a fixed delivery probability `s` (independent deliveries).
    pub fn fixed(delivery: f64) -> Self {
        Self { delivery, source: WorstSource::Fixed }
    }

    /// In words, for reports.
    pub(crate) fn describe(&self) -> String {
        match &self.source {
            WorstSource::Csma { nodes, .. } => format!(
                "every other loop (M - 1 = {}) contends from the first attempt, exact protocol",
                nodes.saturating_sub(1)
            ),
            WorstSource::Fixed => "fixed delivery probability: deliveries independent by assumption".into(),
        }
    }
}

/// Whether the certificate's premise (thresholds bounded by some `Δ_max`)
/// holds for the policy.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum ThresholdBound {
    /// Bounded: given thresholds, or computed ones with `Δ_D` repeated
    /// beyond `D` (what `etde simulate` runs).
    Bounded,
    /// The policy's thresholds grow without bound (e.g. targets tending
    /// to 0); the reason in words.
    Unbounded(String),
}

/// The certificate's answer.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum CertificateStatus {
    /// `r < 1` with bounded thresholds: mean-square stable in the real
    /// network.
    Certified,
    /// `r ≥ 1`: the certificate does not decide (the floor bound and the
    /// coupled model's verdict do, `crate::model::verdict`).
    NotCertified,
    /// The premise fails (thresholds without bound).
    NotCovered,
}

impl CertificateStatus {
    /// The HDF5 attribute value (`certified`, `not_certified`, `not_covered`).
    pub fn code(&self) -> &'static str {
        match self {
            CertificateStatus::Certified => "certified",
            CertificateStatus::NotCertified => "not_certified",
            CertificateStatus::NotCovered => "not_covered",
        }
    }
}

/// The certificate of one loop type.
#[derive(Debug, Clone, PartialEq)]
pub struct Certificate {
    /// `s_worst` and its source.
    pub worst: WorstContention,
    /// `r = (1 − s_worst) ρ(A)²`.
    pub ratio: f64,
    /// The answer.
    pub status: CertificateStatus,
    /// The premise, as checked.
    pub bound: ThresholdBound,
}

/// `r = (1 − s) ρ²`, the one formula of the certificate (the design
/// constraint and the region layer use it too).
pub fn worst_contention_ratio(worst_delivery: f64, rho: f64) -> f64 {
    (1.0 - worst_delivery) * rho * rho
}

/// Certify a loop with spectral radius `rho`.
pub fn certify(worst: WorstContention, rho: f64, bound: ThresholdBound) -> Certificate {
    let ratio = worst_contention_ratio(worst.delivery, rho);
    let status = match (&bound, ratio < 1.0) {
        (ThresholdBound::Unbounded(_), _) => CertificateStatus::NotCovered,
        (ThresholdBound::Bounded, true) => CertificateStatus::Certified,
        (ThresholdBound::Bounded, false) => CertificateStatus::NotCertified,
    };
    Certificate { worst, ratio, status, bound }
}

/// Largest `R · min(R, M)` for which [`certified_persistence_range`] scans
/// (each evaluation of `s_worst` costs about that many operations).
pub(crate) const RANGE_MAX_WORK: usize = 400_000;

/// The persistences `pα ∈ (0, 1]` (one value for every attempt) at which a
/// network of `nodes` loops with `attempts` attempts certifies a loop of
/// spectral radius `rho`: intervals `(lo, hi)` where
/// `(1 − s_worst(pα)) ρ² < 1`, found by a scan of 400 points and edges
/// refined by bisection to 1e-12. `None` when the network is too large to
/// scan (`RANGE_MAX_WORK`).
pub fn certified_persistence_range(nodes: usize, attempts: usize, rho: f64) -> Option<Vec<(f64, f64)>> {
    if attempts.saturating_mul(attempts.min(nodes.max(1))) > RANGE_MAX_WORK {
        return None;
    }
    let ok = |pa: f64| {
        let csma =
            Csma { persistence: vec![pa; attempts], model: crate::model::network::NetworkModel::Exact };
        worst_contention_ratio(WorstContention::csma(&csma, nodes).delivery, rho) < 1.0
    };
    let edge = |a: f64, b: f64, fa: bool| {
        // ok(a) == fa, ok(b) != fa: the crossing.
        let stop = etde_kernels::root::Bisection {
            width: crate::tolerances::CERTIFICATE_EDGE_WIDTH,
            max_iters: usize::MAX,
        };
        etde_kernels::root::bisect(a, b, |m| ok(m) == fa, stop).x
    };
    let n = 400;
    let grid: Vec<f64> = (0..=n)
        .map(|j| if j == 0 { crate::tolerances::CERTIFICATE_MIN_PERSISTENCE } else { j as f64 / n as f64 })
        .collect();
    let flags: Vec<bool> = grid.iter().map(|&p| ok(p)).collect();
    let mut out = Vec::new();
    let mut start = if flags[0] { Some(grid[0]) } else { None };
    for j in 1..grid.len() {
        match (flags[j - 1], flags[j]) {
            (false, true) => start = Some(edge(grid[j - 1], grid[j], false)),
            (true, false) => {
                out.push((start.unwrap_or(grid[0]), edge(grid[j - 1], grid[j], true)));
                start = None;
            }
            _ => {}
        }
    }
    if let Some(lo) = start {
        out.push((lo, 1.0));
    }
    Some(out)
}

/// Intervals in words: `[0.01, 0.46]` or `none`.
pub fn describe_ranges(r: &[(f64, f64)]) -> String {
    if r.is_empty() {
        return "none".into();
    }
    r.iter().map(|(a, b)| format!("[{a:.6}, {b:.6}]")).collect::<Vec<_>>().join(" and ")
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::network::NetworkModel;

    #[test]
    fn the_ratio_crosses_one_where_the_closed_form_says() {
        // One loop alone: s_worst = 1 − Π_r (1 − pα,r); for R = 1, pα.
        let csma = Csma { persistence: vec![0.3], model: NetworkModel::Exact };
        let w = WorstContention::csma(&csma, 1);
        assert!((w.delivery - 0.3).abs() < 1e-15);
        // Two loops, one attempt: the tagged wins when it sends and the other does not.
        let w2 = WorstContention::csma(&csma, 2);
        assert!((w2.delivery - 0.3 * 0.7).abs() < 1e-15);
        let rho_edge = (1.0 / (1.0 - w2.delivery)).sqrt();
        let c = certify(w2.clone(), rho_edge * (1.0 - 1e-9), ThresholdBound::Bounded);
        assert_eq!(c.status, CertificateStatus::Certified);
        let c = certify(w2, rho_edge * (1.0 + 1e-9), ThresholdBound::Bounded);
        assert_eq!(c.status, CertificateStatus::NotCertified);
        let c = certify(WorstContention::fixed(0.9), 1.0, ThresholdBound::Unbounded("x".into()));
        assert_eq!(c.status, CertificateStatus::NotCovered);
    }

    #[test]
    fn the_certified_range_has_the_ratio_at_one_on_its_edges() {
        let (m, r, rho) = (5, 10, 1.5);
        let ranges = certified_persistence_range(m, r, rho).unwrap();
        assert_eq!(ranges.len(), 1, "{ranges:?}");
        let at = |pa: f64| {
            let csma = Csma { persistence: vec![pa; r], model: NetworkModel::Exact };
            worst_contention_ratio(WorstContention::csma(&csma, m).delivery, rho)
        };
        let (lo, hi) = ranges[0];
        for e in [lo, hi] {
            assert!((at(e) - 1.0).abs() < 1e-9, "edge {e}: r = {}", at(e));
        }
        assert!(at(0.5 * (lo + hi)) < 1.0 && at(lo * 0.9) > 1.0 && at(hi * 1.05) > 1.0);
    }
}
