//! The one parser of `[network]`, for every command. Commands read
//! different subsets of its keys (`simulate` always simulates CSMA and takes
//! `delivery = s` as a check mode beside it, `region` sweeps the
//! persistence, only the density evolution accepts `busy = p`): that is the
//! [`NetworkRules`] each passes, not a second parser.

use super::job::{NetworkSpec, ScalarOrList};
use super::range::{int_in_why, persistence as persistence_value, probability, Unit};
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
    /// The CSMA network's model (`None` for a fixed delivery).
    pub fn model(&self) -> Option<NetworkModel> {
        match self {
            NetworkChoice::Csma { csma, .. } => Some(csma.model),
            NetworkChoice::Fixed { .. } => None,
        }
    }

    /// The worst-contention delivery `s_worst` of a loop of this network
    /// (the real-network certificate's lower bound on every period's
    /// delivery).
    pub(crate) fn worst_contention(&self) -> WorstContention {
        match self {
            NetworkChoice::Fixed { delivery, .. } => WorstContention::fixed(*delivery),
            NetworkChoice::Csma { csma, nodes } => WorstContention::csma(csma, *nodes),
        }
    }
}

/// Most loops `M` on a network.
pub(crate) const MAX_NODES: i64 = 100_000;

/// Most CSMA attempts `R` per period.
pub(crate) const MAX_ATTEMPTS: i64 = 10_000;

/// What `network.delivery = s` means to a command.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum DeliveryUse {
    /// A fixed delivery probability instead of the CSMA network (no fixed
    /// point); `busy = p` likewise when [`NetworkRules::busy`].
    Replaces,
    /// Beside the CSMA keys: each event delivered with probability `s`
    /// independently (`simulate`'s check mode).
    CheckMode,
    /// Not read.
    Refused,
}

/// The keys of `[network]` a command reads: the option of the one parser.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct NetworkRules {
    /// `busy = p` with `persistence = pα` may stand for the network.
    pub busy: bool,
    /// What `delivery = s` means.
    pub delivery: DeliveryUse,
    /// Whether `persistence` is read (`region` sweeps it instead).
    pub persistence: bool,
    /// What a missing `[network]` must give, in words.
    pub needs: &'static str,
    /// Why a key the command does not read is refused.
    pub refusal: &'static str,
}

impl NetworkRules {
    /// `evolve`, `thresholds`, `majorize`, `design`: CSMA, or a fixed
    /// delivery or busy probability.
    pub(crate) const ANALYTIC: NetworkRules = NetworkRules {
        busy: true,
        delivery: DeliveryUse::Replaces,
        persistence: true,
        needs: "give [network] with nodes, persistence and attempts, or a fixed delivery = s, \
                or busy = p with persistence = pα",
        refusal: "",
    };

    /// `simulate`: the real CSMA network, `delivery = s` as the check mode.
    pub(crate) const SIMULATE: NetworkRules = NetworkRules {
        busy: false,
        delivery: DeliveryUse::CheckMode,
        persistence: true,
        needs: "`simulate` needs [network] with nodes, persistence and attempts",
        refusal: "not used by `simulate`, which simulates the real network; remove it \
                  (network.delivery = s is the check mode)",
    };

    /// `region`: nodes, attempts and the model; the persistence is swept.
    pub(crate) const REGION: NetworkRules = NetworkRules {
        busy: false,
        delivery: DeliveryUse::Refused,
        persistence: false,
        needs: "`region` needs [network] with nodes and attempts",
        refusal: "not used by `region`, which sweeps the persistence (set region.persistence_range)",
    };
}

/// A validated `[network]`.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Network {
    /// The network (with [`NetworkRules::REGION`]: CSMA with no
    /// persistence, which `region` sweeps).
    pub choice: NetworkChoice,
    /// `R`: `network.attempts`, else one per persistence value, else 1.
    pub attempts: usize,
    /// `delivery = s` in the check mode ([`DeliveryUse::CheckMode`]).
    pub check_delivery: Option<f64>,
}

