//! The counted closure: the tagged loop's state `x_T` and the number `b`
//! of other loops in a failure run, jointly, with the other loops' states
//! given `(x_T, b)` carried as expected counts (a profile over their view
//! states). One period of the real protocol maps it to the next: the
//! others in runs retry and the fresh ones have events (independently,
//! each with its state's probability, drawn from the profile), the pending
//! loops contend exactly ([`ContentionTables`]), and the outcome moves the
//! tagged loop, `b` and the profile.
//!
//! With one other loop the profile is that loop's exact conditional law,
//! so for `M = 2` the closure is exact (for loops whose contention is a
//! Markov chain on their view states); beyond, the others' states given
//! `(x_T, b)` are treated as independent draws from the profile. The
//! [`Closure::Independent`] variant drops `b` (the others independent given
//! `x_T` alone): the next lower order, whose difference from this one is
//! the model's error indicator.

use super::contention::ContentionTables;
use super::view::LoopView;
use crate::tolerances::{CLOSURE_NEGLIGIBLE, CLOSURE_ZERO_WEIGHT};

/// Which closure of the others' joint law.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[non_exhaustive]
pub enum Closure {
    /// Condition on the number `b` of others in a failure run (default).
    #[default]
    Counted,
    /// The others independent given the tagged loop's state.
    Independent,
}

/// The other loops of the network, seen from a tagged one: their views
/// laid end to end as one state space, with the count of each type.
#[derive(Debug, Clone)]
pub(crate) struct Others {
    /// Total other loops `O`.
    pub(crate) count: usize,
    r: Vec<f64>,
    in_run: Vec<bool>,
    fail: Vec<usize>,
    delivered: Vec<usize>,
    quiet: Vec<Vec<(usize, f64)>>,
    /// Expected counts per state at the loops' own stationary law.
    pub(crate) start: Vec<f64>,
}

impl Others {
    /// `types[t] = (view, number of other loops of that type)`.
    pub(crate) fn new(types: &[(&LoopView, usize)]) -> Self {
        let mut o = Others {
            count: 0,
            r: Vec::new(),
            in_run: Vec::new(),
            fail: Vec::new(),
            delivered: Vec::new(),
            quiet: Vec::new(),
            start: Vec::new(),
        };
        for &(v, n) in types {
            let off = o.r.len();
            o.count += n;
            for x in 0..v.len() {
                o.r.push(v.event(x));
                o.in_run.push(v.in_run(x));
                o.fail.push(off + v.failed(x));
                o.delivered.push(off + v.delivered());
                o.quiet.push(v.quiet(x).iter().map(|&(y, p)| (off + y, p)).collect());
                o.start.push(n as f64 * v.stationary()[x]);
            }
        }
        o
    }

    /// Number of states.
    pub(crate) fn states(&self) -> usize {
        self.r.len()
    }
}

/// The profile of the others at one `(x_T, b)`, split and conditioned:
/// their pending rates (in a run, fresh); the images, each normalised to
/// one loop, are written to a [`Scratch`].
struct Split {
    run_rate: f64,
    fresh_rate: f64,
}

/// Buffers a chain period reuses from source to source (no allocation in
/// the inner loops).
struct Scratch {
    /// Where the others go, per one loop of each kind (see [`Others::split`]).
    images: [Vec<f64>; 6],
    /// The law of the number of pending others.
    law: Vec<f64>,
    /// `E[pending in runs | N]`.
    runs: Vec<f64>,
    /// Each image's nonzero entries `(state, value)` in state order (the
    /// images are sparse: a delivery sends every loop to one state).
    nonzero: [Vec<(usize, f64)>; 6],
    /// The states where some image is nonzero, in order.
    support: Vec<usize>,
}

impl Scratch {
    fn new(states: usize, count: usize) -> Self {
        Scratch {
            images: std::array::from_fn(|_| vec![0.0; states]),
            law: vec![0.0; count + 1],
            runs: vec![0.0; count + 1],
            nonzero: std::array::from_fn(|_| Vec::with_capacity(states)),
            support: Vec::with_capacity(states),
        }
    }

