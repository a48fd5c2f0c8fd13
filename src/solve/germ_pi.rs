//! Policy iteration on germs, re-examining only what changed: the shared engine of the two
//! parametric sweeps ([`super::parametric`] in gamma, [`super::absorbing_window`] in DAC's
//! absorbing reward).
//!
//! Both sweeps stand at a point `f` of their parameter and need a policy optimal just beyond
//! it. Every value is a hash-consed *class* and every advantage an *id* of the sweep's own
//! algebra ([`GermAlgebra`]), whose *germ* is the advantage's sign just beyond `f` (on `(f, f +
//! eps)` for every small enough `eps`). Policy iteration on germs (switch every state to its
//! lowest action with a positive germ) is then exact policy iteration at every parameter in
//! `(f, f + eps)`, and it ends with a policy optimal there.
//!
//! **Incremental re-examination.** Switching the states `S` changes the value only of the
//! states whose policy path runs through `S`, the policy-upstream of `S` (a reverse search
//! along the current policy's edges); only their classes are recomputed, in an evaluation
//! order of those states alone, and only the pairs leaving or entering a state whose class
//! changed get a new advantage. When the point moves, only the advantages the sweep names
//! (those with a root passed over) can change their germ, and only their pairs are looked at,
//! through per-advantage occurrence lists. Each round thus switches exactly the states a full
//! evaluation would, so the policy sequence is the one of plain policy iteration on germs.
//!
//! # Complexity
//! Building: O(n_states * n_actions) algebra look-ups. A round switching `S`: O(|U| + |E|)
//! look-ups for the upstream `U` of `S` and the pairs `E` leaving or entering a state of `U`
//! whose class changed. Moving the point: O(occurrences of the named advantages). Space
//! O(n_states * n_actions).

use std::cmp::Ordering;

use super::policy_graph::{EvaluationOrder, Step, Walker};
use super::{DetMdp, Next};

/// What the engine needs of a sweep's value algebra: hash-consed value classes, advantage
/// ids, and the germ of an advantage at the sweep's current point.
pub(crate) trait GermAlgebra {
    /// The class of every terminal.
    fn terminal(&self) -> u32;
    /// The class of a state paying reward index `r` into a state of class `next`.
    fn tree(&mut self, r: u16, next: u32) -> u32;
    /// The classes of the positions of a policy cycle whose position `j` pays `seq[j]` and
    /// moves to position `j + 1` (the last to the first), into `out` (cleared first).
    fn cycle(&mut self, seq: &[u16], out: &mut Vec<u32>);
    /// The id of the advantage of paying `r` into class `ct` from class `cs`.
    fn advantage(&mut self, cs: u32, r: u16, ct: u32) -> u32;
    /// Whether advantage `id` is identically zero (the action ties for every parameter).
    fn is_zero(&self, id: u32) -> bool;
    /// The sign of advantage `id` just beyond the current point.
    fn germ(&mut self, id: u32) -> Ordering;
}

/// No advantage id yet.
const NONE: u32 = u32::MAX;

/// A policy with its classes, advantages and germs, kept up to date incrementally.
#[derive(Clone)]
pub(crate) struct GermPi {
    na: usize,
    policy: Vec<u8>,
    class: Vec<u32>,
    /// Advantage id per pair, and the classes `(from, into)` it was found for (an
    /// advantage is a function of those two and the pair's reward, so an unchanged pair
    /// needs no look-up).
    adv: Vec<u32>,
    adv_classes: Vec<(u32, u32)>,
    /// Per state, the actions whose germ is positive (bitmask).
    positive: Vec<u8>,
    /// Per state, the actions whose advantage is identically zero (bitmask).
    zero: Vec<u8>,
    /// Per advantage id, the pairs that have it; `occ_pos[k]` is pair `k`'s index there.
    occ: Vec<Vec<u32>>,
    occ_pos: Vec<u32>,
    /// The advantage ids with a nonempty occurrence list; `live_pos[id]` indexes it.
    live: Vec<u32>,
    live_pos: Vec<u32>,
    /// Pairs into each state (CSR over `rev_off`).
    rev_off: Vec<u32>,
    rev: Vec<u32>,
    /// Every state with a positive germ is in here (maybe with others, and twice).
    candidates: Vec<u32>,
    walker: Walker,
    order: EvaluationOrder,
    cycle_classes: Vec<u32>,
    /// Per-state stamps for the searches of one round.
    stamp: Vec<u32>,
    now: u32,
}

