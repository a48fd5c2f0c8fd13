//! Every direction of a two-valued reward where the optimal success changes, at one rational
//! discount factor, exactly.
//!
//! A reward paying `p` on the support pairs (reward index 1 of a [`Prepared`] task) and `q`
//! on every other pair (plus, for an absorbing row, `b = p` per step after a terminal) gives
//! every policy the value `A p + B q + T b / (1 - gamma)` from each start, with `A`, `B`, `T`
//! rational at a rational gamma (discounted counts of support steps, other steps, and the
//! terminal). Along a segment of directions `(p, q)(s) = (1 - s) from + s to`, `s` in
//! `[0, 1]`, the weighted optimal value of the initial distribution
//! `W(s) = max_pi sum_init P(init) V_pi(init)` is convex and piecewise linear. Where `W` is
//! linear on a closed interval, every policy optimal from an initial state at one interior
//! point is optimal on the whole interval (a convex function below a line and touching it
//! inside an interval equals it there), so the optimal paths, hence the success range, are
//! constant on the open interval: every change of the success is a kink of `W`.
//!
//! The kinks are found by the classic search for the breakpoints of a convex piecewise-linear
//! function: with supporting lines `L_lo`, `L_hi` at the ends of an interval, probe `W` at
//! their intersection `s*`; if `W(s*)` lies on both lines, `W = max(L_lo, L_hi)` on the
//! interval (convexity) and `s*` is its only possible kink; otherwise the probe's line splits
//! the interval. Each probe is one certified exact solve ([`crate::solve::solve`]) and the
//! line is read off the canonical optimal policy's trajectories, so every kink is an exact
//! rational `s`, i.e. an exact rational direction.
//!
//! # Complexity
//! About `2 K + 2` exact solves of every component for `K` kinks of `W` (each probe either
//! finds a kink or adds a new line piece), plus one solve per interval for its success; each
//! solve costs what [`crate::solve::solve`] costs, components in parallel.

use num_bigint::BigInt;
use num_integer::Integer;
use num_rational::BigRational;
use num_traits::{One, Signed, Zero};
use rayon::prelude::*;

use super::super::prepare::Prepared;
use crate::error::{Error, Result};
use crate::rational::Gamma;
use crate::solve::outcomes::{self, End};
use crate::solve::per_pair::Tally;
use crate::solve::step_fn::SuccessRange;
use crate::solve::{self as solver, DetMdp, Method, TerminalValues};

/// A direction `(p : q)` of a two-valued reward (support reward `p`, other pairs `q`), exact.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Direction {
    /// The reward on the support.
    pub p: BigRational,
    /// The reward on every other pair.
    pub q: BigRational,
}

impl Direction {
    /// `(p, q)` from integers.
    pub fn new(p: i64, q: i64) -> Direction {
        Direction {
            p: BigRational::from_integer(p.into()),
            q: BigRational::from_integer(q.into()),
        }
    }

    /// The same direction as coprime integers `(p, q)` (a positive multiple).
    pub fn integers(&self) -> (BigInt, BigInt) {
        let l = self.p.denom().lcm(self.q.denom());
        let (a, b) = (
            (&self.p * BigRational::from_integer(l.clone())).to_integer(),
            (&self.q * BigRational::from_integer(l)).to_integer(),
        );
        let g = a.gcd(&b);
        if g.is_zero() {
            (a, b)
        } else {
            (a / &g, b / &g)
        }
    }

    /// `p:q` in coprime integers.
    pub fn text(&self) -> String {
        let (a, b) = self.integers();
        format!("{a}:{b}")
    }

    fn lerp(from: &Direction, to: &Direction, s: &BigRational) -> Direction {
        let r = BigRational::one() - s;
        Direction {
            p: &from.p * &r + &to.p * s,
            q: &from.q * &r + &to.q * s,
        }
    }
}

/// What the absorbing state after a terminal pays along a sweep.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Absorbing {
    /// Terminals are worth 0.
    Zero,
    /// DAC's absorbing state pays `p` per step (it is scored like the support: D = 1/2).
    LikeSupport,
}

impl Absorbing {
    /// The absorbing reward per step at direction `d`.
    pub fn reward(self, d: &Direction) -> BigRational {
        match self {
            Absorbing::Zero => BigRational::zero(),
            Absorbing::LikeSupport => d.p.clone(),
        }
    }
}

/// One exact solve of the task at a direction: the success range and the line of the
/// canonical optimal policy.
#[derive(Clone, Debug)]
pub struct Probe {
    /// Where on the segment.
    pub s: BigRational,
    /// The direction solved.
    pub direction: Direction,
    /// Success of the worst and best optimal policies, weighted over the initial states.
    pub success: SuccessRange,
    /// The canonical optimal policy's weighted value at `s = 0` and `s = 1` (its line).
    line: (BigRational, BigRational),
    /// The weighted optimal value at `s`.
    value: BigRational,
}

