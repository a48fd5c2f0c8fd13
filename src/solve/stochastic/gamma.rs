//! Every discount factor in `(0, 1)` where the success of a stochastic MDP's optimal
//! policies changes, exactly and completely: parametric policy iteration in gamma.
//!
//! **Sweep.** Left to right with a frontier `f` (first 0) below which everything is decided.
//! At a rational `g` right of `f` (the simplest rational in the open gap being searched),
//! exact policy iteration at `g` gives the canonical optimal policy `pi` (from the `f64`
//! policy iteration's proposal, [`super::proposal`]; each policy is evaluated exactly at `g` through its symbolic
//! advantages, [`super::symbolic`], which are computed once per policy and serve every later
//! sample); `pi`'s advantages are integer polynomials in gamma whose roots in `(0, 1)` are
//! isolated once, with the sign on every gap between them. If some advantage is positive somewhere in
//! `(f, g]`, `pi` is not optimal right of `f`: the search gap shrinks to `(f, m)`, `m` the
//! first root above `f` of such an advantage, and a new `g` is drawn there (on `(f, m)` that
//! advantage stays positive, so `pi` never comes back and the search ends). Otherwise `pi`
//! is optimal on `(f, b]`, `b` the first root above `f` after which one of its advantages
//! turns positive (1 if none), and the optimal set is known everywhere in it: the actions
//! whose advantage is identically zero on the open gaps, plus those whose advantage vanishes
//! at a root. Every breakpoint of the optimal set is such a root, so none is missed.
//!
//! Success on each piece and at each breakpoint: the least and greatest success probability
//! over the policies taking only optimal actions ([`super::success_extreme`]), weighted by
//! the initial distribution.
//!
//! # Complexity
//! Per sample: `f64` policy iteration from the last sample's policy, then per policy-iteration round one exact evaluation of
//! the policy's advantages at the sample (O(pairs · |S|) big-integer products). Per distinct
//! policy: its symbolic advantages ([`super::symbolic`], O(|S|^3)); per distinct canonical
//! policy the root isolation of each distinct advantage polynomial (degree up to |S| + 1, see [`crate::solve::poly`]). Samples: one or a
//! few per piece. Per distinct optimal set: two exact reachability solves.
//! Practical to [`MAX_STATES`] states a component.

use std::cmp::Ordering;
use std::collections::HashMap;
use std::rc::Rc;

use num_bigint::BigInt;
use num_rational::BigRational;
use num_traits::{One, Signed, Zero};

use super::proposal::{propose, FloatMdp};
use super::symbolic::{advantages, advantages_at, advantages_y, Scaled};
use super::{success_extreme, StochMdp};
use crate::rational::to_f64;
use crate::solve::parametric::{cmp_roots, separate_and_sign};
use crate::solve::poly::{Poly, Root};
use crate::solve::step_fn::{StepFn, SuccessRange};
use crate::solve::TerminalValues;

/// The largest component the sweep takes (its polynomials have degree up to this + 1).
pub const MAX_STATES: usize = 300;

/// Samples (exact solves at a rational gamma) at most in one sweep.
const MAX_SAMPLES: usize = 20_000;

/// Policy-iteration rounds at most at one sample.
const MAX_ROUNDS: usize = 10_000;

/// A run's counters.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct SweepStats {
    /// Exact solves at rational gammas (policy iteration through the symbolic advantages).
    pub samples: usize,
    /// Distinct policies whose symbolic advantages were computed.
    pub policies: usize,
    /// Distinct advantage polynomials whose roots were isolated.
    pub polys: usize,
    /// Their largest degree.
    pub max_degree: usize,
}

/// The roots of an advantage polynomial in `(0, 1)`, separated, and its sign on each gap.
struct Signs {
    roots: Vec<Root>,
    gaps: Vec<Ordering>,
}

fn signs_of(p: &Poly) -> Signs {
    let mut roots = p.roots_unit();
    let gaps = separate_and_sign(p, &mut roots);
    Signs { roots, gaps }
}

impl Signs {
    /// Roots at or below the frontier (`None`: 0): the gap just right of it.
    fn gap_after(&self, f: &Option<Root>) -> usize {
        match f {
            None => 0,
            Some(f) => self
                .roots
                .iter()
                .take_while(|r| cmp_roots(r, f) != Ordering::Greater)
                .count(),
        }
    }

