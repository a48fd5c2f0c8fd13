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
//! The parts: [`values`] (the policy's values as hash-consed rational functions), [`signs`]
//! (each advantage polynomial's roots and signs on `(0, 1)`, the germs at the frontier) and
//! [`super::germ_pi`] (policy iteration on germs, re-examining only what a switch or a
//! frontier move can change).
//!
//! # Complexity
//! Per pivot round: the policy-upstream `U` of the switched states gets new value classes
//! (one hash look-up each, one polynomial step per class new to the run) and only the pairs
//! into or out of a state of `U` get new advantages (one look-up each, one polynomial product
//! per advantage new to the run) ([`super::germ_pi`]). Per distinct advantage polynomial, once
//! per run (shared across components through [`RootCache`]): root isolation. Per frontier:
//! one pass over the distinct advantages of the policy for the next root where one turns
//! positive, and the pairs of the advantages with a root passed over. Pivot rounds: one or a
//! few per breakpoint of a canonical optimal policy. A "run" is a [`GammaSweeper`]: every
//! component analysed with the same rewards shares its classes and advantages, so those
//! costs are paid once per task and reward row, not once per component; numerators whose
//! coefficients fit machine words cost O(degree) word operations ([`small`]).

mod signs;
mod small;
mod values;

use std::cmp::Ordering;
use std::sync::Arc;

use num_bigint::BigInt;
use num_rational::BigRational;
use num_traits::{One, Zero};

use self::signs::{Adv, Frontier, PolyCache, PolyInfo};
use self::values::{Values, TERMINAL};
use super::germ_pi::{GermAlgebra, GermPi};
use super::poly::Root;
use super::{solve, DetMdp, Method, SolveError, TerminalValues};
use crate::rational::Gamma;
pub(crate) use signs::separate_and_sign;
pub use signs::{cmp_roots, RootCache};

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

/// What a sweep in gamma keeps from one component to the next: the value classes, the
/// advantage memo and the numbered advantage polynomials of one set of rewards. Every one
/// is a function of the rewards alone (not of the component), so components that share
/// rewards (every component of a task, for one reward row) share them; each component
/// still numbers its polynomials itself, in the order it meets them ([`Sweep::local_key`]),
/// so a sweep does exactly what it would do alone.
pub struct GammaSweeper<'a> {
    reward_values: Vec<BigRational>,
    absorbing: BigRational,
    values: Values,
    polys: PolyCache<'a>,
    /// Per polynomial id of `polys`: the stamp of the component that last met it and its
    /// id in that component.
    to_local: Vec<(u32, u32)>,
    stamp: u32,
}

impl<'a> GammaSweeper<'a> {
    /// An empty sweeper for components paying `reward_values` whose terminals are worth
    /// `absorbing / (1 - gamma)`, with root structures shared through `roots`.
    pub fn new(
        reward_values: &[BigRational],
        absorbing: &BigRational,
        roots: &'a RootCache,
    ) -> GammaSweeper<'a> {
        GammaSweeper {
            reward_values: reward_values.to_vec(),
            absorbing: absorbing.clone(),
            values: Values::new(reward_values, absorbing),
            polys: PolyCache::new(roots),
            to_local: Vec::new(),
            stamp: 0,
        }
    }

    /// [`analyse_gamma_with`] of `mdp` (the sweeper's terminal values), reusing what earlier
    /// components computed; a component with other rewards first empties the sweeper.
    ///
    /// # Errors
    /// [`SolveError::Mdp`] for a malformed MDP.
    pub fn analyse(&mut self, mdp: &DetMdp) -> Result<ParamAnalysis, SolveError> {
        mdp.validate()?;
        if mdp.reward_values != self.reward_values {
            *self = GammaSweeper::new(&mdp.reward_values, &self.absorbing, self.polys.shared);
        }
        self.stamp += 1;
        let absorbing = self.absorbing.clone();
        let mut sw = Sweep {
            shared: self,
            local: Vec::new(),
            max_degree: 0,
            frontier: Frontier::start(),
        };
        sweep(mdp, &absorbing, &mut sw)
    }
}

/// The value algebra of the sweep in gamma of one component at its frontier.
struct Sweep<'s, 'a> {
    shared: &'s mut GammaSweeper<'a>,
    /// Root structures by this component's polynomial ids.
    local: Vec<Arc<PolyInfo>>,
    max_degree: usize,
    frontier: Frontier,
}

