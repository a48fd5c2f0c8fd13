//! Parametric analysis in the discount factor: every `gamma` in `(0, 1)` where the set of
//! optimal policies of a deterministic component changes, exactly and completely.
//!
//! For a fixed stationary deterministic policy, each state's value is a rational function of
//! `gamma` (a path sum ending in a terminal or in a cycle, `sum_{t<k} g^t r_t + g^k C / (1 -
//! g^L)`), so every action's advantage `r + g V(next) - V(s)` is a rational function whose
//! denominator, a product of `D (1 - g^L)` factors, is positive on `(0, 1)`; its sign is the sign
//! of an integer polynomial `N(g)` ([`super::poly`]).
//!
//! **Sweep.** Left to right over `(0, 1)`, with a frontier `f` (first 0) below which
//! everything is decided. Each advantage polynomial's roots are isolated once, with its sign on
//! every gap between them, so its sign on `(f, f + eps)` for every small enough `eps` (its
//! *germ* right of `f`) is read off where `f` falls among its roots. Policy iteration on these
//! germs (switch every state to an action whose advantage is positive right of `f`) is exact
//! policy iteration at any gamma in `(f, f + eps)`, so it ends with a policy `pi` optimal there.
//! `pi` stays optimal up to `b`, the first root above `f` after which one of its advantages
//! turns positive; `(f, b]` is covered and the frontier moves to `b`. Inside `(f, b]` every
//! `N` is `<= 0`, so the optimal set is `Z` (the actions whose `N` is identically zero: ties
//! for every gamma) on every open gap, and `Z` plus the actions whose `N` vanishes at a root in
//! `(f, b]` at that root. Every breakpoint of the optimal set is thus a root of some `N`, and
//! none can be missed: the result is complete by construction.
//!
//! This is policy iteration in the classical parametric form (Smallwood 1966; Hordijk, Dekker
//! and Kallenberg 1985): it pivots at the algebraic breakpoint itself, from the policy optimal
//! just left of it, so only the first policy comes from the certified fixed-gamma solver (at
//! `2^-SAMPLE_BITS`); all later arithmetic is on integer polynomials and isolated roots.
//!
//! # Complexity
//! Per pivot step: O(n_states) hash-consed polynomial steps for the policy's values (one per
//! new value class), one advantage polynomial per new (class, reward, class) key, root
//! isolation of each distinct polynomial once per run (shared across components through
//! [`RootCache`]), and one location of the frontier among each distinct polynomial's roots.
//! Pivot steps: one or a few per breakpoint of a canonical optimal policy.

use std::cmp::Ordering;
use std::collections::HashMap;
use std::sync::{Arc, Mutex};

use num_bigint::BigInt;
use num_integer::Integer;
use num_rational::BigRational;
use num_traits::{One, Zero};

use super::exact_eval::FxBuild;
use super::policy_graph::{evaluation_order, Step};
use super::poly::{Poly, Root};
use super::{solve, DetMdp, Method, Next, SolveError, TerminalValues};
use crate::rational::Gamma;

/// Bits to which every root is refined right after isolation (then most comparisons are
/// decided by disjoint intervals, without a gcd).
const ROOT_BITS: u32 = 40;

/// The first policy is the certified solver's at `2^-SAMPLE_BITS`.
const SAMPLE_BITS: u32 = 40;

/// [`ParamAnalysis`] in the discount factor.
pub type GammaAnalysis = ParamAnalysis;

/// One breakpoint of the optimal policy set (in gamma, or in another parameter).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Breakpoint {
    /// The discount factor, exactly.
    pub root: Root,
    /// Bitmask of the optimal actions per state at exactly this discount factor.
    pub optimal: Vec<u8>,
}

/// Counters of one [`analyse_gamma`] run.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ParamStats {
    /// Rational samples solved with the certified solver (one per run: the first policy).
    pub samples: usize,
    /// Distinct advantage polynomials (normalized) whose roots were isolated.
    pub polys: usize,
    /// Largest degree among them.
    pub max_degree: usize,
}

/// The optimal policy sets of one component as a function of one parameter (the discount
/// factor here, DAC's absorbing reward in [`super::absorbing_window`]).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ParamAnalysis {
    /// Every discount factor in `(0, 1)` where the optimal set changes, increasing.
    pub breakpoints: Vec<Breakpoint>,
    /// `pieces[i]`: the optimal sets on the open interval between breakpoint `i - 1` and
    /// breakpoint `i` (with 0 and 1 as the outer ends); `breakpoints.len() + 1` entries.
    pub pieces: Vec<Vec<u8>>,
    /// Counters.
    pub stats: ParamStats,
}