impl GermPi {
    /// `policy` with every class, advantage and germ at the algebra's current point.
    pub(crate) fn new<A: GermAlgebra>(mdp: &DetMdp, policy: Vec<u8>, alg: &mut A) -> GermPi {
        let (n, na) = (mdp.n_states, mdp.n_actions);
        let mut rev_off = vec![0u32; n + 1];
        for t in &mdp.next {
            if let Next::State(t) = *t {
                rev_off[t as usize + 1] += 1;
            }
        }
        for i in 0..n {
            rev_off[i + 1] += rev_off[i];
        }
        let mut fill = rev_off.clone();
        let mut rev = vec![0u32; rev_off[n] as usize];
        for (k, t) in mdp.next.iter().enumerate() {
            if let Next::State(t) = *t {
                rev[fill[t as usize] as usize] = k as u32;
                fill[t as usize] += 1;
            }
        }
        let mut g = GermPi {
            na,
            policy,
            class: vec![NONE; n],
            adv: vec![NONE; n * na],
            adv_classes: vec![(NONE, NONE); n * na],
            positive: vec![0; n],
            zero: vec![0; n],
            occ: Vec::new(),
            occ_pos: vec![NONE; n * na],
            live: Vec::new(),
            live_pos: Vec::new(),
            rev_off,
            rev,
            candidates: Vec::new(),
            walker: Walker::all_done(n),
            order: EvaluationOrder::default(),
            cycle_classes: Vec::new(),
            stamp: vec![0; n],
            now: 0,
        };
        let all: Vec<u32> = (0..n as u32).collect();
        g.evaluate(mdp, alg, &all);
        for k in 0..n * na {
            g.examine(mdp, alg, k);
        }
        g
    }

    /// Per state, the actions whose advantage is identically zero.
    pub(crate) fn zero_mask(&self) -> &[u8] {
        &self.zero
    }

    /// The advantage ids some pair has, in no particular order.
    pub(crate) fn live(&self) -> &[u32] {
        &self.live
    }

    /// The pairs (`s * n_actions + a`) whose advantage is `id`, in no particular order.
    pub(crate) fn pairs_of(&self, id: u32) -> &[u32] {
        self.occ.get(id as usize).map_or(&[], |v| v.as_slice())
    }

    /// Policy iteration on germs until no germ is positive.
    pub(crate) fn improve<A: GermAlgebra>(&mut self, mdp: &DetMdp, alg: &mut A) {
        loop {
            self.now += 1;
            let mut switched = std::mem::take(&mut self.candidates);
            switched.retain(|&s| {
                let keep = self.positive[s as usize] != 0 && self.stamp[s as usize] != self.now;
                self.stamp[s as usize] = self.now;
                keep
            });
            if switched.is_empty() {
                return;
            }
            let moves: Vec<(u32, u8)> = switched
                .iter()
                .map(|&s| (s, self.positive[s as usize].trailing_zeros() as u8))
                .collect();
            self.switch(mdp, alg, &moves);
        }
    }

    /// Gives each state `s` of `moves` the action `a`, and brings classes, advantages and
    /// germs up to date.
    pub(crate) fn switch<A: GermAlgebra>(
        &mut self,
        mdp: &DetMdp,
        alg: &mut A,
        moves: &[(u32, u8)],
    ) {
        let switched: Vec<u32> = moves.iter().map(|&(s, _)| s).collect();
        for &(s, a) in moves {
            self.policy[s as usize] = a;
        }
        let upstream = self.upstream(&switched);
        let mut changed = self.evaluate(mdp, alg, &upstream);
        // A switched state's class is among the changed when its value changes (always, for
        // an improving switch); re-examining its pairs regardless costs nothing then.
        changed.extend_from_slice(&switched);
        self.now += 1;
        for &u in &changed {
            let u = u as usize;
            if self.stamp[u] == self.now {
                continue;
            }
            self.stamp[u] = self.now;
            for k in u * self.na..(u + 1) * self.na {
                self.examine(mdp, alg, k);
            }
            for i in self.rev_off[u]..self.rev_off[u + 1] {
                let k = self.rev[i as usize] as usize;
                self.examine(mdp, alg, k);
            }
        }
        for &s in &switched {
            if self.positive[s as usize] != 0 {
                self.candidates.push(s);
            }
        }
    }

    /// The current policy.
    pub(crate) fn policy(&self) -> &[u8] {
        &self.policy
    }

    /// After the point moved: the germs of the advantages `ids` are looked up again (every
    /// other advantage's germ must be unchanged).
    pub(crate) fn regerm<A: GermAlgebra>(&mut self, alg: &mut A, ids: &[u32]) {
        for &id in ids {
            let sign = alg.germ(id);
            let Some(pairs) = self.occ.get(id as usize) else {
                continue;
            };
            for &k in pairs {
                let (s, a) = (k as usize / self.na, k as usize % self.na);
                set_bit(
                    &mut self.positive,
                    &mut self.candidates,
                    s,
                    1 << a,
                    sign == Ordering::Greater,
                );
            }
        }
    }