impl Sweep<'_, '_> {
    /// The component's key of the sweeper's advantage key `key`: polynomials are numbered
    /// in the order this component meets them, as a sweeper of its own would number them.
    fn local_key(&mut self, key: u32) -> u32 {
        let Adv::Poly { id, flip } = Adv::of_key(key) else {
            return key;
        };
        let sh = &mut *self.shared;
        let g = id as usize;
        if sh.to_local.len() <= g {
            sh.to_local.resize(sh.polys.infos.len().max(g + 1), (0, 0));
        }
        if sh.to_local[g].0 != sh.stamp {
            sh.to_local[g] = (sh.stamp, self.local.len() as u32);
            self.local.push(sh.polys.infos[g].clone());
            self.max_degree = self.max_degree.max(sh.polys.degrees[g]);
        }
        Adv::Poly {
            id: sh.to_local[g].1,
            flip,
        }
        .key()
    }
}

impl GermAlgebra for Sweep<'_, '_> {
    fn terminal(&self) -> u32 {
        TERMINAL
    }

    fn tree(&mut self, r: u16, next: u32) -> u32 {
        self.shared.values.tree(r, next)
    }

    fn cycle(&mut self, seq: &[u16], out: &mut Vec<u32>) {
        self.shared.values.cycle(seq, out);
    }

    fn advantage(&mut self, cs: u32, r: u16, ct: u32) -> u32 {
        let sh = &mut *self.shared;
        let key = match sh.values.adv.get(&(cs, r, ct)) {
            Some(&key) => key,
            None => {
                let adv = match sh.values.advantage_small(cs, r, ct) {
                    Some(words) => sh.polys.classify_small(words),
                    None => None,
                };
                let adv = adv.unwrap_or_else(|| sh.polys.classify(sh.values.advantage(cs, r, ct)));
                let key = adv.key();
                sh.values.adv.insert((cs, r, ct), key);
                key
            }
        };
        self.local_key(key)
    }

    fn is_zero(&self, id: u32) -> bool {
        id == Adv::Zero.key()
    }

