//! [`NetworkState`]: what a network model says about each node for given
//! `τ` (the Bianchi and exact models both return it).

/// What a network model says about each node for given `τ`.
#[derive(Debug, Clone, PartialEq)]
pub struct NetworkState {
    /// Delivery probability `s_j` of an event of node `j` within its period.
    pub delivery: Vec<f64>,
    /// Per-attempt busy probability `p_{j,r}` (Bianchi: `1 − q_{j,r}`; exact:
    /// the probability that node `j`'s attempt `r`, given it is made, fails),
    /// row-major `M × R`.
    pub busy_per_attempt: Vec<f64>,
    /// The paper's aggregate busy probability `p_j = 1 − s_j/pα` (for a
    /// constant `pα`; with per-attempt values `pα,1` is used).
    pub busy: Vec<f64>,
}

impl NetworkState {
    /// Entry `group[i]` of a per-group state for each node `i`.
    pub fn expand(&self, group: &[usize], attempts: usize) -> NetworkState {
        NetworkState {
            delivery: group.iter().map(|&g| self.delivery[g]).collect(),
            busy_per_attempt: group
                .iter()
                .flat_map(|&g| self.busy_per_attempt[g * attempts..(g + 1) * attempts].iter().copied())
                .collect(),
            busy: group.iter().map(|&g| self.busy[g]).collect(),
        }
    }
}