    /// `starts` and every state whose policy path runs into one of them.
    fn upstream(&mut self, starts: &[u32]) -> Vec<u32> {
        self.now += 1;
        let mut out = starts.to_vec();
        for &s in starts {
            self.stamp[s as usize] = self.now;
        }
        let mut i = 0;
        while i < out.len() {
            let u = out[i] as usize;
            i += 1;
            for j in self.rev_off[u]..self.rev_off[u + 1] {
                let k = self.rev[j as usize] as usize;
                let s = k / self.na;
                if self.policy[s] as usize == k % self.na && self.stamp[s] != self.now {
                    self.stamp[s] = self.now;
                    out.push(s as u32);
                }
            }
        }
        out
    }

    /// New classes for `states` (every successor outside them keeps its class); returns
    /// the states whose class changed.
    fn evaluate<A: GermAlgebra>(&mut self, mdp: &DetMdp, alg: &mut A, states: &[u32]) -> Vec<u32> {
        for &s in states {
            self.walker.reopen(s);
        }
        self.walker
            .order_from(mdp, &self.policy, states.iter().copied(), &mut self.order);
        let mut changed = Vec::new();
        for step in &self.order.steps {
            match *step {
                Step::Tree(s) => {
                    let su = s as usize;
                    let a = self.policy[su] as usize;
                    let nc = match mdp.next(su, a) {
                        Next::State(t) => self.class[t as usize],
                        Next::Terminal(_) => alg.terminal(),
                    };
                    let c = alg.tree(mdp.reward_index(su, a), nc);
                    if c != self.class[su] {
                        self.class[su] = c;
                        changed.push(s);
                    }
                }
                Step::Cycle { start, len } => {
                    let cyc = &self.order.cycle_states[start..start + len];
                    let seq: Vec<u16> = cyc
                        .iter()
                        .map(|&c| mdp.reward_index(c as usize, self.policy[c as usize] as usize))
                        .collect();
                    alg.cycle(&seq, &mut self.cycle_classes);
                    for (&s, &c) in cyc.iter().zip(&self.cycle_classes) {
                        if c != self.class[s as usize] {
                            self.class[s as usize] = c;
                            changed.push(s);
                        }
                    }
                }
            }
        }
        changed
    }

    /// Pair `k`'s advantage from the current classes, with its occurrence, zero bit and germ.
    fn examine<A: GermAlgebra>(&mut self, mdp: &DetMdp, alg: &mut A, k: usize) {
        let (s, a) = (k / self.na, k % self.na);
        let ct = match mdp.next[k] {
            Next::State(t) => self.class[t as usize],
            Next::Terminal(_) => alg.terminal(),
        };
        let cs = self.class[s];
        if self.adv_classes[k] == (cs, ct) {
            return;
        }
        self.adv_classes[k] = (cs, ct);
        let id = alg.advantage(cs, mdp.reward[k], ct);
        if id == self.adv[k] {
            return;
        }
        self.unlink(k);
        self.link(k, id);
        let bit = 1u8 << a;
        if alg.is_zero(id) {
            self.zero[s] |= bit;
        } else {
            self.zero[s] &= !bit;
        }
        let positive = alg.germ(id) == Ordering::Greater;
        set_bit(&mut self.positive, &mut self.candidates, s, bit, positive);
    }

    fn unlink(&mut self, k: usize) {
        let id = self.adv[k];
        if id == NONE {
            return;
        }
        let list = &mut self.occ[id as usize];
        let p = self.occ_pos[k] as usize;
        list.swap_remove(p);
        if let Some(&moved) = list.get(p) {
            self.occ_pos[moved as usize] = p as u32;
        }
        if list.is_empty() {
            let lp = self.live_pos[id as usize] as usize;
            self.live.swap_remove(lp);
            if let Some(&moved) = self.live.get(lp) {
                self.live_pos[moved as usize] = lp as u32;
            }
            self.live_pos[id as usize] = NONE;
        }
    }

    fn link(&mut self, k: usize, id: u32) {
        let i = id as usize;
        if self.occ.len() <= i {
            self.occ.resize_with(i + 1, Vec::new);
            self.live_pos.resize(i + 1, NONE);
        }
        if self.occ[i].is_empty() {
            self.live_pos[i] = self.live.len() as u32;
            self.live.push(id);
        }
        self.occ_pos[k] = self.occ[i].len() as u32;
        self.occ[i].push(k as u32);
        self.adv[k] = id;
    }
}

/// Sets or clears `bit` of `positive[s]`, listing `s` as a candidate when it gains one.
fn set_bit(positive: &mut [u8], candidates: &mut Vec<u32>, s: usize, bit: u8, on: bool) {
    if on {
        if positive[s] == 0 {
            candidates.push(s as u32);
        }
        positive[s] |= bit;
    } else {
        positive[s] &= !bit;
    }
}