impl ParamAnalysis {
    /// The Blackwell-optimal actions: the optimal sets on the last piece, i.e. for every gamma
    /// above the last breakpoint (and below 1).
    pub fn blackwell(&self) -> &[u8] {
        self.pieces.last().expect("at least one piece")
    }

    /// The optimal sets at a rational value of the parameter.
    pub fn optimal_at(&self, x: &BigRational) -> &[u8] {
        for (i, b) in self.breakpoints.iter().enumerate() {
            match b.root.cmp_rational(x) {
                Ordering::Greater => return &self.pieces[i],
                Ordering::Equal => return &b.optimal,
                Ordering::Less => {}
            }
        }
        self.pieces.last().expect("at least one piece")
    }

    /// The optimal sets as gamma tends to 0 from above (the first piece).
    pub fn myopic(&self) -> &[u8] {
        &self.pieces[0]
    }
}

/// The sign of an advantage polynomial on `(0, 1)`, summarised.
#[derive(Clone, Debug)]
struct PolyInfo {
    /// Roots in `(0, 1)`, increasing, refined and separated so that `roots[i].hi <
    /// roots[i+1].lo`.
    roots: Vec<Root>,
    /// Sign of the (normalized) polynomial on each gap: before root 0, between roots, after
    /// the last.
    gaps: Vec<Ordering>,
}

/// Sign of an advantage: identically zero, or the normalized polynomial (index) times a sign.
#[derive(Clone, Copy, Debug)]
enum Adv {
    Zero,
    Poly { id: u32, flip: bool },
}

/// Root structures of advantage polynomials shared by many analyses (e.g. every component of
/// a task, analysed in parallel): the same advantage polynomials recur across layouts, and a
/// polynomial's roots do not depend on where it came from, so sharing never changes a result.
#[derive(Default)]
pub struct RootCache {
    map: Mutex<HashMap<Poly, Arc<PolyInfo>, FxBuild>>,
}

impl RootCache {
    /// An empty cache.
    pub fn new() -> RootCache {
        RootCache::default()
    }

    fn get(&self, p: &Poly) -> Arc<PolyInfo> {
        if let Some(i) = self.map.lock().expect("cache lock").get(p) {
            return i.clone();
        }
        // Isolate outside the lock; a concurrent duplicate computes the same value.
        let info = Arc::new(poly_info(p));
        self.map
            .lock()
            .expect("cache lock")
            .entry(p.clone())
            .or_insert(info)
            .clone()
    }
}

/// The polynomials of one analysis, numbered, with their shared root structures.
struct PolyCache<'a> {
    shared: &'a RootCache,
    index: HashMap<Poly, u32, FxBuild>,
    infos: Vec<Arc<PolyInfo>>,
    max_degree: usize,
}

impl PolyCache<'_> {
    fn classify(&mut self, n: Poly) -> Adv {
        if n.is_zero() {
            return Adv::Zero;
        }
        let norm = n.normalized();
        let flip = norm != n.primitive();
        if let Some(&id) = self.index.get(&norm) {
            return Adv::Poly { id, flip };
        }
        self.max_degree = self.max_degree.max(norm.degree().unwrap_or(0));
        let info = self.shared.get(&norm);
        let id = self.infos.len() as u32;
        self.infos.push(info);
        self.index.insert(norm, id);
        Adv::Poly { id, flip }
    }
}

fn half() -> BigRational {
    BigRational::new(BigInt::one(), BigInt::from(2))
}