    /// Index the images' nonzero entries (after [`Others::split`]).
    fn index(&mut self) {
        self.support.clear();
        for (v, im) in self.images.iter().enumerate() {
            self.nonzero[v].clear();
            self.nonzero[v].extend(im.iter().copied().enumerate().filter(|&(_, y)| y != 0.0));
        }
        let n = self.images[0].len();
        self.support.extend((0..n).filter(|&x| self.images.iter().any(|im| im[x] != 0.0)));
    }
}

impl Others {
    /// Where the others of profile `counts` (expected counts, `b` of them
    /// in runs) go, per one loop of each kind: after a failed attempt from
    /// a run / fresh state, after a delivery from a run / fresh state, and
    /// after a quiet period from a run / fresh state.
    /// `counts` are the expected counts times the source's weight `w`.
    fn split(&self, counts: &[f64], w: f64, b: usize, images: &mut [Vec<f64>; 6]) -> Split {
        let n = self.states();
        let mut acc = [0.0f64; 4]; // Σ pending mass: run, fresh; Σ quiet mass: run, fresh
        for (x, &cw) in counts.iter().enumerate().take(n) {
            let c = cw / w;
            let k = if self.in_run[x] { 0 } else { 1 };
            acc[k] += c * self.r[x];
            acc[k + 2] += c * (1.0 - self.r[x]);
        }
        let fresh = self.count - b;
        let run_rate = if b > 0 { (acc[0] / b as f64).clamp(0.0, 1.0) } else { 0.0 };
        let fresh_rate = if fresh > 0 { (acc[1] / fresh as f64).clamp(0.0, 1.0) } else { 0.0 };
        for im in images.iter_mut() {
            im.clear();
            im.resize(n, 0.0);
        }
        for x in 0..n {
            let c = counts[x] / w;
            if c <= 0.0 {
                continue;
            }
            let k = if self.in_run[x] { 0 } else { 1 };
            let pend = c * self.r[x];
            let calm = c * (1.0 - self.r[x]);
            if acc[k] > 0.0 && pend > 0.0 {
                images[k][self.fail[x]] += pend / acc[k];
                images[k + 2][self.delivered[x]] += pend / acc[k];
            }
            if acc[k + 2] > 0.0 && calm > 0.0 {
                for &(y, p) in &self.quiet[x] {
                    images[k + 4][y] += calm / acc[k + 2] * p;
                }
            }
        }
        Split { run_rate, fresh_rate }
    }
}

/// `Binomial(n, p)` pmf, dense (`n + 1` entries), from the exact model's
/// trimmed ratio recurrence (mass below 1e-35 left out): `O(√n)` work
/// where the mass is, whatever `n`.
pub(crate) fn binomial_pmf(n: usize, p: f64) -> Vec<f64> {
    let (offset, pmf) = crate::model::network::exact::binomial(n, p.clamp(0.0, 1.0));
    let mut v = vec![0.0; n + 1];
    v[offset..offset + pmf.len()].copy_from_slice(&pmf);
    v
}

/// The law of the number `N` of pending others, and `E[pending in runs | N]`,
/// into `law` and `runs` (`b + fresh + 1` entries each).
fn pending_law(b: usize, fresh: usize, split: &Split, law: &mut Vec<f64>, runs: &mut Vec<f64>) {
    // The binomials' trimmed pmfs: every entry is positive (above the
    // trim), so they are their own supports.
    let (r0, pr) = crate::model::network::exact::binomial(b, split.run_rate.clamp(0.0, 1.0));
    let (f0, pf) = crate::model::network::exact::binomial(fresh, split.fresh_rate.clamp(0.0, 1.0));
    law.clear();
    law.resize(b + fresh + 1, 0.0);
    runs.clear();
    runs.resize(b + fresh + 1, 0.0);
    for (i, &a) in pr.iter().enumerate() {
        let cr = r0 + i;
        for (j, &q) in pf.iter().enumerate() {
            let c = a * q;
            law[cr + f0 + j] += c;
            runs[cr + f0 + j] += c * cr as f64;
        }
    }
    for (r, &l) in runs.iter_mut().zip(law.iter()) {
        if l > 0.0 {
            *r /= l;
        }
    }
}