    /// Roots strictly below the rational `g`: the gap holding `g` or just left of it.
    fn gap_before(&self, g: &BigRational) -> usize {
        self.roots
            .iter()
            .take_while(|r| r.cmp_rational(g) == Ordering::Less)
            .count()
    }
}

/// One policy's advantages: per pair the index of its polynomial (`None`: identically 0).
struct PolicyAdv {
    pair_sign: Vec<Option<u32>>,
    signs: Vec<Rc<Signs>>,
    /// Per polynomial, the pairs with it.
    pairs: Vec<Vec<u32>>,
}

struct Sweep<'a> {
    m: &'a StochMdp,
    scaled: Scaled,
    absorbing: BigRational,
    initial: &'a [(u32, BigRational)],
    pair_state: Vec<u32>,
    float: FloatMdp,
    /// The last sample's canonical policy: the next proposal's start.
    last: Vec<usize>,
    raw: HashMap<Vec<usize>, Rc<Vec<Vec<BigInt>>>>,
    policies: HashMap<Vec<usize>, Rc<PolicyAdv>>,
    ranges: HashMap<Vec<u8>, SuccessRange>,
    poly_ids: HashMap<Poly, Rc<Signs>>,
    stats: SweepStats,
}

impl Sweep<'_> {
    /// The advantages of `policy` in `y` ([`advantages_y`]), computed once per policy.
    fn raw_adv(&mut self, policy: &[usize]) -> Rc<Vec<Vec<BigInt>>> {
        if let Some(r) = self.raw.get(policy) {
            return r.clone();
        }
        self.stats.policies += 1;
        let r = Rc::new(advantages_y(self.m, &self.scaled, policy));
        self.raw.insert(policy.to_vec(), r.clone());
        r
    }

    fn policy_adv(&mut self, policy: Vec<usize>) -> Rc<PolicyAdv> {
        if let Some(p) = self.policies.get(&policy) {
            return p.clone();
        }
        let raw = self.raw_adv(&policy);
        let polys = advantages(&self.scaled, &raw);
        let mut local: HashMap<&Poly, u32> = HashMap::new();
        let mut signs = Vec::new();
        let mut pairs: Vec<Vec<u32>> = Vec::new();
        let mut pair_sign = Vec::with_capacity(polys.len());
        for (k, p) in polys.iter().enumerate() {
            if p.is_zero() {
                pair_sign.push(None);
                continue;
            }
            let id = *local.entry(p).or_insert_with(|| {
                let s = match self.poly_ids.get(p) {
                    Some(s) => s.clone(),
                    None => {
                        self.stats.polys += 1;
                        self.stats.max_degree = self.stats.max_degree.max(p.degree().unwrap_or(0));
                        let s = Rc::new(signs_of(p));
                        self.poly_ids.insert(p.clone(), s.clone());
                        s
                    }
                };
                signs.push(s);
                pairs.push(Vec::new());
                (signs.len() - 1) as u32
            });
            pairs[id as usize].push(k as u32);
            pair_sign.push(Some(id));
        }
        let p = Rc::new(PolicyAdv {
            pair_sign,
            signs,
            pairs,
        });
        self.policies.insert(policy, p.clone());
        p
    }

    fn range(&mut self, optimal: &[u8]) -> Result<SuccessRange, String> {
        if let Some(r) = self.ranges.get(optimal) {
            return Ok(r.clone());
        }
        let lo = success_extreme(self.m, optimal, false)?;
        let hi = success_extreme(self.m, optimal, true)?;
        let mut r = SuccessRange::default();
        for (s, p) in self.initial {
            r.min += p * &lo[*s as usize];
            r.max += p * &hi[*s as usize];
        }
        self.ranges.insert(optimal.to_vec(), r.clone());
        Ok(r)
    }

    /// The canonical optimal policy at `g` (the lowest optimal action of every state),
    /// exactly: policy iteration at `g` from the `f64` value iteration's policy, each policy
    /// evaluated through its symbolic advantages ([`advantages_at`]: exact, and computed once
    /// per policy, so a policy met again at a later sample costs one evaluation).
    fn policy_at(&mut self, g: &BigRational) -> Result<Vec<usize>, String> {
        self.stats.samples += 1;
        if self.stats.samples > MAX_SAMPLES {
            return Err(format!(
                "the sweep in gamma took more than {MAX_SAMPLES} certified solves"
            ));
        }
        let term = if self.absorbing.is_zero() {
            TerminalValues::zero()
        } else {
            TerminalValues::absorbing(g, &self.absorbing)
        };
        let tf = [
            to_f64(&term.values[0]),
            to_f64(&term.values[1]),
            to_f64(&term.values[2]),
        ];
        let start = std::mem::take(&mut self.last);
        let mut policy = propose(self.m, &self.float, to_f64(g), &tf, start);
        let n = self.m.n_states();
        for _ in 0..MAX_ROUNDS {
            let raw = self.raw_adv(&policy);
            let adv = advantages_at(&self.scaled, &raw, g);
            let mut canonical = Vec::with_capacity(n);
            let mut improved = false;
            for (s, action) in policy.iter_mut().enumerate() {
                let ks = self.m.pairs(s);
                let first = ks.start;
                // The policy's own advantage is 0, so the best is at least 0.
                let best = adv[ks.clone()].iter().max().expect("a state has an action");
                let at = adv[ks].iter().position(|x| x == best).expect("the max");
                if best.is_positive() {
                    *action = at;
                    improved = true;
                }
                debug_assert!(adv[first + *action].is_zero() || improved);
                canonical.push(at);
            }
            if !improved {
                self.last = canonical.clone();
                return Ok(canonical);
            }
        }
        Err(format!(
            "policy iteration at a sample did not converge in {MAX_ROUNDS} exact rounds (a bug)"
        ))
    }

    /// A policy optimal on `(frontier, g]` for some rational `g` (see the module docs), with
    /// the end of its range: the first root above `frontier` after which one of its
    /// advantages turns positive (`None`: 1).
    fn optimal_right_of(
        &mut self,
        frontier: &Option<Root>,
    ) -> Result<(Rc<PolicyAdv>, Option<Root>), String> {
        let mut upper: Option<Root> = None;
        let adv = loop {
            let g = rational_between(frontier, &upper);
            let pi = self.policy_at(&g)?;
            let adv = self.policy_adv(pi);
            let mut bad: Option<Root> = None;
            for sg in &adv.signs {
                let (j0, j1) = (sg.gap_after(frontier), sg.gap_before(&g));
                if j0 <= j1 && (j0..=j1).any(|j| sg.gaps[j] == Ordering::Greater) {
                    let r = sg
                        .roots
                        .get(j0)
                        .ok_or("a positive advantage without a root (a bug)")?;
                    bad = min_root(bad, r);
                }
            }
            match bad {
                None => break adv,
                Some(r) => upper = Some(r),
            }
        };
        let mut end: Option<Root> = None;
        for sg in &adv.signs {
            let j0 = sg.gap_after(frontier);
            if let Some(j) = (j0..sg.roots.len()).find(|&j| sg.gaps[j + 1] == Ordering::Greater) {
                end = min_root(end, &sg.roots[j]);
            }
        }
        Ok((adv, end))
    }

    fn mask(&self, pairs: impl Iterator<Item = u32>, base: &[u8]) -> Vec<u8> {
        let mut out = base.to_vec();
        for k in pairs {
            let s = self.pair_state[k as usize] as usize;
            out[s] |= 1 << (k - self.m.start[s]);
        }
        out
    }
}