impl Network {
    /// The CSMA network `(csma, nodes)`: what every rule but
    /// [`DeliveryUse::Replaces`] gives.
    pub(crate) fn into_csma(self) -> Result<(Csma, usize), EtdeError> {
        match self.choice {
            NetworkChoice::Csma { csma, nodes } => Ok((csma, nodes)),
            NetworkChoice::Fixed { .. } => {
                Err(EtdeError::Internal("[network]: a fixed network where these rules read CSMA".into()))
            }
        }
    }
}

/// Validate `[network]` for a job of the evolution commands
/// ([`NetworkRules::ANALYTIC`]). `loops_in_job` is the number of loops of
/// the `[[systems]]` tables, counts included (`None` for one `[system]`).
pub(crate) fn network_choice(
    net: Option<&NetworkSpec>,
    loops_in_job: Option<usize>,
) -> Result<NetworkChoice, EtdeError> {
    network(net, &NetworkRules::ANALYTIC, loops_in_job).map(|n| n.choice)
}

/// Validate `[network]` under `rules`; `loops_in_job` as for
/// [`network_choice`].
pub(crate) fn network(
    net: Option<&NetworkSpec>,
    rules: &NetworkRules,
    loops_in_job: Option<usize>,
) -> Result<Network, EtdeError> {
    let net = net.ok_or_else(|| EtdeError::Missing { key: "network".into(), why: rules.needs.into() })?;
    refuse_unread(net, rules)?;
    if net.busy.is_some() && net.delivery.is_some() {
        return Err(invalid(
            "network.busy",
            "given together with network.delivery",
            "one of busy or delivery, not both",
        ));
    }
    if rules.delivery == DeliveryUse::Replaces && (net.busy.is_some() || net.delivery.is_some()) {
        let choice = fixed(net)?;
        return Ok(Network { choice, attempts: 1, check_delivery: None });
    }
    let check_delivery = match net.delivery {
        Some(s) if rules.delivery == DeliveryUse::CheckMode => {
            Some(probability("network.delivery", s, Unit::OpenLow)?)
        }
        _ => None,
    };
    let model = model_of(net)?;
    let attempts = attempts_of(net)?;
    let persistence = match (rules.persistence, &net.persistence) {
        (false, _) => Vec::new(),
        // The check mode delivers without contention: no persistence needed.
        (true, None) if check_delivery.is_some() => vec![1.0],
        (true, given) => persistence_of(given.as_ref(), attempts)?,
    };
    let nodes = nodes_of(net.nodes, loops_in_job)?;
    let attempts = if rules.persistence && net.persistence.is_some() {
        persistence.len()
    } else {
        attempts.unwrap_or(1)
    };
    Ok(Network {
        choice: NetworkChoice::Csma { csma: Csma { persistence, model }, nodes },
        attempts,
        check_delivery,
    })
}

/// The keys `rules` does not read, if given: an error naming the first.
fn refuse_unread(net: &NetworkSpec, rules: &NetworkRules) -> Result<(), EtdeError> {
    for (k, present, read) in [
        ("persistence", net.persistence.is_some(), rules.persistence),
        ("busy", net.busy.is_some(), rules.busy),
        ("delivery", net.delivery.is_some(), rules.delivery != DeliveryUse::Refused),
    ] {
        if present && !read {
            return Err(invalid(&format!("network.{k}"), crate::error::GIVEN, rules.refusal));
        }
    }
    Ok(())
}

