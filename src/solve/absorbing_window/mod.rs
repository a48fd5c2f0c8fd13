//! DAC's absorbing reward as a parameter: at a fixed rational gamma, every breakpoint of the
//! optimal policy set over all real absorbing rewards per step `r_abs`, exactly (rationals);
//! and the same sweep in any parameter entering the rewards and terminals affinely
//! ([`analyse_affine`]: the direction of a two-valued reward, for `phase`).
//!
//! DAC's terminals are worth `r_abs / (1 - gamma)` ([`TerminalValues::absorbing`]), so for a
//! fixed policy every value is affine in `r_abs`, `V(s) = c0(s) + c1(s) r_abs`, and so is every
//! advantage `A0 + A1 r_abs`. The region where a policy is optimal is then an intersection of
//! half-lines, a closed interval `[a, b]` with rational (or infinite) ends `-A0 / A1`.
//!
//! **Sweep.** One float solve at `r_abs = 0`, made optimal on `(0, eps)` by policy iteration on
//! the germs right of 0; from there intervals are chained rightwards
//! to `+inf` and leftwards to `-inf` by parametric policy iteration: at an interval end `f`,
//! the sign of an advantage just beyond `f` is the sign of `A(f)`, or of `±A1` where `A(f) = 0`
//! (its *germ*), so policy iteration on germs is exact policy iteration at every `r_abs` in
//! `(f, f + eps)` and ends with the policy optimal there, whose interval starts at `f`. Inside
//! an interval the optimal set is the identically-tied actions (`A0 = A1 = 0`), and at its ends
//! the actions whose advantage vanishes there join; so the breakpoints are exactly the interval
//! ends, none can be missed, and every one is an exact rational.
//!
//! **Arithmetic** ([`arith`]): exact integers over a common denominator, never reduced until a
//! breakpoint is reported. **Pivoting** ([`super::germ_pi`]): a switch re-examines only the
//! states upstream of it, a move of the point only the advantages vanishing there.
//!
//! [`full_success_windows`] turns the summed success step function into the exact windows of
//! `r_abs` where every optimal policy succeeds from every start.
//!
//! # Complexity
//! One float solve. Per pivot round: new classes for the policy-upstream `U` of the
//! switched states and new advantages for the pairs into or out of `U` (one hash look-up
//! each; each class and advantage new to the run computed by O(1) big-integer products), one
//! germ per new advantage. Per interval: one pass over the distinct advantages of its policy
//! (its ends, the actions vanishing there). Pivot rounds: one or a few per interval of a
//! canonical optimal policy. A "run" is an [`AffineSweeper`]: components paying the same
//! rewards share its classes and advantages.

mod arith;
mod windows;

use std::cmp::Ordering;

use num_rational::BigRational;
use num_traits::{One, Signed, Zero};

use self::arith::{Arith, Frac, Side};
use super::germ_pi::GermPi;
use super::parametric::{Breakpoint, ParamAnalysis, ParamStats};
use super::poly::Root;
use super::{solve, DetMdp, Method, SolveError, TerminalValues};
use crate::rational::Gamma;
pub use windows::{full_success_windows, Window};

/// A stable policy's interval of optimality `[a, b]` (`None`: infinite) and its
/// identically-tied actions.
struct Interval {
    a: Option<Frac>,
    b: Option<Frac>,
    zero_mask: Vec<u8>,
}

/// The interval of a policy optimal somewhere, from its distinct advantages.
fn interval(pi: &GermPi, ar: &Arith) -> Interval {
    let (mut a, mut b): (Option<u32>, Option<u32>) = (None, None);
    for &id in pi.live() {
        let v = ar.adv_of(id);
        if v.a1.is_zero() {
            continue;
        }
        // A1 > 0: optimal only while r <= root; A1 < 0: while r >= root.
        if v.a1.is_positive() {
            if b.is_none_or(|x| ar.cmp_roots(id, x) == Ordering::Less) {
                b = Some(id);
            }
        } else if a.is_none_or(|x| ar.cmp_roots(id, x) == Ordering::Greater) {
            a = Some(id);
        }
    }
    Interval {
        a: a.map(|id| ar.root(id)),
        b: b.map(|id| ar.root(id)),
        zero_mask: pi.zero_mask().to_vec(),
    }
}

