//! DAC's absorbing reward as a parameter: at a fixed rational gamma, every breakpoint of the
//! optimal policy set over all real absorbing rewards per step `r_abs`, exactly (rationals).
//!
//! DAC's terminals are worth `r_abs / (1 - gamma)` ([`TerminalValues::absorbing`]), so for a
//! fixed policy every value is affine in `r_abs`, `V(s) = c0(s) + c1(s) r_abs`, and so is every
//! advantage `A0 + A1 r_abs`. The region where a policy is optimal is then an intersection of
//! half-lines, a closed interval `[a, b]` with rational (or infinite) ends `-A0 / A1`. The
//! sweep is the one of [`super::parametric`] on the real line: from a certified solve at
//! `r_abs = 0`, intervals are chained rightwards to `+inf` and leftwards to `-inf`, sampling
//! just beyond each end (and bisecting any gap). Inside an interval the optimal set is the
//! identically-tied actions (`A0 = A1 = 0`) except at its two ends, where the actions whose
//! advantage vanishes there join; so the breakpoints are exactly the interval ends.
//!
//! [`full_success_windows`] turns the summed success step function into the exact windows of
//! `r_abs` where every optimal policy succeeds from every start.
//!
//! # Complexity
//! Per sample: one certified solve and O(n_states) exact affine steps (one per value class,
//! classes hash-consed by (reward, successor class) and cycle reward sequence), plus
//! O(n_states * n_actions) advantage evaluations (memoised per (class, reward, class)).
//! Samples: one per maximal interval of a canonical optimal policy, plus gap bisections.

use std::collections::HashMap;

use num_bigint::BigInt;
use num_rational::BigRational;
use num_traits::{One, Signed, Zero};

use super::exact_eval::FxBuild;
use super::parametric::{Breakpoint, ParamAnalysis, ParamStats};
use super::policy_graph::{evaluation_order, Step};
use super::poly::Root;
use super::step_fn::{StepFn, SuccessRange};
use super::{solve, DetMdp, Method, Next, SolveError, TerminalValues};
use crate::rational::Gamma;

/// `c0 + c1 r`.
type Affine = (BigRational, BigRational);

/// Distance of the first samples beyond an interval end.
fn step() -> BigRational {
    BigRational::new(BigInt::one(), BigInt::from(1 << 20))
}

/// Values of `policy` as affine functions of `r_abs`, one per class; `class[s]` per state.
fn affine_values(mdp: &DetMdp, gamma: &BigRational, policy: &[u8]) -> (Vec<Affine>, Vec<u32>) {
    let one = BigRational::one();
    let order = evaluation_order(mdp, policy);
    let mut vals: Vec<Affine> = vec![(BigRational::zero(), (&one - gamma).recip())];
    let mut class = vec![u32::MAX; mdp.n_states];
    let mut tree: HashMap<(u16, u32), u32, FxBuild> = HashMap::default();
    let mut cycles: HashMap<Vec<u16>, Vec<u32>, FxBuild> = HashMap::default();
    let r_idx = |s: usize| mdp.reward_index(s, policy[s] as usize);
    for st in &order.steps {
        match *st {
            Step::Tree(s) => {
                let s = s as usize;
                let nc = match mdp.next(s, policy[s] as usize) {
                    Next::State(t) => class[t as usize],
                    Next::Terminal(_) => 0,
                };
                let key = (r_idx(s), nc);
                class[s] = *tree.entry(key).or_insert_with(|| {
                    let (c0, c1) = &vals[nc as usize];
                    let v = (&mdp.reward_values[key.0 as usize] + gamma * c0, gamma * c1);
                    vals.push(v);
                    (vals.len() - 1) as u32
                });
            }
            Step::Cycle { start, len } => {
                let cyc = &order.cycle_states[start..start + len];
                let seq: Vec<u16> = cyc.iter().map(|&c| r_idx(c as usize)).collect();
                let ids = cycles
                    .entry(seq.clone())
                    .or_insert_with(|| {
                        // A cycle never reaches a terminal: c1 = 0.
                        let mut sum = BigRational::zero();
                        for &r in seq.iter().rev() {
                            sum = &mdp.reward_values[r as usize] + gamma * &sum;
                        }
                        let v0 = sum / (&one - num_traits::pow(gamma.clone(), len));
                        let mut c0s = vec![v0.clone(); len];
                        let mut next = v0;
                        for j in (1..len).rev() {
                            next = &mdp.reward_values[seq[j] as usize] + gamma * &next;
                            c0s[j] = next.clone();
                        }
                        c0s.into_iter()
                            .map(|c0| {
                                vals.push((c0, BigRational::zero()));
                                (vals.len() - 1) as u32
                            })
                            .collect()
                    })
                    .clone();
                for (j, &c) in ids.iter().enumerate() {
                    class[cyc[j] as usize] = c;
                }
            }
        }
    }
    (vals, class)
}

