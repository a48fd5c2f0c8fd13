//! Every direction of a two-valued reward where the optimal success changes, at one rational
//! discount factor, exactly.
//!
//! A reward paying `p` on the support pairs (reward index 1 of a prepared task) and `q`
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

use super::super::Solvable;
use crate::error::{Error, Result};
use crate::pairsolve::per_pair::Tally;
use crate::pairsolve::rewarded::{self, Solved};
use crate::rational::Gamma;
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

/// One exact solve of one component at a position `s` of the segment.
#[derive(Clone, Debug)]
pub struct Probe {
    /// The position on the segment.
    pub s: BigRational,
    /// Success of the worst and best optimal policies, weighted by the initial probabilities.
    pub success: SuccessRange,
    /// The canonical optimal policy's weighted value at `s = 0` and `s = 1` (its line).
    pub line: (BigRational, BigRational),
    /// The weighted optimal value at `s`.
    pub value: BigRational,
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

/// One open interval of the segment between breaks, with a direction inside it.
#[derive(Clone, Debug)]
pub struct Piece {
    /// A position inside the interval.
    pub s: BigRational,
    /// The direction there.
    pub direction: Direction,
    /// The success on the whole open interval.
    pub success: SuccessRange,
}

/// The success along a whole segment of directions, exactly and completely.
#[derive(Clone, Debug)]
pub struct DirectionSweep {
    /// Every direction in the open segment where the success range changes, in order.
    pub breaks: Vec<DirectionBreak>,
    /// The open intervals between consecutive breaks (and the ends), in order:
    /// `pieces.len() == breaks.len() + 1`.
    pub pieces: Vec<Piece>,
}

type Counts = [BigRational; 3];

/// Exact sums of many fractions without a gcd per term: numerators added per distinct
/// denominator, one rational sum at the end.
#[derive(Default)]
struct FracSum(std::collections::HashMap<BigInt, BigInt>);

impl FracSum {
    fn add(&mut self, n: BigInt, d: BigInt) {
        *self.0.entry(d).or_insert_with(BigInt::zero) += n;
    }

