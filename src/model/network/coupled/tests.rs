//! The closure against the slow, obvious oracle: the exact joint chain of
//! all `M` loops' view states (`n^M` states, every pending set and every
//! delivered subset enumerated).

use super::contention::delivered_count;
use super::*;

/// A view of a loop with delivery 1/2 per event, fresh event probabilities
/// rising with the delay and run events approaching 1.
fn synthetic_view(fresh_cap: usize, run_cap: usize) -> LoopView {
    let d_max = 8;
    let p = |d: usize, k: usize| {
        if k == 0 {
            0.3 + 0.05 * d as f64
        } else {
            0.6 + 0.3 * (1.0 - 0.5f64.powi(k as i32))
        }
    };
    let mut mass = vec![vec![1.0]];
    let mut p_next = Vec::new();
    for d in 0..d_max {
        let row: Vec<f64> = (0..mass[d].len()).map(|k| p(d, k)).collect();
        let mut next = vec![0.0; mass[d].len() + 1];
        for (k, (&m, &pk)) in mass[d].iter().zip(&row).enumerate() {
            next[0] += m * (1.0 - pk);
            next[k + 1] += m * pk * 0.5;
        }
        p_next.push(row);
        mass.push(next);
    }
    LoopView::from_classes(&mass, &p_next, fresh_cap, run_cap).unwrap()
}

fn binom(n: usize, k: usize) -> f64 {
    (0..k).fold(1.0, |acc, i| acc * (n - i) as f64 / (i + 1) as f64)
}

/// `s_k` of loop 0 in the exact joint chain of `m` identical loops.
fn oracle(view: &LoopView, m: usize, persistence: &[f64]) -> Vec<f64> {
    let n = view.len();
    let joint = n.pow(m as u32);
    let decode = |mut j: usize| -> Vec<usize> {
        (0..m)
            .map(|_| {
                let x = j % n;
                j /= n;
                x
            })
            .collect()
    };
    let encode = |xs: &[usize]| xs.iter().rev().fold(0, |acc, &x| acc * n + x);
    let counts: Vec<Vec<f64>> = (0..=m).map(|c| delivered_count(c, persistence)).collect();
    let mut pi = vec![0.0; joint];
    pi[encode(&vec![view.delivered(); m])] = 1.0;
    for _ in 0..100_000 {
        let mut next = vec![0.0; joint];
        for (j, &w) in pi.iter().enumerate() {
            if w == 0.0 {
                continue;
            }
            let xs = decode(j);
            for pend in 0..1usize << m {
                let mut pp = w;
                for (i, &x) in xs.iter().enumerate() {
                    pp *= if pend >> i & 1 == 1 { view.event(x) } else { 1.0 - view.event(x) };
                }
                if pp == 0.0 {
                    continue;
                }
                let c = pend.count_ones() as usize;
                for del in 0..1usize << m {
                    if del & !pend != 0 {
                        continue;
                    }
                    let s = del.count_ones() as usize;
                    let pd = pp * counts[c][s] / binom(c, s);
                    if pd == 0.0 {
                        continue;
                    }
                    // Quiet loops branch over their destinations.
                    let mut branches = vec![(vec![0usize; m], pd)];
                    for (i, &x) in xs.iter().enumerate() {
                        let dests: Vec<(usize, f64)> = if del >> i & 1 == 1 {
                            vec![(view.delivered(), 1.0)]
                        } else if pend >> i & 1 == 1 {
                            vec![(view.failed(x), 1.0)]
                        } else {
                            view.quiet(x).to_vec()
                        };
                        branches = branches
                            .into_iter()
                            .flat_map(|(ys, q)| {
                                dests.iter().map(move |&(y, f)| {
                                    let mut ys = ys.clone();
                                    ys[i] = y;
                                    (ys, q * f)
                                })
                            })
                            .collect();
                    }
                    for (ys, q) in branches {
                        next[encode(&ys)] += q;
                    }
                }
            }
        }
        let moved = pi.iter().zip(&next).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
        pi = next;
        if moved < 1e-15 {
            break;
        }
    }
    let sigma = ContentionTables::new(m - 1, persistence);
    let mut num = vec![0.0; view.run_cap() + 1];
    let mut den = vec![0.0; view.run_cap() + 1];
    for (j, &w) in pi.iter().enumerate() {
        let xs = decode(j);
        let k = view.run_length(xs[0]);
        let pend0 = w * view.event(xs[0]);
        let mut es = 0.0;
        for pend in 0..1usize << (m - 1) {
            let mut pp = 1.0;
            for (i, &x) in xs[1..].iter().enumerate() {
                pp *= if pend >> i & 1 == 1 { view.event(x) } else { 1.0 - view.event(x) };
            }
            es += pp * sigma.delivery(pend.count_ones() as usize);
        }
        num[k] += pend0 * es;
        den[k] += pend0;
    }
    num.iter().zip(&den).map(|(a, b)| a / b).collect()
}

fn closure_s(view: &LoopView, m: usize, persistence: &[f64], closure: Closure) -> RunDelivery {
    let ty = [CoupledType { view, others_view: view, count: m }];
    run_delivery(persistence, &ty, &CoupledParams::default(), closure).unwrap().remove(0)
}

#[test]
fn two_loops_the_closure_is_exact() {
    let view = synthetic_view(3, 3);
    for pa in [vec![0.5; 3], vec![0.3, 0.7]] {
        let want = oracle(&view, 2, &pa);
        let got = closure_s(&view, 2, &pa, Closure::Counted);
        assert_eq!(got.reason, StopReason::Converged);
        for (k, (g, w)) in got.by_run.iter().zip(&want).enumerate() {
            assert!((g - w).abs() < 1e-11, "k = {k}: closure {g} vs oracle {w}");
        }
    }
}

#[test]
fn three_and_four_loops_the_closure_is_close_and_better_than_independence() {
    let view = synthetic_view(2, 3);
    for (m, pa) in [(3, vec![0.5; 4]), (4, vec![0.45; 3])] {
        let want = oracle(&view, m, &pa);
        let counted = closure_s(&view, m, &pa, Closure::Counted);
        let indep = closure_s(&view, m, &pa, Closure::Independent);
        let err = |v: &[f64]| v.iter().zip(&want).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
        let (ec, ei) = (err(&counted.by_run), err(&indep.by_run));
        eprintln!(
            "M = {m}: oracle {want:?}\n counted {:?} (max error {ec:.2e})\n independent {:?} ({ei:.2e})",
            counted.by_run, indep.by_run
        );
        assert!(ec < 5e-3, "M = {m}: counted closure off by {ec}");
        assert!(ec < ei, "M = {m}: counted {ec} vs independent {ei}");
    }
}

#[test]
fn the_failure_run_rate_lies_between_the_bounds() {
    // s_worst (every other loop pending) ≤ 1 − λ* ≤ the lone loop's delivery.
    let view = synthetic_view(3, 4);
    let pa = vec![0.4; 5];
    for m in [2, 3, 6] {
        let r = closure_s(&view, m, &pa, Closure::Counted);
        let t = ContentionTables::new(m - 1, &pa);
        let s_inf = 1.0 - r.failure_run_rate;
        assert!(
            t.delivery(m - 1) <= s_inf + 1e-12 && s_inf <= t.delivery(0) + 1e-12,
            "M = {m}: s_inf {s_inf}"
        );
    }
}