/// A policy's interval of optimality `[a, b]` (`None`: infinite) and its advantages.
struct Interval {
    a: Option<BigRational>,
    b: Option<BigRational>,
    adv: Vec<Affine>,
    zero_mask: Vec<u8>,
}

fn interval_of(mdp: &DetMdp, gamma: &BigRational, policy: &[u8]) -> Interval {
    let (vals, class) = affine_values(mdp, gamma, policy);
    let na = mdp.n_actions;
    let mut memo: HashMap<(u32, u16, u32), Affine, FxBuild> = HashMap::default();
    let (mut a, mut b): (Option<BigRational>, Option<BigRational>) = (None, None);
    let mut adv = Vec::with_capacity(mdp.n_states * na);
    let mut zero_mask = vec![0u8; mdp.n_states];
    for s in 0..mdp.n_states {
        let cs = class[s];
        for act in 0..na {
            let ct = match mdp.next(s, act) {
                Next::State(t) => class[t as usize],
                Next::Terminal(_) => 0,
            };
            let r = mdp.reward_index(s, act);
            let v = memo
                .entry((cs, r, ct))
                .or_insert_with(|| {
                    let (s0, s1) = &vals[cs as usize];
                    let (t0, t1) = &vals[ct as usize];
                    let a0 = &mdp.reward_values[r as usize] + gamma * t0 - s0;
                    let a1 = gamma * t1 - s1;
                    if !a1.is_zero() {
                        let root = -&a0 / &a1;
                        // A1 > 0: optimal only while r <= root; A1 < 0: while r >= root.
                        if a1.is_positive() {
                            if b.as_ref().is_none_or(|x| &root < x) {
                                b = Some(root);
                            }
                        } else if a.as_ref().is_none_or(|x| &root > x) {
                            a = Some(root);
                        }
                    }
                    (a0, a1)
                })
                .clone();
            if v.0.is_zero() && v.1.is_zero() {
                zero_mask[s] |= 1 << act;
            }
            adv.push(v);
        }
    }
    Interval {
        a,
        b,
        adv,
        zero_mask,
    }
}

/// The optimal sets at `x`, one end of `iv`.
fn mask_at(iv: &Interval, na: usize, x: &BigRational) -> Vec<u8> {
    let mut m = iv.zero_mask.clone();
    for (k, (a0, a1)) in iv.adv.iter().enumerate() {
        if !a1.is_zero() && (a0 + a1 * x).is_zero() {
            m[k / na] |= 1 << (k % na);
        }
    }
    m
}

fn solve_at(mdp: &DetMdp, gamma: &Gamma, r: &BigRational) -> Result<Interval, SolveError> {
    let sol = solve(
        mdp,
        gamma,
        &TerminalValues::absorbing(gamma, r),
        Method::ExactPolicyCertificate,
    )?;
    Ok(interval_of(mdp, gamma, &sol.policy))
}

