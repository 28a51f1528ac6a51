//! Validation of `[network]`, shared by the commands.

use super::job::{NetworkSpec, ScalarOrList};
use crate::error::{invalid, EtdeError};
use crate::model::certificate::WorstContention;
use crate::model::network::{Csma, NetworkModel};

/// How the delivery probability was given.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum DeliverySource {
    /// `network.delivery = s`.
    Delivery,
    /// `network.busy = p` and `network.persistence = pα`: `s = pα (1 − p)`.
    Busy {
        /// `p`.
        busy: f64,
        /// `pα`.
        persistence: f64,
    },
}

/// The network of a job.
#[derive(Debug, Clone, PartialEq)]
pub enum NetworkChoice {
    /// A fixed delivery probability (no fixed point).
    Fixed {
        /// `s`.
        delivery: f64,
        /// Where it came from.
        source: DeliverySource,
    },
    /// CSMA with `nodes` loops: solve the network fixed point.
    Csma {
        /// Persistence per attempt and model.
        csma: Csma,
        /// `M`.
        nodes: usize,
    },
}

impl NetworkChoice {
    /// The worst-contention delivery `s_worst` of a loop of this network
    /// (the real-network certificate's lower bound on every period's
    /// delivery).
    pub fn worst_contention(&self) -> WorstContention {
        match self {
            NetworkChoice::Fixed { delivery, .. } => WorstContention::fixed(*delivery),
            NetworkChoice::Csma { csma, nodes } => WorstContention::csma(csma, *nodes),
        }
    }
}

pub(crate) fn unit_interval(key: &str, v: f64, open_low: bool, open_high: bool) -> Result<f64, EtdeError> {
    let ok_low = if open_low { v > 0.0 } else { v >= 0.0 };
    let ok_high = if open_high { v < 1.0 } else { v <= 1.0 };
    if v.is_finite() && ok_low && ok_high {
        Ok(v)
    } else {
        let range = format!(
            "a probability in {}0, 1{}",
            if open_low { "(" } else { "[" },
            if open_high { ")" } else { "]" }
        );
        Err(invalid(key, v, &range))
    }
}

/// Validate `[network]`. `loops_in_job` is the number of `[[systems]]`
/// tables (`None` for one `[system]`).
pub(crate) fn network_choice(
    net: Option<&NetworkSpec>,
    loops_in_job: Option<usize>,
) -> Result<NetworkChoice, EtdeError> {
    let net = net.ok_or_else(|| EtdeError::Missing {
        key: "network".into(),
        why: "give [network] with nodes, persistence and attempts, or a fixed delivery = s, \
              or busy = p with persistence = pα"
            .into(),
    })?;
    let fixed_only = |what: &str| -> Result<(), EtdeError> {
        for (k, present) in [
            ("nodes", net.nodes.is_some()),
            ("attempts", net.attempts.is_some()),
            ("model", net.model.is_some()),
        ] {
            if present {
                return Err(invalid(
                    &format!("network.{k}"),
                    "given",
                    &format!("not used when network.{what} is fixed (no network fixed point); remove it"),
                ));
            }
        }
        Ok(())
    };
    match (net.busy, net.delivery) {
        (Some(_), Some(_)) => Err(invalid(
            "network.busy",
            "given together with network.delivery",
            "one of busy or delivery, not both",
        )),
        (None, Some(s)) => {
            fixed_only("delivery")?;
            if net.persistence.is_some() {
                return Err(invalid(
                    "network.persistence",
                    "given",
                    "not used with a fixed network.delivery (s already includes it); remove it",
                ));
            }
            let delivery = unit_interval("network.delivery", s, true, false)?;
            Ok(NetworkChoice::Fixed { delivery, source: DeliverySource::Delivery })
        }
        (Some(p), None) => {
            fixed_only("busy")?;
            let p = unit_interval("network.busy", p, false, true)?;
            let pa = match &net.persistence {
                None => {
                    return Err(EtdeError::Missing {
                        key: "network.persistence".into(),
                        why: "a fixed busy probability needs the persistence pα (s = pα (1 − p))".into(),
                    })
                }
                Some(ScalarOrList::Scalar(x)) => unit_interval("network.persistence", *x, true, false)?,
                Some(ScalarOrList::List(_)) => {
                    return Err(invalid(
                        "network.persistence",
                        "a list",
                        "a single number with a fixed busy probability (per-attempt values need the network model)",
                    ))
                }
            };
            Ok(NetworkChoice::Fixed {
                delivery: pa * (1.0 - p),
                source: DeliverySource::Busy { busy: p, persistence: pa },
            })
        }
        (None, None) => {
            let model = match &net.model {
                None => NetworkModel::Bianchi,
                Some(m) => m.parse()?,
            };
            let attempts = match net.attempts {
                None => None,
                Some(r) if (1..=10_000).contains(&r) => Some(r as usize),
                Some(r) => return Err(invalid("network.attempts", r, "an integer in 1..=10000 (R ≥ 1)")),
            };
            let persistence = match (&net.persistence, attempts) {
                (None, _) => {
                    return Err(EtdeError::Missing {
                        key: "network.persistence".into(),
                        why: "the CSMA persistence pα (a number, or one per attempt) is needed".into(),
                    })
                }
                (Some(ScalarOrList::Scalar(p)), r) => vec![*p; r.unwrap_or(1)],
                (Some(ScalarOrList::List(l)), None) => l.clone(),
                (Some(ScalarOrList::List(l)), Some(r)) => {
                    if l.len() != r {
                        return Err(invalid(
                            "network.persistence",
                            format!("{} values", l.len()),
                            &format!("one value per attempt (network.attempts = {r})"),
                        ));
                    }
                    l.clone()
                }
            };
            if persistence.is_empty() {
                return Err(invalid("network.persistence", "[]", "at least one value in (0, 1]"));
            }
            for (r, &p) in persistence.iter().enumerate() {
                let key = if persistence.len() == 1 {
                    "network.persistence".to_string()
                } else {
                    format!("network.persistence[{r}]")
                };
                unit_interval(&key, p, true, false)?;
            }
            let nodes = match (net.nodes, loops_in_job) {
                (Some(m), None) if (1..=100_000).contains(&m) => m as usize,
                (Some(m), None) => {
                    return Err(invalid("network.nodes", m, "an integer in 1..=100000 (M ≥ 1)"))
                }
                (None, None) => {
                    return Err(EtdeError::Missing {
                        key: "network.nodes".into(),
                        why: "the number of identical loops M sharing the network is needed".into(),
                    })
                }
                (Some(m), Some(k)) if m as usize != k || m < 1 => {
                    return Err(invalid(
                        "network.nodes",
                        m,
                        &format!("the number of [[systems]] tables ({k}), or leave it out"),
                    ))
                }
                (_, Some(k)) => k,
            };
            Ok(NetworkChoice::Csma { csma: Csma { persistence, model }, nodes })
        }
    }
}
