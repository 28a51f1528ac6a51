//! The network: p-persistent CSMA with `R` attempts per period
//! (the paper's §2.2 and its remark on multiple retransmissions; the user
//! guide, `docs/guide/src/evolve.md`, "`evolve` on a network"). [`bianchi`] is the paper's decoupled model
//! (with the product over *earlier* attempts `u < r`, where the paper's
//! busy probability `p_r` of §4.1 runs it up to `r` itself); [`exact`] is the
//! exact intra-period model (Poisson-binomial contenders, dynamic program
//! over the pending count). Both map the per-period event probabilities
//! `τ_i` of the nodes to each node's delivery probability `s_j`.

mod state;
pub use state::NetworkState;
pub mod bianchi;
pub mod coupled;
pub mod exact;

use crate::error::{invalid, EtdeError};

/// Which network model.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum NetworkModel {
    /// Bianchi's decoupling (the paper's model).
    #[default]
    Bianchi,
    /// Exact within a period, given independent events across nodes.
    Exact,
    /// Exact within a period and correlated across periods: the delivery
    /// of an event by the length of the loop's failure run
    /// ([`coupled`]). Its first approximation, and the `τ → s` map of
    /// [`Csma::state`], is the exact intra-period model.
    Coupled,
}

impl std::str::FromStr for NetworkModel {
    type Err = EtdeError;
    fn from_str(s: &str) -> Result<Self, EtdeError> {
        match s {
            "bianchi" => Ok(Self::Bianchi),
            "exact" => Ok(Self::Exact),
            "coupled" => Ok(Self::Coupled),
            other => {
                Err(invalid("network.model", format!("{other:?}"), "\"bianchi\", \"exact\" or \"coupled\""))
            }
        }
    }
}

/// CSMA settings: persistence per attempt (`R = persistence.len()`).
#[derive(Debug, Clone, PartialEq)]
pub struct Csma {
    /// `pα,r`, `r = 1..=R`, each in `(0, 1]`.
    pub persistence: Vec<f64>,
    /// The model.
    pub model: NetworkModel,
}

impl Csma {
    /// Check the settings; `key` prefixes the error.
    pub fn validate(&self) -> Result<(), EtdeError> {
        if self.persistence.is_empty() {
            return Err(invalid("network.attempts", 0, "an integer ≥ 1"));
        }
        for (r, &p) in self.persistence.iter().enumerate() {
            if !(p.is_finite() && p > 0.0 && p <= 1.0) {
                return Err(invalid(&format!("network.persistence[{r}]"), p, "a probability in (0, 1]"));
            }
        }
        Ok(())
    }

    /// Attempts per period `R`.
    pub fn attempts(&self) -> usize {
        self.persistence.len()
    }

    /// Apply the model to event probabilities `tau` (one per node). Nodes
    /// with the same `τ` (bit for bit) are grouped, so `M` identical loops
    /// cost what one group does ([`Self::state_types`]).
    pub fn state(&self, tau: &[f64]) -> NetworkState {
        let mut types: Vec<(f64, usize)> = Vec::new();
        let mut group = Vec::with_capacity(tau.len());
        for &t in tau {
            match types.iter().position(|(u, _)| u.to_bits() == t.to_bits()) {
                Some(g) => {
                    types[g].1 += 1;
                    group.push(g);
                }
                None => {
                    types.push((t, 1));
                    group.push(types.len() - 1);
                }
            }
        }
        self.state_types(&types).expand(&group, self.attempts())
    }

    /// Apply the model to groups of identical nodes `(τ_k, n_k)`; the state
    /// has one entry per group.
    pub fn state_types(&self, types: &[(f64, usize)]) -> NetworkState {
        match self.model {
            NetworkModel::Bianchi => bianchi::state_types(&self.persistence, types),
            NetworkModel::Exact | NetworkModel::Coupled => exact::state_types(&self.persistence, types),
        }
    }

    /// The per-node model, node by node (`O(M² R)` Bianchi, `O(M² R)` exact):
    /// the slow, obvious form kept as the oracle of [`Self::state`].
    pub fn state_per_node(&self, tau: &[f64]) -> NetworkState {
        match self.model {
            NetworkModel::Bianchi => bianchi::state(&self.persistence, tau),
            NetworkModel::Exact | NetworkModel::Coupled => exact::state(&self.persistence, tau),
        }
    }
}