/// The smallest of two optional roots (`None` is 1).
fn min_root(a: Option<Root>, b: &Root) -> Option<Root> {
    match a {
        Some(a) if cmp_roots(&a, b) != Ordering::Greater => Some(a),
        _ => Some(b.clone()),
    }
}

/// A rational strictly between `lo` (`None`: 0) and `hi` (`None`: 1), the simplest one there
/// once both are separated.
fn rational_between(lo: &Option<Root>, hi: &Option<Root>) -> BigRational {
    let (mut lo, mut hi) = (lo.clone(), hi.clone());
    loop {
        let a = lo
            .as_ref()
            .map_or_else(BigRational::zero, |r| r.hi().clone());
        let b = hi
            .as_ref()
            .map_or_else(BigRational::one, |r| r.lo().clone());
        if a < b {
            return simplest(&a, &b);
        }
        // Both algebraic or rational and distinct: narrow the wider non-rational one.
        let wa = lo
            .as_ref()
            .map_or_else(BigRational::zero, |r| r.hi() - r.lo());
        let wb = hi
            .as_ref()
            .map_or_else(BigRational::zero, |r| r.hi() - r.lo());
        if wa >= wb && !wa.is_zero() {
            lo.as_mut().expect("a wide root").bisect();
        } else {
            hi.as_mut().expect("a wide root").bisect();
        }
    }
}