/// Isolates, refines and separates the roots of `p`, and finds its sign on every gap.
fn poly_info(p: &Poly) -> PolyInfo {
    let mut roots = p.roots_unit();
    for r in roots.iter_mut() {
        r.refine_bits(ROOT_BITS);
    }
    let zero = BigRational::zero();
    let one = BigRational::one();
    // Separate: strictly positive first lo, strictly increasing, last hi below 1.
    if let Some(r) = roots.first_mut() {
        while r.lo() <= &zero {
            r.bisect();
        }
    }
    if let Some(r) = roots.last_mut() {
        while r.hi() >= &one {
            r.bisect();
        }
    }
    for i in 1..roots.len() {
        let (a, b) = roots.split_at_mut(i);
        let (x, y) = (&mut a[i - 1], &mut b[0]);
        while x.hi() >= y.lo() {
            if x.hi() - x.lo() >= y.hi() - y.lo() && x.as_rational().is_none() {
                x.bisect();
            } else {
                y.bisect();
            }
        }
    }
    let mut gaps = Vec::with_capacity(roots.len() + 1);
    if roots.is_empty() {
        gaps.push(p.sign_at(&half()));
    } else {
        gaps.push(p.sign_at(&(roots[0].lo() * half())));
        for i in 0..roots.len() {
            let right = roots.get(i + 1).map_or(one.clone(), |r| r.lo().clone());
            let pt = (roots[i].hi() + right) * half();
            gaps.push(p.sign_at(&pt));
        }
    }
    PolyInfo { roots, gaps }
}

/// Exact comparison of two roots without mutating them (refines clones if needed).
pub fn cmp_roots(a: &Root, b: &Root) -> Ordering {
    if let Some(o) = a.cmp_approx(b) {
        return o;
    }
    match (a.as_rational(), b.as_rational()) {
        (Some(x), Some(y)) => return x.cmp(y),
        (Some(x), None) => return b.cmp_rational(x).reverse(),
        (None, Some(y)) => return a.cmp_rational(y),
        (None, None) => {}
    }
    if let Some(o) = a.cmp_approx(b) {
        return o;
    }
    // Each root lies strictly inside its open interval.
    if a.hi() <= b.lo() {
        return Ordering::Less;
    }
    if b.hi() <= a.lo() {
        return Ordering::Greater;
    }
    a.clone().cmp(&mut b.clone())
}

/// Every value polynomial met so far, as `n(g) / (D B_L(g))` with `B_0 = 1`, `B_L = 1 - g^L`,
/// interned: equal values get one id across all samples of a run, so the value of a tree
/// state (`r + g * next`), of a cycle position (its rotated reward sequence) and every
/// advantage are computed once per run, not once per sample.
#[derive(Default)]
struct Interner {
    values: Vec<(Poly, usize)>,
    index: HashMap<(Poly, usize), u32, FxBuild>,
    tree: HashMap<(u16, u32), u32, FxBuild>,
    cycles: HashMap<Vec<u16>, Vec<u32>, FxBuild>,
    adv: HashMap<(u32, u16, u32), Adv, FxBuild>,
}

impl Interner {
    fn intern(&mut self, v: (Poly, usize)) -> u32 {
        if let Some(&id) = self.index.get(&v) {
            return id;
        }
        let id = self.values.len() as u32;
        self.values.push(v.clone());
        self.index.insert(v, id);
        id
    }
}

/// Integer scaling of rewards and the absorbing terminal value.
struct Scaled {
    rewards: Vec<BigInt>,
    /// `(numerator, L)` of the terminal value `absorbing / (1 - g)` (or 0).
    terminal: (Poly, usize),
    b: Vec<Poly>,
}

impl Scaled {
    fn new(mdp: &DetMdp, absorbing: &BigRational) -> Scaled {
        let mut den = BigInt::one();
        for v in mdp.reward_values.iter().chain(std::iter::once(absorbing)) {
            den = den.lcm(v.denom());
        }
        let scale = |v: &BigRational| v.numer() * (&den / v.denom());
        let terminal = if absorbing.is_zero() {
            (Poly::zero(), 0)
        } else {
            (Poly::constant(scale(absorbing)), 1)
        };
        Scaled {
            rewards: mdp.reward_values.iter().map(scale).collect(),
            terminal,
            b: vec![Poly::constant(BigInt::one())],
        }
    }

    fn b(&mut self, l: usize) -> &Poly {
        while self.b.len() <= l {
            let k = self.b.len();
            self.b.push(Poly::one_minus_x_pow(k));
        }
        &self.b[l]
    }

    /// Numerator of `r + g * next` over the same root.
    fn step(&mut self, r: u16, next: &(Poly, usize)) -> (Poly, usize) {
        let a = self.rewards[r as usize].clone();
        let head = self.b(next.1).scale(&a);
        (head.add(&next.0.shift(1)), next.1)
    }
}