/// The joint law of the tagged loop's state and the others, one period at
/// a time.
#[derive(Debug, Clone)]
pub(crate) struct Chain {
    /// `w[x_T (O + 1) + b]`.
    pub(crate) weight: Vec<f64>,
    /// `counts[(x_T (O + 1) + b) n + x]`: expected others in state `x`,
    /// times the weight.
    pub(crate) counts: Vec<f64>,
    slots: usize,
    states: usize,
}

/// What the tagged loop does in one period, for [`Chain::step`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Tagged {
    /// Its own view's chain.
    Free,
    /// Pending in every period and never delivered (the quasi-stationary
    /// law of a long failure run).
    AlwaysLosing,
}

impl Chain {
    /// The tagged loop at its view's stationary law and the others at
    /// theirs, `b` binomial, independent.
    pub(crate) fn start(tagged: &LoopView, others: &Others) -> Self {
        let slots = others.count + 1;
        let n = others.states();
        let in_run: f64 = (0..n).filter(|&x| others.in_run[x]).map(|x| others.start[x]).sum();
        let frac = if others.count > 0 { (in_run / others.count as f64).clamp(0.0, 1.0) } else { 0.0 };
        let law = binomial_pmf(others.count, frac);
        let run_total = in_run;
        let fresh_total = others.count as f64 - in_run;
        let mut weight = vec![0.0; tagged.len() * slots];
        let mut counts = vec![0.0; tagged.len() * slots * n];
        for (xt, &pt) in tagged.stationary().iter().enumerate() {
            for (b, &pb) in law.iter().enumerate() {
                let w = pt * pb;
                weight[xt * slots + b] = w;
                let dst = &mut counts[(xt * slots + b) * n..(xt * slots + b + 1) * n];
                for (x, slot) in dst.iter_mut().enumerate() {
                    let (tot, k) =
                        if others.in_run[x] { (run_total, b) } else { (fresh_total, others.count - b) };
                    if tot > 0.0 {
                        *slot = w * k as f64 * others.start[x] / tot;
                    }
                }
            }
        }
        Self { weight, counts, slots, states: n }
    }

    /// One period. `closure` re-projects the result (Independent: onto the
    /// product law given `x_T`).
    pub(crate) fn step(
        &self,
        tagged: &LoopView,
        others: &Others,
        tables: &ContentionTables,
        mode: Tagged,
        closure: Closure,
    ) -> Chain {
        let (slots, n) = (self.slots, self.states);
        let mut next = Chain {
            weight: vec![0.0; self.weight.len()],
            counts: vec![0.0; self.counts.len()],
            slots,
            states: n,
        };
        let mut coef = vec![[0.0f64; 6]; slots];
        let mut hit = vec![0.0f64; slots];
        let mut combined = vec![0.0f64; slots * n];
        let mut scratch = Scratch::new(n, others.count);
        // Sources lighter than CLOSURE_NEGLIGIBLE of the total move nothing the
        // chain's tolerance can see.
        let floor = CLOSURE_NEGLIGIBLE * self.total();
        for xt in 0..self.weight.len() / slots {
            for b in 0..slots {
                let w = self.weight[xt * slots + b];
                if w <= floor {
                    continue;
                }
                let counts = &self.counts[(xt * slots + b) * n..(xt * slots + b + 1) * n];
                let split = others.split(counts, w, b, &mut scratch.images);
                scratch.index();
                pending_law(b, others.count - b, &split, &mut scratch.law, &mut scratch.runs);
                let (law, runs) = (&scratch.law, &scratch.runs);
                let rt = if mode == Tagged::AlwaysLosing { 1.0 } else { tagged.event(xt) };
                let outcomes: [(f64, u8); 3] = [(rt, 0), (rt, 1), (1.0 - rt, 2)];
                for &(wt, which) in &outcomes {
                    if wt <= 0.0 || (mode == Tagged::AlwaysLosing && which != 1) {
                        continue;
                    }
                    coef.iter_mut().for_each(|c| *c = [0.0; 6]);
                    hit.iter_mut().for_each(|h| *h = 0.0);
                    for (nn, &pn) in law.iter().enumerate() {
                        let base = w * wt * pn;
                        if base <= floor {
                            continue;
                        }
                        let table = match which {
                            0 => tables.won(nn),
                            1 => tables.lost(nn),
                            _ => tables.alone(nn),
                        };
                        let frac = if nn > 0 { runs[nn] / nn as f64 } else { 0.0 };
                        let calm_run = b as f64 - runs[nn];
                        let calm_fresh = (others.count - b) as f64 - (nn as f64 - runs[nn]);
                        for (s, &ps) in table.iter().enumerate() {
                            let om = base * ps;
                            if om <= floor {
                                continue;
                            }
                            let f = (nn - s) as f64;
                            let c = &mut coef[nn - s];
                            hit[nn - s] += om;
                            c[0] += om * f * frac;
                            c[1] += om * f * (1.0 - frac);
                            c[2] += om * s as f64 * frac;
                            c[3] += om * s as f64 * (1.0 - frac);
                            c[4] += om * calm_run;
                            c[5] += om * calm_fresh;
                        }
                    }
                    let one;
                    let dests: &[(usize, f64)] = match which {
                        0 => {
                            one = [(tagged.delivered(), 1.0)];
                            &one
                        }
                        1 if mode == Tagged::AlwaysLosing => {
                            one = [(xt, 1.0)];
                            &one
                        }
                        1 => {
                            one = [(tagged.failed(xt), 1.0)];
                            &one
                        }
                        _ => tagged.quiet(xt),
                    };
                    next.add(dests, &hit, &coef, &scratch, &mut combined);
                }
            }
        }
        if closure == Closure::Independent {
            next.project(others);
        }
        next
    }