    fn germ(&mut self, id: u32) -> Ordering {
        self.frontier.germ(id, &self.local)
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
    GammaSweeper::new(&mdp.reward_values, absorbing, roots).analyse(mdp)
}

/// The sweep of one (validated) component.
fn sweep(
    mdp: &DetMdp,
    absorbing: &BigRational,
    sw: &mut Sweep,
) -> Result<ParamAnalysis, SolveError> {
    let (mut pi, samples) = first_policy(mdp, absorbing, sw)?;
    let mut breakpoints: Vec<Breakpoint> = Vec::new();
    let mut pieces: Vec<Vec<u8>> = Vec::new();
    loop {
        // Policy iteration on the germ right of the frontier f: for all gamma in (f, f + eps)
        // the signs are those of the gaps after f, so this is exact policy iteration at any
        // such gamma, and it ends with a policy optimal on (f, f + eps).
        pi.improve(mdp, sw);
        let b = next_positive_root(&pi, sw);
        // Root events in (frontier, b]: every root of a nonzero advantage there, with its
        // advantage key and the key's first pair (the order in which ties are reported).
        let mut events: Vec<(Root, u32, u32)> = Vec::new();
        let mut passed: Vec<u32> = Vec::new();
        for &key in pi.live() {
            let Adv::Poly { id, .. } = Adv::of_key(key) else {
                continue;
            };
            let info = &sw.local[id as usize];
            let first = sw.frontier.gap(id, info);
            let before = events.len();
            for r in &info.roots[first..] {
                if b.as_ref()
                    .is_some_and(|b| cmp_roots(r, b) == Ordering::Greater)
                {
                    break;
                }
                events.push((r.clone(), key, 0));
            }
            if events.len() > before {
                let first_pair = *pi.pairs_of(key).iter().min().expect("a live key has pairs");
                for e in &mut events[before..] {
                    e.2 = first_pair;
                }
                passed.push(key);
            }
        }
        events.sort_by(|x, y| cmp_roots(&x.0, &y.0).then(x.2.cmp(&y.2)));
        let na = mdp.n_actions;
        let zero_mask = pi.zero_mask().to_vec();
        let mut i = 0;
        while i < events.len() {
            let mut j = i + 1;
            while j < events.len() && cmp_roots(&events[i].0, &events[j].0) == Ordering::Equal {
                j += 1;
            }
            let mut optimal = zero_mask.clone();
            for e in &events[i..j] {
                for &k in pi.pairs_of(e.1) {
                    optimal[k as usize / na] |= 1 << (k as usize % na);
                }
            }
            let mut root = events[i].0.clone();
            // A smaller polynomial for the same number: the gcd of the group's polynomials.
            for e in &events[i + 1..j] {
                if e.0.poly() != root.poly() {
                    root = root.shrink_to_gcd(e.0.poly());
                }
            }
            pieces.push(zero_mask.clone());
            breakpoints.push(Breakpoint { root, optimal });
            i = j;
        }
        match b {
            None => {
                pieces.push(zero_mask);
                break;
            }
            Some(b) => {
                // Only the advantages with a root in (f, b] can change their germ.
                sw.frontier.advance(b);
                pi.regerm(sw, &passed);
            }
        }
    }
    Ok(ParamAnalysis {
        breakpoints,
        pieces,
        stats: ParamStats {
            samples,
            polys: sw.local.len(),
            max_degree: sw.max_degree,
        },
    })
}

/// The sweep's first policy: the certified solver's at `x0 = 2^-SAMPLE_BITS` (the lowest
/// optimal action of every state), with the number of certified solves it took.
///
/// The same policy is usually found without the solver: policy iteration on the germs right
/// of 0 (from the expert policy) gives a policy optimal on `(0, eps)`; when none of its
/// advantages has a root in `(0, x0]`, it stays optimal up to `x0` with the same optimal
/// sets there (its identically-zero advantages), so the lowest of those is the solver's
/// answer at `x0`. Otherwise the solver runs.
fn first_policy(
    mdp: &DetMdp,
    absorbing: &BigRational,
    sw: &mut Sweep,
) -> Result<(GermPi, usize), SolveError> {
    let x0 = BigRational::new(BigInt::one(), BigInt::one() << SAMPLE_BITS as usize);
    let mut pi = GermPi::new(mdp, mdp.expert_policy(), sw);
    pi.improve(mdp, sw);
    let root_up_to_x0 = pi.live().iter().any(|&key| match Adv::of_key(key) {
        Adv::Zero => false,
        Adv::Poly { id, .. } => sw.local[id as usize]
            .roots
            .first()
            .is_some_and(|r| r.cmp_rational(&x0) != Ordering::Greater),
    });
    if !root_up_to_x0 {
        let moves: Vec<(u32, u8)> = pi
            .zero_mask()
            .iter()
            .zip(pi.policy())
            .enumerate()
            .filter_map(|(s, (&z, &a))| {
                let lowest = z.trailing_zeros() as u8;
                (lowest != a).then_some((s as u32, lowest))
            })
            .collect();
        pi.switch(mdp, sw, &moves);
        return Ok((pi, 0));
    }
    let terminal = if absorbing.is_zero() {
        TerminalValues::zero()
    } else {
        TerminalValues::absorbing(&x0, absorbing)
    };
    let g0 = Gamma::new(x0).expect("2^-SAMPLE_BITS lies in (0, 1)");
    let policy = solve(mdp, &g0, &terminal, Method::ExactPolicyCertificate)?.policy;
    Ok((GermPi::new(mdp, policy, sw), 1))
}

/// The right end of the range where the (stable) policy stays optimal: the first root above
/// the frontier after which one of its advantages is positive (`None`: it is optimal up to 1).
fn next_positive_root(pi: &GermPi, sw: &mut Sweep) -> Option<Root> {
    let mut b: Option<Root> = None;
    for &key in pi.live() {
        let Adv::Poly { id, flip } = Adv::of_key(key) else {
            continue;
        };
        let info = &sw.local[id as usize];
        let first = sw.frontier.gap(id, info);
        for j in first..info.roots.len() {
            if info.gap_sign(flip, j + 1) == Ordering::Greater {
                if b.as_ref()
                    .is_none_or(|bb| cmp_roots(&info.roots[j], bb) == Ordering::Less)
                {
                    b = Some(info.roots[j].clone());
                }
                break;
            }
        }
    }
    b
}
