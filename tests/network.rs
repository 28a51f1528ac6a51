//! Network models against the paper's numbers, the public reference table
//! and a brute-force enumeration of the real protocol within one period.
#![allow(clippy::needless_range_loop)]

mod common;

use etde::model::network::{exact, Csma, NetworkModel};

#[test]
fn bianchi_reproduces_the_papers_constant_policy_numbers() {
    // Constant policy: π(I,d) = pγ s (1 − pγ s)^d, so τ = Σ pγ π(I,d−1) = pγ
    // and reliability π(I,0) = pγ s. The paper prints 0.7056 / 0.2944.
    let r = common::reference();
    let t = &r["constant_policy_network"];
    let net = Csma { persistence: vec![0.4; 10], model: NetworkModel::Bianchi };
    let st = net.state(&[0.8; 5]);
    let want = t["delivery"].as_float().unwrap();
    for s in &st.delivery {
        assert!((s - want).abs() < 1e-14, "{s} vs {want}");
    }
    let rel = 0.8 * st.delivery[0];
    assert!((rel - t["reliability"].as_float().unwrap()).abs() < 1e-14);
    assert_eq!(format!("{rel:.4}"), "0.7056");
    assert_eq!(format!("{:.4}", 1.0 - rel), "0.2944");
}

#[test]
fn exact_model_matches_the_public_reference() {
    let r = common::reference();
    let want = r["decoupling_check"]["exact_intra_period_reliability"].as_float().unwrap();
    let net = Csma { persistence: vec![0.4; 10], model: NetworkModel::Exact };
    let st = net.state(&[0.8; 5]);
    assert!((0.8 * st.delivery[0] - want).abs() < 1e-13, "{}", 0.8 * st.delivery[0]);
}

/// Brute force: enumerate every event pattern of the other nodes and every
/// transmit/hold choice of every pending node in every attempt.
fn brute_force_delivery(tau: &[f64], pa: &[f64], tagged: usize) -> f64 {
    fn attempt(pending: u32, r: usize, pa: &[f64], tagged: usize, m: usize) -> f64 {
        if r == pa.len() || pending & (1 << tagged) == 0 {
            return 0.0;
        }
        let nodes: Vec<usize> = (0..m).filter(|i| pending & (1 << i) != 0).collect();
        let mut total = 0.0;
        for choice in 0u32..(1 << nodes.len()) {
            let mut prob = 1.0;
            let mut senders = Vec::new();
            for (b, &i) in nodes.iter().enumerate() {
                if choice & (1 << b) != 0 {
                    prob *= pa[r];
                    senders.push(i);
                } else {
                    prob *= 1.0 - pa[r];
                }
            }
            if senders.len() == 1 {
                if senders[0] == tagged {
                    total += prob;
                } else {
                    total += prob * attempt(pending & !(1 << senders[0]), r + 1, pa, tagged, m);
                }
            } else {
                total += prob * attempt(pending, r + 1, pa, tagged, m);
            }
        }
        total
    }
    let m = tau.len();
    let mut s = 0.0;
    for pattern in 0u32..(1 << m) {
        if pattern & (1 << tagged) == 0 {
            continue;
        }
        let mut prob = 1.0;
        for i in 0..m {
            if i != tagged {
                prob *= if pattern & (1 << i) != 0 { tau[i] } else { 1.0 - tau[i] };
            }
        }
        s += prob * attempt(pattern, 0, pa, tagged, m);
    }
    s
}

#[test]
fn exact_model_matches_brute_force_enumeration() {
    for (tau, pa) in [
        (vec![0.8, 0.8, 0.8], vec![0.4, 0.4, 0.4]),
        (vec![0.3, 0.9, 0.6, 0.5], vec![0.5, 0.7, 0.2]),
        (vec![1.0, 1.0], vec![0.5, 0.5, 0.5, 0.5]),
        (vec![0.2, 0.7, 0.4, 0.9, 0.1], vec![0.3, 0.6]),
    ] {
        let st = exact::state(&pa, &tau);
        for j in 0..tau.len() {
            let bf = brute_force_delivery(&tau, &pa, j);
            assert!(
                (st.delivery[j] - bf).abs() < 1e-14,
                "τ={tau:?} pα={pa:?} j={j}: {} vs {bf}",
                st.delivery[j]
            );
        }
    }
}