    /// Add a source's outcome to the destinations `(x_T', share)`: weight
    /// `hit[F]` at `b = F`, counts `Σ_v coef[F][v] · images[v]` (formed once
    /// in `combined`, then shared out). Only the images' nonzero entries
    /// are visited, each state's terms in the order `v = 0..6`: the sums
    /// are those of the dense form, bit for bit (the skipped terms are
    /// exact zeros).
    fn add(
        &mut self,
        dests: &[(usize, f64)],
        hit: &[f64],
        coef: &[[f64; 6]],
        scratch: &Scratch,
        combined: &mut [f64],
    ) {
        let (slots, n) = (self.slots, self.states);
        for f in 0..slots {
            if hit[f] == 0.0 {
                continue;
            }
            let c = &coef[f];
            let out = &mut combined[f * n..(f + 1) * n];
            for &x in &scratch.support {
                out[x] = 0.0;
            }
            for (v, nz) in scratch.nonzero.iter().enumerate() {
                for &(x, y) in nz {
                    out[x] += c[v] * y;
                }
            }
        }
        for &(xt2, share) in dests {
            for f in 0..slots {
                if hit[f] == 0.0 {
                    continue;
                }
                self.weight[xt2 * slots + f] += share * hit[f];
                let dst = &mut self.counts[(xt2 * slots + f) * n..(xt2 * slots + f + 1) * n];
                let src = &combined[f * n..(f + 1) * n];
                for &x in &scratch.support {
                    dst[x] += share * src[x];
                }
            }
        }
    }