/// The optimal sets at `x`, one end of the stable policy's interval, and the advantages
/// vanishing there (the only ones whose germ differs beyond `x`).
fn mask_at(pi: &GermPi, ar: &Arith, na: usize, x: &Frac) -> (Vec<u8>, Vec<u32>) {
    let mut m = pi.zero_mask().to_vec();
    let mut vanishing = Vec::new();
    let xf = x.approx();
    for &id in pi.live() {
        if ar.adv_of(id).a1.is_zero() || !ar.vanishes_at(id, x, xf) {
            continue;
        }
        vanishing.push(id);
        for &k in pi.pairs_of(id) {
            m[k as usize / na] |= 1 << (k as usize % na);
        }
    }
    (m, vanishing)
}

/// Every breakpoint in `r_abs` (all reals) of the optimal policy set of `mdp` at `gamma`,
/// with the optimal sets on and between them. Breakpoints are [`Root::rational`]s.
///
/// # Errors
/// [`SolveError::Mdp`].
///
/// # Complexity
/// See the module docs.
pub fn analyse_absorbing(mdp: &DetMdp, gamma: &Gamma) -> Result<ParamAnalysis, SolveError> {
    AffineSweeper::absorbing(gamma, &mdp.reward_values).analyse(mdp)
}

/// The same sweep in any parameter `t` entering affinely: reward index `i` of `mdp` pays
/// `rewards[i].0 + rewards[i].1 * t` (`mdp.reward_values` is ignored) and every terminal is
/// worth `(terminal.0 + terminal.1 * t) / (1 - gamma)`, an absorbing state paying that per
/// step. Every breakpoint over all real `t`, exactly (rationals). [`analyse_absorbing`] is
/// `t = r_abs`; a two-valued reward's direction `(1, t)` is
/// `rewards = [(0, 1), (1, 0)]` (other pairs pay `t`, expert pairs 1).
///
/// # Errors
/// [`SolveError::Mdp`] for a malformed MDP or a `rewards` of the wrong length.
///
/// # Complexity
/// See the module docs.
pub fn analyse_affine(
    mdp: &DetMdp,
    gamma: &Gamma,
    rewards: &[(BigRational, BigRational)],
    terminal: &(BigRational, BigRational),
) -> Result<ParamAnalysis, SolveError> {
    AffineSweeper::new(gamma, rewards, terminal).analyse(mdp)
}

/// The sweep of [`analyse_affine`] for many components paying the same rewards: the exact
/// values and advantages are the rewards' alone, so components share them, each computed
/// once per sweeper rather than once per component (every component's result is the one
/// [`analyse_affine`] gives).
pub struct AffineSweeper {
    gamma: Gamma,
    rewards: Vec<(BigRational, BigRational)>,
    terminal: (BigRational, BigRational),
    ar: Arith,
}

impl AffineSweeper {
    /// A sweeper for [`analyse_affine`]'s parameters.
    pub fn new(
        gamma: &Gamma,
        rewards: &[(BigRational, BigRational)],
        terminal: &(BigRational, BigRational),
    ) -> AffineSweeper {
        AffineSweeper {
            gamma: gamma.clone(),
            rewards: rewards.to_vec(),
            terminal: terminal.clone(),
            ar: Arith::affine(gamma, rewards, terminal),
        }
    }

    /// A sweeper for [`analyse_absorbing`] of components paying `reward_values` (their own
    /// `reward_values` are then ignored).
    pub fn absorbing(gamma: &Gamma, reward_values: &[BigRational]) -> AffineSweeper {
        let rewards: Vec<(BigRational, BigRational)> = reward_values
            .iter()
            .map(|v| (v.clone(), BigRational::zero()))
            .collect();
        let terminal = (BigRational::zero(), BigRational::one());
        AffineSweeper::new(gamma, &rewards, &terminal)
    }

    /// The breakpoints of `mdp` in the sweeper's parameter ([`analyse_affine`]).
    ///
    /// # Errors
    /// [`SolveError::Mdp`] for a malformed MDP or rewards of the wrong length.
    pub fn analyse(&mut self, mdp: &DetMdp) -> Result<ParamAnalysis, SolveError> {
        self.ar.begin_component();
        sweep(
            mdp,
            &self.gamma,
            &self.rewards,
            &self.terminal,
            &mut self.ar,
        )
    }
}