/// Every breakpoint in `r_abs` (all reals) of the optimal policy set of `mdp` at `gamma`,
/// with the optimal sets on and between them. Breakpoints are [`Root::rational`]s.
///
/// # Errors
/// [`SolveError::BadGamma`] or [`SolveError::Mdp`].
///
/// # Complexity
/// See the module docs.
pub fn analyse_absorbing(mdp: &DetMdp, gamma: &Gamma) -> Result<ParamAnalysis, SolveError> {
    mdp.validate()?;
    let na = mdp.n_actions;
    let mut stats = ParamStats::default();
    let half = BigRational::new(BigInt::one(), BigInt::from(2));
    let start = solve_at(mdp, gamma, &BigRational::zero())?;
    stats.samples += 1;
    // Rightwards: breakpoints at and above the start interval's right end.
    let mut right: Vec<(BigRational, Vec<u8>, Vec<u8>)> = Vec::new(); // (point, at, after)
    let mut frontier = start.b.clone();
    let mut at_front = frontier.as_ref().map(|b| mask_at(&start, na, b));
    while let Some(f) = frontier.clone() {
        let mut x = &f + step();
        let iv = loop {
            stats.samples += 1;
            let iv = solve_at(mdp, gamma, &x)?;
            match &iv.a {
                Some(a) if a > &f => x = (&f + a) * &half,
                _ => break iv,
            }
        };
        right.push((
            f.clone(),
            at_front.take().expect("mask at the end"),
            iv.zero_mask.clone(),
        ));
        at_front = iv.b.as_ref().map(|b| mask_at(&iv, na, b));
        frontier = iv.b.clone();
    }
    // Leftwards, mirrored.
    let mut left: Vec<(BigRational, Vec<u8>, Vec<u8>)> = Vec::new(); // (point, at, before)
    let mut frontier = start.a.clone();
    let mut at_front = frontier.as_ref().map(|a| mask_at(&start, na, a));
    while let Some(f) = frontier.clone() {
        let mut x = &f - step();
        let iv = loop {
            stats.samples += 1;
            let iv = solve_at(mdp, gamma, &x)?;
            match &iv.b {
                Some(b) if b < &f => x = (&f + b) * &half,
                _ => break iv,
            }
        };
        left.push((
            f.clone(),
            at_front.take().expect("mask at the end"),
            iv.zero_mask.clone(),
        ));
        at_front = iv.a.as_ref().map(|a| mask_at(&iv, na, a));
        frontier = iv.a.clone();
    }
    let mut breakpoints = Vec::new();
    let mut pieces = Vec::new();
    for (x, at, before) in left.into_iter().rev() {
        pieces.push(before);
        breakpoints.push(Breakpoint {
            root: Root::rational(x),
            optimal: at,
        });
    }
    pieces.push(start.zero_mask.clone());
    for (x, at, after) in right {
        breakpoints.push(Breakpoint {
            root: Root::rational(x),
            optimal: at,
        });
        pieces.push(after);
    }
    Ok(ParamAnalysis {
        breakpoints,
        pieces,
        stats,
    })
}

/// An interval of absorbing rewards; `None` ends are infinite.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Window {
    /// Lower end.
    pub lo: Option<BigRational>,
    /// Whether `lo` itself belongs to the window.
    pub lo_closed: bool,
    /// Upper end.
    pub hi: Option<BigRational>,
    /// Whether `hi` itself belongs to the window.
    pub hi_closed: bool,
}

impl Window {
    /// `true` iff `x` lies in the window.
    pub fn contains(&self, x: &BigRational) -> bool {
        let above = match &self.lo {
            None => true,
            Some(l) => x > l || (self.lo_closed && x == l),
        };
        let below = match &self.hi {
            None => true,
            Some(h) => x < h || (self.hi_closed && x == h),
        };
        above && below
    }
}

/// The maximal windows where `f`'s worst-case success equals `total` (every optimal policy
/// succeeds from every start), from a step function over rational breakpoints.
pub fn full_success_windows(f: &StepFn<SuccessRange>, total: &BigRational) -> Vec<Window> {
    let full = |v: &SuccessRange| &v.min == total;
    let pt = |i: usize| -> BigRational {
        f.points[i]
            .as_rational()
            .expect("absorbing-reward breakpoints are rational")
            .clone()
    };
    let mut out = Vec::new();
    let mut open: Option<(Option<BigRational>, bool)> =
        full(&f.between[0]).then_some((None, false));
    for i in 0..f.points.len() {
        let (at, after) = (full(&f.at[i]), full(&f.between[i + 1]));
        match (open.is_some(), at, after) {
            (true, true, true) => {}
            (true, true, false) => {
                let (lo, lc) = open.take().expect("open");
                out.push(Window {
                    lo,
                    lo_closed: lc,
                    hi: Some(pt(i)),
                    hi_closed: true,
                });
            }
            (true, false, a) => {
                let (lo, lc) = open.take().expect("open");
                out.push(Window {
                    lo,
                    lo_closed: lc,
                    hi: Some(pt(i)),
                    hi_closed: false,
                });
                if a {
                    open = Some((Some(pt(i)), false));
                }
            }
            (false, true, true) => open = Some((Some(pt(i)), true)),
            (false, true, false) => out.push(Window {
                lo: Some(pt(i)),
                lo_closed: true,
                hi: Some(pt(i)),
                hi_closed: true,
            }),
            (false, false, true) => open = Some((Some(pt(i)), false)),
            (false, false, false) => {}
        }
    }
    if let Some((lo, lc)) = open {
        out.push(Window {
            lo,
            lo_closed: lc,
            hi: None,
            hi_closed: false,
        });
    }
    out
}