/// The interned value id of every state under `policy` (terminals: the id of `terminal`).
fn param_values(
    mdp: &DetMdp,
    sc: &mut Scaled,
    it: &mut Interner,
    terminal: u32,
    policy: &[u8],
) -> Vec<u32> {
    let order = evaluation_order(mdp, policy);
    let mut class = vec![u32::MAX; mdp.n_states];
    let r_idx = |s: usize| mdp.reward_index(s, policy[s] as usize);
    for step in &order.steps {
        match *step {
            Step::Tree(s) => {
                let s = s as usize;
                let nc = match mdp.next(s, policy[s] as usize) {
                    Next::State(t) => class[t as usize],
                    Next::Terminal(_) => terminal,
                };
                let key = (r_idx(s), nc);
                class[s] = match it.tree.get(&key) {
                    Some(&c) => c,
                    None => {
                        let v = sc.step(key.0, &it.values[nc as usize].clone());
                        let c = it.intern(v);
                        it.tree.insert(key, c);
                        c
                    }
                };
            }
            Step::Cycle { start, len } => {
                let cyc = &order.cycle_states[start..start + len];
                let seq: Vec<u16> = cyc.iter().map(|&c| r_idx(c as usize)).collect();
                let ids = match it.cycles.get(&seq) {
                    Some(ids) => ids.clone(),
                    None => {
                        // Position 0: sum_k a_k g^k over 1 - g^len; earlier positions by steps.
                        let mut vals = vec![(Poly::zero(), len); len];
                        let n0 = Poly::new(
                            seq.iter()
                                .map(|&r| sc.rewards[r as usize].clone())
                                .collect(),
                        );
                        vals[0] = (n0, len);
                        for j in (1..len).rev() {
                            let next = vals[(j + 1) % len].clone();
                            vals[j] = sc.step(seq[j], &next);
                        }
                        let ids: Vec<u32> = vals.into_iter().map(|v| it.intern(v)).collect();
                        it.cycles.insert(seq, ids.clone());
                        ids
                    }
                };
                for (j, &c) in ids.iter().enumerate() {
                    class[cyc[j] as usize] = c;
                }
            }
        }
    }
    class
}

/// The advantage numerator of taking reward `r` into value `ct` from value `cs`.
fn advantage(sc: &mut Scaled, it: &Interner, cs: u32, r: u16, ct: u32) -> Poly {
    let (ns, ls) = &it.values[cs as usize];
    let t = &it.values[ct as usize];
    let lt = t.1;
    let (q, _) = sc.step(r, t);
    if *ls == lt {
        q.sub(ns)
    } else {
        let bs = sc.b(*ls).clone();
        let bt = sc.b(lt).clone();
        q.mul(&bs).sub(&ns.mul(&bt))
    }
}

/// The sign of an advantage on the gap after root `i` (gap 0 is before root 0).
fn gap_sign(info: &PolyInfo, flip: bool, gap: usize) -> Ordering {
    let s = info.gaps[gap];
    if flip {
        s.reverse()
    } else {
        s
    }
}

/// Where the frontier `f` (`None`: 0) lies among sorted roots: (number of roots below `f`,
/// `f` is one of them).
fn locate(roots: &[Root], f: Option<&Root>) -> (usize, bool) {
    let Some(f) = f else { return (0, false) };
    let mut below = 0;
    for r in roots {
        match cmp_roots(r, f) {
            Ordering::Less => below += 1,
            Ordering::Equal => return (below, true),
            Ordering::Greater => break,
        }
    }
    (below, false)
}

/// A policy's advantages seen just right of the frontier.
struct Germ {
    /// Value class of every state.
    class: Vec<u32>,
    /// Per `(s, a)`: its advantage.
    adv: Vec<Adv>,
    /// Bitmask per state of the identically-tied actions.
    zero_mask: Vec<u8>,
    /// Per distinct `(polynomial, flip)` met: the index of its first root above the frontier.
    first_above: Vec<((u32, bool), usize)>,
    /// Per state: an action whose advantage is positive just right of the frontier.
    improve: Vec<Option<u8>>,
}

/// Per polynomial id, where the current frontier lies among its roots (`below + on`), and
/// per `(id, flip)` the germ sign met in the current [`germ_at`] call; dense, reset by
/// generation stamps rather than by clearing.
#[derive(Default)]
struct Located {
    gap: Vec<(u32, usize)>,
    seen: Vec<(u32, Ordering)>,
    frontier_gen: u32,
    call_gen: u32,
}