/// A kink of the optimal value along the segment where the success changes.
#[derive(Clone, Debug)]
pub struct DirectionBreak {
    /// Where on the segment, in (0, 1).
    pub s: BigRational,
    /// The direction there, exactly.
    pub direction: Direction,
    /// Success on the open interval before it (smaller `s`).
    pub before: SuccessRange,
    /// Success at exactly this direction.
    pub at: SuccessRange,
    /// Success on the open interval after it.
    pub after: SuccessRange,
}

/// The success along a whole segment of directions, exactly and completely.
#[derive(Clone, Debug)]
pub struct DirectionSweep {
    /// Every direction in the open segment where the success range changes, in order.
    pub breaks: Vec<DirectionBreak>,
    /// One probe inside each open interval between consecutive breaks (and the ends):
    /// `pieces.len() == breaks.len() + 1`.
    pub pieces: Vec<Probe>,
}

/// Discounted counts `(A, B, T)` of support steps, other steps and the terminal along a
/// trajectory (`T = gamma^n` for a terminal after `n` steps, 0 for a loop).
fn counts(
    d: &DetMdp,
    gamma: &BigRational,
    t: &outcomes::Trajectory,
) -> [BigRational; 3] {
    let unit = |i: usize| -> [BigRational; 3] {
        let on = d.reward_index(t.states[i] as usize, t.actions[i] as usize) == 1;
        let (a, b) = if on { (1, 0) } else { (0, 1) };
        [
            BigRational::from_integer(a.into()),
            BigRational::from_integer(b.into()),
            BigRational::zero(),
        ]
    };
    let step = |acc: &[BigRational; 3], u: [BigRational; 3]| -> [BigRational; 3] {
        [
            &u[0] + gamma * &acc[0],
            &u[1] + gamma * &acc[1],
            &u[2] + gamma * &acc[2],
        ]
    };
    let n = t.states.len();
    let tail = match (t.end, t.cycle_start) {
        (End::Terminal(_), _) => [BigRational::zero(), BigRational::zero(), BigRational::one()],
        (End::Loop, Some(c)) => {
            let mut sum = [BigRational::zero(), BigRational::zero(), BigRational::zero()];
            for i in (c..n).rev() {
                sum = step(&sum, unit(i));
            }
            let k = BigRational::one() - num_traits::pow(gamma.clone(), n - c);
            [&sum[0] / &k, &sum[1] / &k, BigRational::zero()]
        }
        (End::Loop, None) => [BigRational::zero(), BigRational::zero(), BigRational::zero()],
    };
    let mut g = tail;
    for i in (0..n).rev() {
        g = step(&g, unit(i));
    }
    g
}

/// The value `A p + B q + T b / (1 - gamma)` of counts at a direction.
fn value_of(c: &[BigRational; 3], d: &Direction, abs: Absorbing, gamma: &BigRational) -> BigRational {
    let b = abs.reward(d);
    &c[0] * &d.p + &c[1] * &d.q + &c[2] * b / (BigRational::one() - gamma)
}

/// The task solved exactly at one direction, with the success range of its optimal policies
/// (and `want` the canonical optimal policy's counts).
///
/// # Errors
/// Only for a malformed MDP (a bug).
pub fn solve_at(
    prep: &Prepared,
    dir: &Direction,
    abs: Absorbing,
    gamma: &Gamma,
) -> Result<(SuccessRange, BigRational, [BigRational; 3])> {
    let b = abs.reward(dir);
    let terminal = if b.is_zero() {
        TerminalValues::zero()
    } else {
        TerminalValues::absorbing(gamma, &b)
    };
    let values = vec![dir.q.clone(), dir.p.clone()];
    let per: Vec<Result<(Tally, [BigRational; 3])>> = prep
        .dets
        .par_iter()
        .enumerate()
        .map(|(ci, d)| {
            let mut d = d.clone();
            d.reward_values = values.clone();
            let sol = solver::solve(&d, gamma, &terminal, Method::ExactPolicyCertificate)
                .map_err(|e| Error::Other(format!("solver: {e}")))?;
            let out = outcomes::analyse(&d, &sol);
            let mut tally = Tally::default();
            let mut c = [BigRational::zero(), BigRational::zero(), BigRational::zero()];
            for (s, p) in &prep.mdp.components[ci].initial {
                tally.add(&out, &sol, *s as usize, p);
                let t = outcomes::trajectory(&d, *s as usize, &sol.policy);
                let k = counts(&d, gamma, &t);
                for i in 0..3 {
                    c[i] += &k[i] * p;
                }
            }
            Ok((tally, c))
        })
        .collect();
    let mut total = Tally::default();
    let mut c = [BigRational::zero(), BigRational::zero(), BigRational::zero()];
    for r in per {
        let (t, k) = r?;
        total.merge(t);
        for i in 0..3 {
            c[i] += &k[i];
        }
    }
    let (_, min, max, value) = total.finish();
    Ok((SuccessRange { min, max }, value, c))
}