    /// Re-project onto "the others independent given `x_T`": `b` binomial
    /// with the run fraction, profiles proportional to the pooled ones.
    fn project(&mut self, others: &Others) {
        let (slots, n, o) = (self.slots, self.states, others.count);
        for xt in 0..self.weight.len() / slots {
            let total: f64 = self.weight[xt * slots..(xt + 1) * slots].iter().sum();
            if total <= 0.0 {
                continue;
            }
            let mut pooled = vec![0.0; n];
            for b in 0..slots {
                for (p, c) in
                    pooled.iter_mut().zip(&self.counts[(xt * slots + b) * n..(xt * slots + b + 1) * n])
                {
                    *p += c;
                }
            }
            let run: f64 = (0..n).filter(|&x| others.in_run[x]).map(|x| pooled[x]).sum();
            let fresh: f64 = (0..n).filter(|&x| !others.in_run[x]).map(|x| pooled[x]).sum();
            let law = binomial_pmf(o, if o > 0 { (run / (o as f64 * total)).clamp(0.0, 1.0) } else { 0.0 });
            for (b, &pb) in law.iter().enumerate() {
                let w = total * pb;
                self.weight[xt * slots + b] = w;
                let dst = &mut self.counts[(xt * slots + b) * n..(xt * slots + b + 1) * n];
                for x in 0..n {
                    let (tot, k) = if others.in_run[x] { (run, b) } else { (fresh, o - b) };
                    dst[x] = if tot > 0.0 { w * k as f64 * pooled[x] / tot } else { 0.0 };
                }
            }
        }
    }

    /// Whether this chain has the shape of one for a tagged view of
    /// `tagged_states` states among `others`.
    pub(crate) fn fits(&self, tagged_states: usize, others: &Others) -> bool {
        self.slots == others.count + 1
            && self.states == others.states()
            && self.weight.len() == tagged_states * self.slots
    }

    /// Total weight.
    pub(crate) fn total(&self) -> f64 {
        self.weight.iter().sum()
    }

    /// Scale every weight and count by `f`.
    pub(crate) fn scale(&mut self, f: f64) {
        self.weight.iter_mut().for_each(|w| *w *= f);
        self.counts.iter_mut().for_each(|c| *c *= f);
    }

    /// Largest weight change from `other`.
    pub(crate) fn distance(&self, other: &Chain) -> f64 {
        crate::reduce::max_nan(self.weight.iter().zip(&other.weight).map(|(a, b)| (a - b).abs()))
    }

    /// The tagged loop's delivery given an event, by its run length:
    /// `(Σ pending weight × σ, Σ pending weight)` per run length `0..=cap`.
    pub(crate) fn deliveries(
        &self,
        tagged: &LoopView,
        others: &Others,
        tables: &ContentionTables,
    ) -> Vec<(f64, f64)> {
        let (slots, n) = (self.slots, self.states);
        let mut out = vec![(0.0, 0.0); tagged.len()];
        let mut scratch = Scratch::new(n, others.count);
        for xt in 0..tagged.len() {
            let k = xt;
            for b in 0..slots {
                let w = self.weight[xt * slots + b];
                if w <= CLOSURE_ZERO_WEIGHT {
                    continue;
                }
                let counts = &self.counts[(xt * slots + b) * n..(xt * slots + b + 1) * n];
                let split = others.split(counts, w, b, &mut scratch.images);
                pending_law(b, others.count - b, &split, &mut scratch.law, &mut scratch.runs);
                let sigma: f64 = scratch.law.iter().enumerate().map(|(c, p)| p * tables.delivery(c)).sum();
                let pend = w * tagged.event(xt);
                out[k].0 += pend * sigma;
                out[k].1 += pend;
            }
        }
        out
    }

    /// The chain summed over the tagged loop's states (the others' law
    /// whatever the tagged loop does), as a chain over a one-state tagged
    /// loop.
    pub(crate) fn pooled(&self) -> Chain {
        let (slots, n) = (self.slots, self.states);
        let mut out = Chain { weight: vec![0.0; slots], counts: vec![0.0; slots * n], slots, states: n };
        for (i, w) in self.weight.iter().enumerate() {
            out.weight[i % slots] += w;
        }
        for (i, c) in self.counts.iter().enumerate() {
            out.counts[i % (slots * n)] += c;
        }
        out
    }

    /// The chain restricted to one tagged state `xt` (the others' law given
    /// it), as a chain over a one-state tagged loop.
    pub(crate) fn at(&self, xt: usize) -> Chain {
        let (slots, n) = (self.slots, self.states);
        Chain {
            weight: self.weight[xt * slots..(xt + 1) * slots].to_vec(),
            counts: self.counts[xt * slots * n..(xt + 1) * slots * n].to_vec(),
            slots,
            states: n,
        }
    }
}