/// The rational with the smallest denominator in the open interval `(a, b)`, `0 <= a < b`.
fn simplest(a: &BigRational, b: &BigRational) -> BigRational {
    let fl = a.floor();
    let one = BigRational::one();
    if &fl + &one < *b {
        return fl + one;
    }
    let (a1, b1) = (a - &fl, b - &fl);
    if a1.is_zero() {
        return fl + (b1.recip().floor() + one).recip();
    }
    fl + simplest(&b1.recip(), &a1.recip()).recip()
}

/// The success range of `m`'s optimal policies from `initial` as a function of gamma on
/// `(0, 1)`, exactly, with terminals worth `absorbing / (1 - gamma)` (see the module docs).
///
/// # Errors
/// A component over [`MAX_STATES`] states (say so rather than run for hours), too many
/// samples, or a solver failure (a bug).
pub fn analyse_gamma(
    m: &StochMdp,
    absorbing: &BigRational,
    initial: &[(u32, BigRational)],
) -> Result<(StepFn<SuccessRange>, SweepStats), String> {
    let n = m.n_states();
    if n > MAX_STATES {
        return Err(format!(
            "a component of {n} states is over the exact sweep's limit of {MAX_STATES}"
        ));
    }
    let mut pair_state = Vec::with_capacity(m.reward.len());
    for s in 0..n {
        pair_state.extend(m.pairs(s).map(|_| s as u32));
    }
    let mut sw = Sweep {
        m,
        scaled: Scaled::new(m, absorbing),
        absorbing: absorbing.clone(),
        initial,
        pair_state,
        float: FloatMdp::new(m),
        last: vec![0; n],
        raw: HashMap::new(),
        policies: HashMap::new(),
        ranges: HashMap::new(),
        poly_ids: HashMap::new(),
        stats: SweepStats::default(),
    };
    let mut step = StepFn {
        points: Vec::new(),
        at: Vec::new(),
        between: Vec::new(),
    };
    let mut frontier: Option<Root> = None;
    loop {
        let (adv, end) = sw.optimal_right_of(&frontier)?;
        // Every root in (frontier, end]: the optimal set grows there.
        let mut events: Vec<(Root, usize)> = Vec::new();
        for (i, sg) in adv.signs.iter().enumerate() {
            for r in &sg.roots[sg.gap_after(&frontier)..] {
                if end
                    .as_ref()
                    .is_some_and(|e| cmp_roots(r, e) == Ordering::Greater)
                {
                    break;
                }
                events.push((r.clone(), i));
            }
        }
        events.sort_by(|x, y| cmp_roots(&x.0, &y.0).then(x.1.cmp(&y.1)));
        let zero: Vec<u8> = sw.mask(
            (0..adv.pair_sign.len() as u32).filter(|&k| adv.pair_sign[k as usize].is_none()),
            &vec![0u8; n],
        );
        let zero_range = sw.range(&zero)?;
        let mut i = 0;
        while i < events.len() {
            let mut j = i + 1;
            while j < events.len() && cmp_roots(&events[i].0, &events[j].0) == Ordering::Equal {
                j += 1;
            }
            let optimal = sw.mask(
                events[i..j]
                    .iter()
                    .flat_map(|e| adv.pairs[e.1].iter().copied()),
                &zero,
            );
            let mut root = events[i].0.clone();
            for e in &events[i + 1..j] {
                if e.0.poly() != root.poly() {
                    root = root.shrink_to_gcd(e.0.poly());
                }
            }
            step.between.push(zero_range.clone());
            step.at.push(sw.range(&optimal)?);
            step.points.push(root);
            i = j;
        }
        match end {
            None => {
                step.between.push(zero_range);
                break;
            }
            Some(e) => frontier = Some(e),
        }
    }
    Ok((step.compress(), sw.stats))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rational::q;

    #[test]
    fn simplest_rationals() {
        assert_eq!(simplest(&q(0, 1), &q(1, 1)), q(1, 2));
        assert_eq!(simplest(&q(1, 2), &q(1, 1)), q(2, 3));
        assert_eq!(simplest(&q(0, 1), &q(1, 10)), q(1, 11));
        assert_eq!(simplest(&q(3, 10), &q(4, 10)), q(1, 3));
        let (a, b) = (q(61803, 100000), q(61804, 100000));
        let x = simplest(&a, &b);
        assert!(a < x && x < b);
    }
}