/// One component's sweep with the shared arithmetic `ar`.
fn sweep(
    mdp: &DetMdp,
    gamma: &Gamma,
    rewards: &[(BigRational, BigRational)],
    terminal: &(BigRational, BigRational),
    ar: &mut Arith,
) -> Result<ParamAnalysis, SolveError> {
    mdp.validate()?;
    if rewards.len() != mdp.reward_values.len() {
        return Err(SolveError::Mdp(super::MdpError::BadLength {
            table: "rewards",
            len: rewards.len(),
            expected: mdp.reward_values.len(),
        }));
    }
    let na = mdp.n_actions;
    // A float candidate at t = 0 is enough: policy iteration on the germs right of 0 makes it
    // a policy optimal on (0, eps), whose interval reaches beyond 0. The breakpoints are the
    // optimal sets' (rationals, found exactly), whatever policy the sweep starts from.
    let values_at_zero: Vec<BigRational> = rewards.iter().map(|(u, _)| u.clone()).collect();
    let terminal_at_zero = TerminalValues::absorbing(gamma, &terminal.0);
    let sol = if values_at_zero == mdp.reward_values {
        solve(mdp, gamma, &terminal_at_zero, Method::FloatPolicyIteration)?
    } else {
        let at_zero = DetMdp {
            reward_values: values_at_zero,
            ..mdp.clone()
        };
        solve(
            &at_zero,
            gamma,
            &terminal_at_zero,
            Method::FloatPolicyIteration,
        )?
    };
    let mut start_pi = GermPi::new(mdp, sol.policy, ar);
    start_pi.improve(mdp, ar);
    let start = interval(&start_pi, ar);
    // Each chain walks from the start interval's end outwards: at an end f, the policy
    // optimal up to f pivots on the germs beyond f into the one optimal beyond f.
    let chain =
        |mut pi: GermPi, end: fn(&Interval) -> &Option<Frac>, side: Side, ar: &mut Arith| {
            let mut out: Vec<(Frac, Vec<u8>, Vec<u8>)> = Vec::new(); // (point, at, beyond)
            let mut cur = end(&start).clone();
            let mut at_front = cur.as_ref().map(|f| mask_at(&pi, ar, na, f));
            while let Some(f) = cur.take() {
                let (at, vanishing) = at_front.take().expect("mask at the end");
                ar.set_point(f.clone(), side);
                pi.regerm(ar, &vanishing);
                pi.improve(mdp, ar);
                let iv = interval(&pi, ar);
                debug_assert!(match side {
                    Side::Right =>
                        iv.a.as_ref()
                            .is_some_and(|a| a.cmp(&f) != Ordering::Greater),
                    Side::Left => iv.b.as_ref().is_some_and(|b| b.cmp(&f) != Ordering::Less),
                });
                cur = end(&iv).clone();
                at_front = cur.as_ref().map(|e| mask_at(&pi, ar, na, e));
                out.push((f, at, iv.zero_mask));
            }
            out
        };
    // A chain from an infinite end is empty: only a chain that walks gets a copy of the
    // start policy (it is large), and the left one takes the original.
    let right = match start.b {
        Some(_) => chain(start_pi.clone(), |iv| &iv.b, Side::Right, ar),
        None => Vec::new(),
    };
    let left = match start.a {
        Some(_) => chain(start_pi, |iv| &iv.a, Side::Left, ar),
        None => Vec::new(),
    };
    let mut breakpoints = Vec::new();
    let mut pieces = Vec::new();
    for (x, at, before) in left.into_iter().rev() {
        pieces.push(before);
        breakpoints.push(Breakpoint {
            root: Root::rational(x.reduced()),
            optimal: at,
        });
    }
    pieces.push(start.zero_mask.clone());
    for (x, at, after) in right {
        breakpoints.push(Breakpoint {
            root: Root::rational(x.reduced()),
            optimal: at,
        });
        pieces.push(after);
    }
    Ok(ParamAnalysis {
        breakpoints,
        pieces,
        stats: ParamStats {
            samples: 0,
            polys: ar.n_local(),
            max_degree: 1,
        },
    })
}