#[test]
fn heterogeneous_bianchi_matches_an_independent_direct_iteration() {
    // Independent formulation: simulate the decoupled model attempt by
    // attempt with per-node "still pending" probabilities, computing each
    // q_{j,r} as a product over explicit other-node lists.
    let tau = [0.2, 0.55, 0.9, 0.35];
    let pa = [0.3, 0.5, 0.8];
    let st = Csma { persistence: pa.to_vec(), model: NetworkModel::Bianchi }.state(&tau);
    let m = tau.len();
    let mut pend = tau.to_vec(); // P(event and not yet delivered) before attempt r
    let mut delivered = vec![0.0; m];
    for r in 0..pa.len() {
        let tx: Vec<f64> = pend.iter().map(|p| p * pa[r]).collect();
        let mut new_pend = pend.clone();
        for j in 0..m {
            let others: Vec<f64> = (0..m).filter(|&i| i != j).map(|i| 1.0 - tx[i]).collect();
            let q: f64 = others.iter().product();
            let win = tx[j] * q;
            delivered[j] += win;
            new_pend[j] -= win;
        }
        pend = new_pend;
    }
    for j in 0..m {
        let s = delivered[j] / tau[j];
        assert!((st.delivery[j] - s).abs() < 1e-14, "j={j}: {} vs {s}", st.delivery[j]);
    }
}

#[test]
fn poisson_binomial_sums_to_one_and_matches_binomial() {
    let d = exact::poisson_binomial(&[0.3; 6]);
    let mut c = 1.0;
    for k in 0..=6 {
        let b = c * 0.3f64.powi(k as i32) * 0.7f64.powi(6 - k as i32);
        assert!((d[k] - b).abs() < 1e-15);
        c = c * (6 - k) as f64 / (k + 1) as f64;
    }
}

#[test]
fn grouped_models_match_the_per_node_oracle() {
    // Nodes in three groups (and one singleton), both models: the grouped
    // state (what `state` uses) against the node-by-node computation.
    let tau: Vec<f64> = [0.3; 4].iter().chain(&[0.75; 3]).chain(&[0.05; 5]).chain(&[0.9]).copied().collect();
    for model in [NetworkModel::Bianchi, NetworkModel::Exact] {
        for pa in [vec![0.4; 6], vec![1.0, 0.5, 0.25], vec![0.9]] {
            let net = Csma { persistence: pa.clone(), model };
            let fast = net.state(&tau);
            let slow = net.state_per_node(&tau);
            for (a, b) in fast.delivery.iter().zip(&slow.delivery) {
                assert!((a - b).abs() < 1e-13, "{model:?} {pa:?}: {a} vs {b}");
            }
            for (a, b) in fast.busy_per_attempt.iter().zip(&slow.busy_per_attempt) {
                assert!((a - b).abs() < 1e-13, "{model:?} {pa:?}: busy {a} vs {b}");
            }
        }
    }
}

#[test]
fn trimmed_binomial_matches_the_poisson_binomial_dp() {
    for &(n, p) in &[(1usize, 0.3), (7, 0.5), (40, 0.05), (300, 0.8), (1000, 0.999)] {
        let (off, pmf) = exact::binomial(n, p);
        let full = exact::poisson_binomial(&vec![p; n]);
        for (k, &f) in full.iter().enumerate() {
            let v = if k >= off && k - off < pmf.len() { pmf[k - off] } else { 0.0 };
            assert!((v - f).abs() < 1e-14, "n={n} p={p} k={k}: {v} vs {f}");
        }
    }
}

#[test]
fn a_hundred_thousand_identical_loops_are_one_group() {
    // M = 1e5 identical loops: the grouped models run on one group. Closed
    // form for R = 1 (Bianchi = exact there): s = pα (1 − pα τ)^(M−1).
    let (m, tau, pa) = (100_000usize, 2e-5, 0.5);
    for model in [NetworkModel::Bianchi, NetworkModel::Exact] {
        let net = Csma { persistence: vec![pa], model };
        let st = net.state_types(&[(tau, m)]);
        let closed = pa * ((m - 1) as f64 * (-pa * tau).ln_1p()).exp();
        assert!(
            (st.delivery[0] - closed).abs() < 1e-13 * closed,
            "{model:?}: {} vs {closed}",
            st.delivery[0]
        );
    }
}