    fn total(self) -> BigRational {
        let mut parts: Vec<(BigInt, BigInt)> = self.0.into_iter().collect();
        // A fixed order: the sum is exact either way, but stays deterministic in cost.
        parts.sort();
        parts
            .into_iter()
            .fold(BigRational::zero(), |a, (d, n)| a + BigRational::new(n, d))
    }
}

/// A support count `A = n / (base g_d^e)` of one state (`gamma = g_n / g_d`), and its steps
/// to the terminal (`None`: the path loops).
#[derive(Clone)]
struct Count {
    n: BigInt,
    base: BigInt,
    e: usize,
    steps: Option<usize>,
}

/// The initial-probability-weighted discounted counts `(A, B, T)` of support steps, other
/// steps and terminals of `policy` (`T = gamma^n` for a terminal after `n` steps, 0 for a
/// loop). Only `A` is followed along the paths, fraction-free (each state once, integer
/// Horner steps): a path of `n` steps to a terminal has `A + B = (1 - gamma^n) / (1 - gamma)`,
/// a loop `1 / (1 - gamma)`. O(n_states) integer operations.
fn policy_counts(
    d: &DetMdp,
    gamma: &BigRational,
    policy: &[u8],
    initial: &[(u32, BigRational)],
) -> Counts {
    let n = d.n_states;
    let (gn, gd) = (gamma.numer().clone(), gamma.denom().clone());
    let on = |s: usize| d.reward_index(s, policy[s] as usize) == 1;
    let mut pw: Vec<(BigInt, BigInt)> = vec![(BigInt::one(), BigInt::one())];
    let mut pow = |k: usize| -> (BigInt, BigInt) {
        while pw.len() <= k {
            let (a, b) = pw.last().expect("gamma^0").clone();
            pw.push((a * &gn, b * &gd));
        }
        pw[k].clone()
    };
    let mut memo: Vec<Option<Count>> = vec![None; n];
    let mut on_path = vec![usize::MAX; n];
    let (mut sum_a, mut sum_t) = (FracSum::default(), FracSum::default());
    let mut mass = BigRational::zero();
    for (s0, p) in initial {
        let mut path: Vec<usize> = Vec::new();
        let mut cur = *s0 as usize;
        let mut c: Count = loop {
            if let Some(v) = &memo[cur] {
                break v.clone();
            }
            if on_path[cur] != usize::MAX {
                // A cycle of length L from path[c]: A there is
                // g_d sum_i on_i g_n^i g_d^(L-1-i) / (g_d^L - g_n^L).
                let c = on_path[cur];
                let l = path.len() - c;
                let mut num = BigInt::zero();
                for (i, &s) in path[c..].iter().enumerate() {
                    if on(s) {
                        let (a, _) = pow(i);
                        let (_, b) = pow(l - 1 - i);
                        num += a * b;
                    }
                }
                let (a, b) = pow(l);
                break Count {
                    n: num * &gd,
                    base: b - a,
                    e: 0,
                    steps: None,
                };
            }
            on_path[cur] = path.len();
            path.push(cur);
            match d.next(cur, policy[cur] as usize) {
                solver::Next::Terminal(_) => {
                    break Count {
                        n: BigInt::zero(),
                        base: BigInt::one(),
                        e: 0,
                        steps: Some(0),
                    }
                }
                solver::Next::State(t) => cur = t as usize,
            }
        };
        for &s in path.iter().rev() {
            // on + (g_n / g_d) n / (base g_d^e) = (on base g_d^(e+1) + g_n n) / (base g_d^(e+1)).
            let mut num = &gn * &c.n;
            if on(s) {
                num += &c.base * pow(c.e + 1).1;
            }
            c = Count {
                n: num,
                base: c.base,
                e: c.e + 1,
                steps: c.steps.map(|k| k + 1),
            };
            memo[s] = Some(c.clone());
            on_path[s] = usize::MAX;
        }
        let c = memo[*s0 as usize].as_ref().expect("the start was filled");
        sum_a.add(&c.n * p.numer(), &c.base * pow(c.e).1 * p.denom());
        if let Some(k) = c.steps {
            let (a, b) = pow(k);
            sum_t.add(a * p.numer(), b * p.denom());
        }
        mass += p;
    }
    let (a, t) = (sum_a.total(), sum_t.total());
    let b = (&mass - &t) / (BigRational::one() - gamma) - &a;
    [a, b, t]
}

/// The value `A p + B q + T b / (1 - gamma)` of counts at a direction.
fn value_of(c: &Counts, d: &Direction, abs: Absorbing, gamma: &BigRational) -> BigRational {
    let b = abs.reward(d);
    &c[0] * &d.p + &c[1] * &d.q + &c[2] * b / (BigRational::one() - gamma)
}

/// One component solved exactly at position `s` of the segment.
#[allow(clippy::too_many_arguments)]
fn probe(
    d: &DetMdp,
    initial: &[(u32, BigRational)],
    from: &Direction,
    to: &Direction,
    abs: Absorbing,
    gamma: &Gamma,
    s: &BigRational,
) -> Result<Probe> {
    let dir = Direction::lerp(from, to, s);
    let b = abs.reward(&dir);
    let terminal = if b.is_zero() {
        TerminalValues::zero()
    } else {
        TerminalValues::absorbing(gamma, &b)
    };
    let values = vec![dir.q.clone(), dir.p.clone()];
    let Solved { det: d, sol, out } =
        rewarded::solve_rewarded(d, values, gamma, &terminal, Method::ExactPolicyCertificate)
            .map_err(|e| Error::Other(format!("solver: {e}")))?;
    let mut tally = Tally::default();
    for (st, p) in initial {
        tally.add(&out, &sol, *st as usize, p);
    }
    let (_, min, max, value) = tally.finish();
    let c = policy_counts(&d, gamma, &sol.policy, initial);
    let line = (value_of(&c, from, abs, gamma), value_of(&c, to, abs, gamma));
    let r = BigRational::one() - s;
    if &line.0 * &r + &line.1 * s != value {
        return Err(Error::Other(format!(
            "equilibrium sweep: the canonical optimal policy's value differs from the optimal value at direction {} (a bug)",
            dir.text()
        )));
    }
    Ok(Probe {
        s: s.clone(),
        success: SuccessRange { min, max },
        line,
        value,
    })
}

/// One component's success along the segment: its kinks (with the success at each) and the
/// success on each open interval between them.
struct ComponentSweep {
    kinks: Vec<(BigRational, SuccessRange)>,
    pieces: Vec<SuccessRange>,
}

impl ComponentSweep {
    /// The success at position `s`, which is a kink of this component or not.
    fn at(&self, s: &BigRational) -> SuccessRange {
        match self.kinks.binary_search_by(|k| k.0.cmp(s)) {
            Ok(i) => self.kinks[i].1.clone(),
            Err(i) => self.pieces[i].clone(),
        }
    }
}

/// One component's sweep, `at(s)` its exact probe at position `s` of the segment.
fn component_sweep(at: impl Fn(&BigRational) -> Result<Probe>) -> Result<ComponentSweep> {
    let lo = at(&BigRational::zero())?;
    let hi = at(&BigRational::one())?;
    let mut kinks: Vec<Probe> = Vec::new();
    // Interior probes that turned out not to be kinks: each lies inside one interval.
    let mut inner: Vec<Probe> = Vec::new();
    // Depth-first over intervals: the probes are made in an order fixed by the inputs.
    let mut stack = vec![(lo, hi)];
    while let Some((lo, hi)) = stack.pop() {
        if lo.line == hi.line {
            continue;
        }
        // The two lines l0 (1 - s) + l1 s meet at s.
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
        let on_lines = a0 * (BigRational::one() - &s) + a1 * &s;
        let mid = at(&s)?;
        match mid.value.cmp(&on_lines) {
            // The value is max(lo.line, hi.line) on [lo.s, hi.s]: s is its only kink there.
            std::cmp::Ordering::Equal => {
                if s.is_positive() && s < BigRational::one() && !kinks.iter().any(|k| k.s == s) {
                    kinks.push(mid);
                }
            }
            std::cmp::Ordering::Greater => {
                stack.push((mid.clone(), hi));
                stack.push((lo, mid.clone()));
                inner.push(mid);
            }
            std::cmp::Ordering::Less => {
                return Err(Error::Other(
                    "equilibrium sweep: the optimal value lies below a policy's value (a bug)"
                        .into(),
                ))
            }
        }
    }
    kinks.sort_by(|a, b| a.s.cmp(&b.s));
    inner.retain(|p| !kinks.iter().any(|k| k.s == p.s));
    let mut cuts: Vec<BigRational> = vec![BigRational::zero()];
    cuts.extend(kinks.iter().map(|k| k.s.clone()));
    cuts.push(BigRational::one());
    let two = BigRational::from_integer(2.into());
    let mut pieces = Vec::with_capacity(cuts.len() - 1);
    for w in cuts.windows(2) {
        // A probe already made inside the interval gives its success; else the midpoint.
        let known = inner.iter().find(|p| p.s > w[0] && p.s < w[1]);
        let success = match known {
            Some(p) => p.success.clone(),
            None => at(&((&w[0] + &w[1]) / &two))?.success,
        };
        pieces.push(success);
    }
    Ok(ComponentSweep {
        kinks: kinks.into_iter().map(|k| (k.s, k.success)).collect(),
        pieces,
    })
}

fn sum(parts: impl Iterator<Item = SuccessRange>) -> SuccessRange {
    parts.fold(SuccessRange::default(), |a, b| a + b)
}

/// Every direction on the open segment from `from` to `to` where the success of the optimal
/// policies of `prep` at `gamma` changes, exactly, with the success on each side and at it.
/// Each component is swept on its own (in parallel) and the step functions summed.
///
/// # Errors
/// Only for a malformed MDP (a bug), or a broken invariant of the search (a bug).
pub fn sweep<P: Solvable + ?Sized>(
    prep: &P,
    from: &Direction,
    to: &Direction,
    abs: Absorbing,
    gamma: &Gamma,
) -> Result<DirectionSweep> {
    let dets = prep.dets();
    sweep_probes(dets.len(), from, to, |c, s| {
        probe(&dets[c], prep.initial(c), from, to, abs, gamma, s)
    })
}

/// [`sweep`] of any MDP of `count` independent components whose exact probe of component `c`
/// at position `s` of the segment is `probe(c, s)` (a stochastic MDP's probes solve it
/// exactly there; the search and its proof need only the probes' lines and values).
///
/// # Errors
/// A probe's error, or a broken invariant of the search (a bug).
pub fn sweep_probes(
    count: usize,
    from: &Direction,
    to: &Direction,
    probe: impl Fn(usize, &BigRational) -> Result<Probe> + Sync,
) -> Result<DirectionSweep> {
    let comps: Vec<ComponentSweep> = (0..count)
        .into_par_iter()
        .map(|c| component_sweep(|s| probe(c, s)))
        .collect::<Result<_>>()?;
    let mut points: Vec<BigRational> = comps
        .iter()
        .flat_map(|c| c.kinks.iter().map(|k| k.0.clone()))
        .collect();
    points.sort();
    points.dedup();
    let two = BigRational::from_integer(2.into());
    let mut cuts = vec![BigRational::zero()];
    cuts.extend(points.iter().cloned());
    cuts.push(BigRational::one());
    let piece = |lo: &BigRational, hi: &BigRational| {
        let s = (lo + hi) / &two;
        let success = sum(comps.iter().map(|c| c.at(&s)));
        Piece {
            direction: Direction::lerp(from, to, &s),
            s,
            success,
        }
    };
    let mut pieces = vec![piece(&cuts[0], &cuts[1])];
    let mut breaks = Vec::new();
    for (i, s) in points.iter().enumerate() {
        let next = piece(&cuts[i + 1], &cuts[i + 2]);
        let before = &pieces.last().expect("one piece at least").success;
        if *before != next.success {
            breaks.push(DirectionBreak {
                s: s.clone(),
                direction: Direction::lerp(from, to, s),
                before: before.clone(),
                at: sum(comps.iter().map(|c| c.at(s))),
                after: next.success.clone(),
            });
            pieces.push(next);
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
pub fn critical_directions<P: Solvable + ?Sized>(
    prep: &P,
    from: &Direction,
    to: &Direction,
    abs: Absorbing,
    gamma: &Gamma,
) -> Result<Vec<DirectionBreak>> {
    Ok(sweep(prep, from, to, abs, gamma)?.breaks)
}