fn probe(
    prep: &Prepared,
    from: &Direction,
    to: &Direction,
    abs: Absorbing,
    gamma: &Gamma,
    s: &BigRational,
) -> Result<Probe> {
    let direction = Direction::lerp(from, to, s);
    let (success, value, c) = solve_at(prep, &direction, abs, gamma)?;
    let line = (value_of(&c, from, abs, gamma), value_of(&c, to, abs, gamma));
    let r = BigRational::one() - s;
    if &line.0 * &r + &line.1 * s != value {
        return Err(Error::Other(format!(
            "equilibrium sweep: the canonical optimal policy's value differs from the optimal value at direction {} (a bug)",
            direction.text()
        )));
    }
    Ok(Probe {
        s: s.clone(),
        direction,
        success,
        line,
        value,
    })
}

/// Every direction on the open segment from `from` to `to` where the success of the optimal
/// policies of `prep` at `gamma` changes, exactly, with the success on each side and at it.
///
/// # Errors
/// Only for a malformed MDP (a bug), or a broken invariant of the search (a bug).
pub fn sweep(
    prep: &Prepared,
    from: &Direction,
    to: &Direction,
    abs: Absorbing,
    gamma: &Gamma,
) -> Result<DirectionSweep> {
    let at = |s: &BigRational| probe(prep, from, to, abs, gamma, s);
    let ends = [at(&BigRational::zero())?, at(&BigRational::one())?];
    let mut kinks: Vec<Probe> = Vec::new();
    // Depth-first over intervals, left first: the probes are made in an order that depends
    // only on the inputs.
    let mut stack = vec![(ends[0].clone(), ends[1].clone())];
    while let Some((lo, hi)) = stack.pop() {
        if lo.line == hi.line {
            continue;
        }
        // Intersection of the two lines in s: l0 (1-s) + l1 s.
        let (a0, a1) = &lo.line;
        let (b0, b1) = &hi.line;
        let den = (a1 - a0) - (b1 - b0);
        if den.is_zero() {
            return Err(Error::Other(
                "equilibrium sweep: two distinct parallel supporting lines (a bug)".into(),
            ));
        }
        let s = (b0 - a0) / den;
        if s < lo.s || s > hi.s {
            return Err(Error::Other(
                "equilibrium sweep: supporting lines meet outside their interval (a bug)".into(),
            ));
        }
        let r = BigRational::one() - &s;
        let on_lines = a0 * &r + a1 * &s;
        let mid = at(&s)?;
        if mid.value == on_lines {
            if s.is_positive() && s < BigRational::one() && !kinks.iter().any(|k| k.s == s) {
                kinks.push(mid);
            }
        } else if mid.value > on_lines {
            stack.push((mid.clone(), hi));
            stack.push((lo, mid));
        } else {
            return Err(Error::Other(
                "equilibrium sweep: the optimal value lies below a policy's value (a bug)".into(),
            ));
        }
    }
    kinks.sort_by(|a, b| a.s.cmp(&b.s));
    // One probe inside each open interval between kinks; adjacent intervals with the same
    // success merge (a kink of the value that does not change the success is no break).
    let mut cuts: Vec<BigRational> = vec![BigRational::zero()];
    cuts.extend(kinks.iter().map(|k| k.s.clone()));
    cuts.push(BigRational::one());
    let two = BigRational::from_integer(2.into());
    let inside: Vec<BigRational> = cuts.windows(2).map(|w| (&w[0] + &w[1]) / &two).collect();
    let probes: Vec<Probe> = inside.iter().map(|s| at(s)).collect::<Result<_>>()?;
    let mut pieces = vec![probes[0].clone()];
    let mut breaks = Vec::new();
    for (k, p) in kinks.into_iter().zip(probes.into_iter().skip(1)) {
        let before = pieces.last().expect("one piece at least").success.clone();
        if before != p.success {
            breaks.push(DirectionBreak {
                s: k.s.clone(),
                direction: k.direction.clone(),
                before,
                at: k.success.clone(),
                after: p.success.clone(),
            });
            pieces.push(p);
        }
    }
    Ok(DirectionSweep { breaks, pieces })
}

/// The critical directions of a two-valued reward at `gamma` for a task: [`sweep`] over the
/// directions between `from` and `to` (e.g. `(1, 0)` to `(1, 1)` for every reward with
/// `0 < q < p`), each break as its exact direction `(p : q)`.
///
/// # Errors
/// As [`sweep`].
pub fn critical_directions(
    prep: &Prepared,
    from: &Direction,
    to: &Direction,
    abs: Absorbing,
    gamma: &Gamma,
) -> Result<Vec<DirectionBreak>> {
    Ok(sweep(prep, from, to, abs, gamma)?.breaks)
}

/// `true` if `s` lies strictly inside the segment (for callers mapping positions back).
pub fn interior(s: &BigRational) -> bool {
    s.is_positive() && s < &BigRational::one() && !s.is_negative()
}