/// The advantages of `policy` and their signs on `(f, f + eps)` for every small enough `eps`
/// (the sign on the gap after the frontier), located once per distinct polynomial. `prev` is
/// the previous pivot step's germ: a state whose class and successors' classes are unchanged
/// keeps its advantages without a lookup.
#[allow(clippy::too_many_arguments)]
fn germ_at(
    mdp: &DetMdp,
    sc: &mut Scaled,
    it: &mut Interner,
    terminal: u32,
    cache: &mut PolyCache,
    policy: &[u8],
    frontier: Option<&Root>,
    loc: &mut Located,
    prev: Option<&Germ>,
) -> Germ {
    let class = param_values(mdp, sc, it, terminal, policy);
    let na = mdp.n_actions;
    let mut adv = Vec::with_capacity(mdp.n_states * na);
    let mut zero_mask = vec![0u8; mdp.n_states];
    let mut improve = vec![None; mdp.n_states];
    let mut first_above = Vec::new();
    loc.call_gen += 1;
    for s in 0..mdp.n_states {
        let cs = class[s];
        for act in 0..na {
            let ct = match mdp.next(s, act) {
                Next::State(t) => class[t as usize],
                Next::Terminal(_) => terminal,
            };
            let reuse = prev.filter(|p| {
                p.class[s] == cs
                    && match mdp.next(s, act) {
                        Next::State(t) => p.class[t as usize] == ct,
                        Next::Terminal(_) => true,
                    }
            });
            let v = match reuse {
                Some(p) => p.adv[s * na + act],
                None => {
                    let r = mdp.reward_index(s, act);
                    let key = (cs, r, ct);
                    match it.adv.get(&key) {
                        Some(&v) => v,
                        None => {
                            let v = cache.classify(advantage(sc, it, cs, r, ct));
                            it.adv.insert(key, v);
                            v
                        }
                    }
                }
            };
            adv.push(v);
            match v {
                Adv::Zero => zero_mask[s] |= 1 << act,
                Adv::Poly { id, flip } => {
                    let k = 2 * id as usize + usize::from(flip);
                    if loc.seen.len() <= k {
                        loc.seen
                            .resize(2 * cache.infos.len() + 2, (0, Ordering::Equal));
                        loc.gap.resize(cache.infos.len() + 1, (0, 0));
                    }
                    let sign = if loc.seen[k].0 == loc.call_gen {
                        loc.seen[k].1
                    } else {
                        let info = &cache.infos[id as usize];
                        let g = &mut loc.gap[id as usize];
                        if g.0 != loc.frontier_gen {
                            let (below, on) = locate(&info.roots, frontier);
                            *g = (loc.frontier_gen, below + usize::from(on));
                        }
                        let gap = g.1;
                        first_above.push(((id, flip), gap));
                        let sign = gap_sign(info, flip, gap);
                        loc.seen[k] = (loc.call_gen, sign);
                        sign
                    };
                    if sign == Ordering::Greater && improve[s].is_none() {
                        improve[s] = Some(act as u8);
                    }
                }
            }
        }
    }
    Germ {
        class,
        adv,
        zero_mask,
        first_above,
        improve,
    }
}

/// Exactly every discount factor in `(0, 1)` where the optimal policy set of `mdp` changes,
/// with the optimal sets on and between them.
///
/// Every terminal is worth `absorbing / (1 - gamma)` (DAC's absorbing state paying
/// `absorbing` per step; pass 0 for the plain tasks), as in [`TerminalValues::absorbing`].
///
/// # Errors
/// [`SolveError::Mdp`] for a malformed MDP.
///
/// # Complexity
/// See the module docs.
pub fn analyse_gamma(mdp: &DetMdp, absorbing: &BigRational) -> Result<ParamAnalysis, SolveError> {
    analyse_gamma_with(mdp, absorbing, &RootCache::new())
}