/// A fixed delivery `s`, or `s = pα (1 − p)` from `busy = p`: no network
/// fixed point, so no nodes, attempts or model.
fn fixed(net: &NetworkSpec) -> Result<NetworkChoice, EtdeError> {
    let what = if net.delivery.is_some() { "delivery" } else { "busy" };
    for (k, present) in
        [("nodes", net.nodes.is_some()), ("attempts", net.attempts.is_some()), ("model", net.model.is_some())]
    {
        if present {
            return Err(invalid(
                &format!("network.{k}"),
                crate::error::GIVEN,
                &format!("not used when network.{what} is fixed (no network fixed point); remove it"),
            ));
        }
    }
    if let Some(s) = net.delivery {
        if net.persistence.is_some() {
            return Err(invalid(
                "network.persistence",
                crate::error::GIVEN,
                "not used with a fixed network.delivery (s already includes it); remove it",
            ));
        }
        let delivery = probability("network.delivery", s, Unit::OpenLow)?;
        return Ok(NetworkChoice::Fixed { delivery, source: DeliverySource::Delivery });
    }
    let p = probability("network.busy", net.busy.unwrap_or_default(), Unit::OpenHigh)?;
    let pa =
        match &net.persistence {
            None => {
                return Err(EtdeError::Missing {
                    key: "network.persistence".into(),
                    why: "a fixed busy probability needs the persistence pα (s = pα (1 − p))".into(),
                })
            }
            Some(ScalarOrList::Scalar(x)) => persistence_value("network.persistence", *x)?,
            Some(ScalarOrList::List(_)) => return Err(invalid(
                "network.persistence",
                "a list",
                "a single number with a fixed busy probability (per-attempt values need the network model)",
            )),
        };
    Ok(NetworkChoice::Fixed {
        delivery: pa * (1.0 - p),
        source: DeliverySource::Busy { busy: p, persistence: pa },
    })
}

/// `network.model` (default Bianchi's).
fn model_of(net: &NetworkSpec) -> Result<NetworkModel, EtdeError> {
    match &net.model {
        None => Ok(NetworkModel::Bianchi),
        Some(m) => m.parse(),
    }
}

/// `network.attempts` when given.
fn attempts_of(net: &NetworkSpec) -> Result<Option<usize>, EtdeError> {
    net.attempts.map(|r| int_in_why("network.attempts", r, 1, MAX_ATTEMPTS, "R ≥ 1")).transpose()
}

/// The persistence per attempt: a number (repeated over `attempts`) or one
/// value per attempt, each in `(0, 1]`.
fn persistence_of(given: Option<&ScalarOrList>, attempts: Option<usize>) -> Result<Vec<f64>, EtdeError> {
    let key = "network.persistence";
    match (given, attempts) {
        (None, _) => Err(EtdeError::Missing {
            key: key.into(),
            why: "the CSMA persistence pα (a number, or one per attempt) is needed".into(),
        }),
        (Some(ScalarOrList::Scalar(p)), r) => Ok(vec![persistence_value(key, *p)?; r.unwrap_or(1)]),
        (Some(ScalarOrList::List(l)), _) if l.is_empty() => {
            Err(invalid(key, "[]", "at least one value in (0, 1]"))
        }
        (Some(ScalarOrList::List(l)), Some(r)) if l.len() != r => Err(invalid(
            key,
            format!("{} values", l.len()),
            &format!("one value per attempt (network.attempts = {r})"),
        )),
        (Some(ScalarOrList::List(l)), _) => {
            l.iter().enumerate().map(|(r, &p)| persistence_value(&format!("{key}.{}", r + 1), p)).collect()
        }
    }
}

/// `M`: `network.nodes` for one `[system]`; for `[[systems]]` the loops of
/// the tables (`network.nodes`, if given, must say the same).
fn nodes_of(given: Option<i64>, loops_in_job: Option<usize>) -> Result<usize, EtdeError> {
    match (given, loops_in_job) {
        (Some(m), None) => int_in_why("network.nodes", m, 1, MAX_NODES, "M ≥ 1"),
        (None, None) => Err(EtdeError::Missing {
            key: "network.nodes".into(),
            why: "the number of identical loops M sharing the network is needed".into(),
        }),
        (Some(m), Some(k)) if m < 1 || m as usize != k => Err(invalid(
            "network.nodes",
            m,
            &format!("the number of [[systems]] loops ({k}, counts included), or leave it out"),
        )),
        (_, Some(k)) => Ok(k),
    }
}