/// [`analyse_gamma`] with root structures shared through `roots` (same result, less work
/// when many components with similar structure are analysed).
pub fn analyse_gamma_with(
    mdp: &DetMdp,
    absorbing: &BigRational,
    roots: &RootCache,
) -> Result<ParamAnalysis, SolveError> {
    mdp.validate()?;
    let mut sc = Scaled::new(mdp, absorbing);
    let mut cache = PolyCache {
        shared: roots,
        index: HashMap::default(),
        infos: Vec::new(),
        max_degree: 0,
    };
    let mut it = Interner::default();
    let terminal_id = it.intern(sc.terminal.clone());
    let mut stats = ParamStats::default();
    let terminal = |g: &BigRational| {
        if absorbing.is_zero() {
            TerminalValues::zero()
        } else {
            TerminalValues::absorbing(g, absorbing)
        }
    };
    // One certified solve, near 0; every later policy comes from pivoting.
    let x0 = BigRational::new(BigInt::one(), BigInt::one() << SAMPLE_BITS as usize);
    stats.samples += 1;
    let g0 = Gamma::new(x0.clone()).expect("2^-SAMPLE_BITS lies in (0, 1)");
    let mut policy = solve(mdp, &g0, &terminal(&x0), Method::ExactPolicyCertificate)?.policy;
    let mut breakpoints: Vec<Breakpoint> = Vec::new();
    let mut pieces: Vec<Vec<u8>> = Vec::new();
    // The covered range is (0, frontier]; None is 0.
    let mut frontier: Option<Root> = None;
    let mut loc = Located::default();
    let mut last: Option<Germ> = None;
    loop {
        // Policy iteration on the germ right of the frontier: for all gamma in (f, f + eps)
        // the signs are those of the gaps after f, so this is exact policy iteration at any
        // such gamma, and it ends with a policy optimal on (f, f + eps).
        loc.frontier_gen += 1;
        // The policy is the last frontier's: its classes and advantages carry over.
        let mut prev: Option<Germ> = last.take();
        let iv = loop {
            let g = germ_at(
                mdp,
                &mut sc,
                &mut it,
                terminal_id,
                &mut cache,
                &policy,
                frontier.as_ref(),
                &mut loc,
                prev.as_ref(),
            );
            if g.improve.iter().all(Option::is_none) {
                break g;
            }
            for (p, a) in policy.iter_mut().zip(&g.improve) {
                if let Some(a) = a {
                    *p = *a;
                }
            }
            prev = Some(g);
        };
        // Right end: the first root above f after which some advantage is positive.
        let mut b: Option<Root> = None;
        for &((id, flip), first) in &iv.first_above {
            let info = &cache.infos[id as usize];
            for j in first..info.roots.len() {
                if gap_sign(info, flip, j + 1) == Ordering::Greater {
                    if b.as_ref()
                        .is_none_or(|bb| cmp_roots(&info.roots[j], bb) == Ordering::Less)
                    {
                        b = Some(info.roots[j].clone());
                    }
                    break;
                }
            }
        }
        // Root events in (frontier, b]: every root of a nonzero advantage there.
        let mut events: Vec<(Root, u32, bool)> = Vec::new();
        for &((id, flip), first) in &iv.first_above {
            for r in &cache.infos[id as usize].roots[first..] {
                if b.as_ref()
                    .is_some_and(|b| cmp_roots(r, b) == Ordering::Greater)
                {
                    break;
                }
                events.push((r.clone(), id, flip));
            }
        }
        events.sort_by(|x, y| cmp_roots(&x.0, &y.0));
        let na = mdp.n_actions;
        let mut i = 0;
        while i < events.len() {
            let mut j = i + 1;
            while j < events.len() && cmp_roots(&events[i].0, &events[j].0) == Ordering::Equal {
                j += 1;
            }
            let ids: Vec<(u32, bool)> = events[i..j].iter().map(|e| (e.1, e.2)).collect();
            let mut optimal = iv.zero_mask.clone();
            for (k, v) in iv.adv.iter().enumerate() {
                if let Adv::Poly { id, flip } = *v {
                    if ids.contains(&(id, flip)) {
                        optimal[k / na] |= 1 << (k % na);
                    }
                }
            }
            let mut root = events[i].0.clone();
            // A smaller polynomial for the same number: the gcd of the group's polynomials.
            for e in &events[i + 1..j] {
                if e.0.poly() != root.poly() {
                    root = root.shrink_to_gcd(e.0.poly());
                }
            }
            pieces.push(iv.zero_mask.clone());
            breakpoints.push(Breakpoint { root, optimal });
            i = j;
        }
        match b {
            None => {
                pieces.push(iv.zero_mask);
                break;
            }
            Some(b) => {
                frontier = Some(b);
                last = Some(iv);
            }
        }
    }
    stats.polys = cache.infos.len();
    stats.max_degree = cache.max_degree;
    Ok(ParamAnalysis {
        breakpoints,
        pieces,
        stats,
    })
}
