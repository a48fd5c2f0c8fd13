//! Certified optimal values of a stochastic tabular MDP, and the success probabilities of its
//! optimal policies, exactly.
//!
//! The certificate of [`super::solve`] generalised: `f64` value iteration proposes a policy;
//! its values are solved exactly, `(I - gamma P_pi) v = r` in `BigRational`
//! ([`super::sparse_exact`], per strongly connected component); an exact improvement step
//! checks every action, and switches wherever one is strictly better, until none is. The
//! optimal action sets are then the actions whose exact Q-value equals the value.
//!
//! What optimal agents do: the success probability of the canonical optimal policy (lowest-
//! index optimal action), and the least and greatest success probability over all policies
//! that take only optimal actions (memoryless deterministic ones suffice for reachability),
//! each by exact policy iteration on the reachability problem: graph precomputation of the
//! states where the extreme is 0, then strict improvement from a policy that leaves the rest
//! with probability 1, so that every evaluated system is nonsingular.
//!
//! # Complexity
//! One exact evaluation per improvement round (see [`super::sparse_exact`]); `f64` value
//! iteration O(sweeps · outcomes) with sweeps ≈ log(1e-13) / log(gamma), capped.

pub mod gamma;
mod proposal;
mod symbolic;

use num_rational::BigRational;
use num_traits::Zero;

use super::sparse_exact::{self, Row};
use super::{Next, TerminalKind, TerminalValues};
use crate::rational::to_f64;

/// A stochastic MDP component: state `s`'s actions are pairs `start[s]..start[s + 1]`, pair
/// `k`'s outcomes `outcomes[out[k]..out[k + 1]]`.
#[derive(Clone, Debug)]
pub struct StochMdp {
    /// Per state, its first pair (length `n + 1`).
    pub start: Vec<u32>,
    /// Per pair, its first outcome (length `pairs + 1`).
    pub out: Vec<u32>,
    /// Every outcome with its exact probability.
    pub outcomes: Vec<(Next, BigRational)>,
    /// Reward of each pair, as an index into `reward_values`.
    pub reward: Vec<u16>,
    /// The distinct rewards, exact.
    pub reward_values: Vec<BigRational>,
}

/// The exact optimum.
#[derive(Clone, Debug)]
pub struct StochSolution {
    /// Optimal values.
    pub values: Vec<BigRational>,
    /// Bitmask of the optimal actions per state.
    pub optimal: Vec<u8>,
    /// Exact improvement rounds after the float proposal.
    pub rounds: usize,
}

impl StochMdp {
    /// Number of states.
    pub fn n_states(&self) -> usize {
        self.start.len() - 1
    }
    /// The pairs of state `s`.
    pub fn pairs(&self, s: usize) -> std::ops::Range<usize> {
        self.start[s] as usize..self.start[s + 1] as usize
    }
    /// The outcomes of pair `k`.
    pub fn outcomes(&self, k: usize) -> &[(Next, BigRational)] {
        &self.outcomes[self.out[k] as usize..self.out[k + 1] as usize]
    }
}

/// Sweeps of value iteration at most (the exact rounds finish whatever is left).
const MAX_SWEEPS: usize = 20_000;

fn float_policy(m: &StochMdp, gamma: f64, term: &[f64; 3]) -> Vec<usize> {
    let n = m.n_states();
    let probs: Vec<f64> = m.outcomes.iter().map(|(_, p)| to_f64(p)).collect();
    let rew: Vec<f64> = m.reward_values.iter().map(to_f64).collect();
    let mut v = vec![0.0f64; n];
    let q = |v: &[f64], k: usize| -> f64 {
        let mut acc = rew[m.reward[k] as usize];
        for o in m.out[k] as usize..m.out[k + 1] as usize {
            acc += gamma
                * probs[o]
                * match m.outcomes[o].0 {
                    Next::State(j) => v[j as usize],
                    Next::Terminal(t) => term[t.index()],
                };
        }
        acc
    };
    for _ in 0..MAX_SWEEPS {
        let mut delta = 0.0f64;
        for s in 0..n {
            let best = m
                .pairs(s)
                .map(|k| q(&v, k))
                .fold(f64::NEG_INFINITY, f64::max);
            delta = delta.max((best - v[s]).abs());
            v[s] = best;
        }
        if delta <= 1e-13 * (1.0 + v.iter().fold(0.0f64, |a, b| a.max(b.abs()))) {
            break;
        }
    }
    (0..n)
        .map(|s| {
            let ks = m.pairs(s);
            let first = ks.start;
            ks.max_by(|&a, &b| {
                q(&v, a)
                    .partial_cmp(&q(&v, b))
                    .unwrap_or(std::cmp::Ordering::Equal)
                    .then(b.cmp(&a))
            })
            .map_or(0, |k| k - first)
        })
        .collect()
}

/// The exact discounted values of `policy` (action index per state).
///
/// # Errors
/// A singular system (impossible for gamma in (0, 1)).
pub fn evaluate(
    m: &StochMdp,
    gamma: &BigRational,
    term: &TerminalValues,
    policy: &[usize],
) -> Result<Vec<BigRational>, String> {
    let n = m.n_states();
    let mut rows: Vec<Row> = Vec::with_capacity(n);
    let mut b = Vec::with_capacity(n);
    for s in 0..n {
        let k = m.start[s] as usize + policy[s];
        let mut r = m.reward_values[m.reward[k] as usize].clone();
        let mut row: Row = Vec::new();
        for (t, p) in m.outcomes(k) {
            match t {
                Next::State(j) => match row.iter_mut().find(|(c, _)| c == j) {
                    Some((_, c)) => *c += gamma * p,
                    None => row.push((*j, gamma * p)),
                },
                Next::Terminal(kind) => {
                    let tv = term.get(*kind);
                    if !tv.is_zero() {
                        r += gamma * p * tv;
                    }
                }
            }
        }
        rows.push(row);
        b.push(r);
    }
    sparse_exact::solve(&rows, b)
}

/// Exact Q-value of pair `k` under values `v`.
fn q_exact(
    m: &StochMdp,
    gamma: &BigRational,
    term: &TerminalValues,
    v: &[BigRational],
    k: usize,
) -> BigRational {
    let mut acc = BigRational::zero();
    for (t, p) in m.outcomes(k) {
        acc += p * match t {
            Next::State(j) => &v[*j as usize],
            Next::Terminal(kind) => term.get(*kind),
        };
    }
    &m.reward_values[m.reward[k] as usize] + gamma * acc
}

/// The certified optimum of `m` at `gamma` (see the module docs).
///
/// # Errors
/// A singular system (a bug) or more than 10,000 exact rounds.
pub fn solve(
    m: &StochMdp,
    gamma: &BigRational,
    term: &TerminalValues,
) -> Result<StochSolution, String> {
    let tf = [
        to_f64(&term.values[0]),
        to_f64(&term.values[1]),
        to_f64(&term.values[2]),
    ];
    let mut policy = float_policy(m, to_f64(gamma), &tf);
    for rounds in 0..10_000 {
        let v = evaluate(m, gamma, term, &policy)?;
        let mut improved = false;
        let mut optimal = vec![0u8; m.n_states()];
        for s in 0..m.n_states() {
            let qs: Vec<BigRational> = m.pairs(s).map(|k| q_exact(m, gamma, term, &v, k)).collect();
            let best = qs.iter().max().expect("a state has an action");
            if *best > v[s] {
                policy[s] = qs
                    .iter()
                    .position(|x| x == best)
                    .expect("the max is an element");
                improved = true;
            }
            for (a, x) in qs.iter().enumerate() {
                if x == best {
                    optimal[s] |= 1 << a;
                }
            }
        }
        if !improved {
            return Ok(StochSolution {
                values: v,
                optimal,
                rounds,
            });
        }
    }
    Err("policy iteration did not converge in 10,000 exact rounds".into())
}

/// The probability of reaching each terminal kind from each state under `policy`
/// (`[success, failure]`; never terminating is the rest), exactly.
///
/// # Errors
/// A singular system (a bug).
pub fn absorption(m: &StochMdp, policy: &[usize]) -> Result<[Vec<BigRational>; 2], String> {
    let mut res: [Vec<BigRational>; 2] = Default::default();
    for (i, kind) in [TerminalKind::Success, TerminalKind::Failure]
        .into_iter()
        .enumerate()
    {
        // States that reach `kind` with positive probability: backward search.
        let live = can_reach(m, kind, |s| {
            let k = m.start[s] as usize + policy[s];
            k..k + 1
        });
        res[i] = reach_values(m, kind, &live, |s| m.start[s] as usize + policy[s])?;
    }
    Ok(res)
}

/// States from which `kind` is reached with positive probability using the pairs `acts(s)`.
fn can_reach<I: Iterator<Item = usize>>(
    m: &StochMdp,
    kind: TerminalKind,
    acts: impl Fn(usize) -> I,
) -> Vec<bool> {
    let n = m.n_states();
    let mut rev: Vec<Vec<u32>> = vec![Vec::new(); n];
    let mut live = vec![false; n];
    let mut queue = Vec::new();
    for s in 0..n {
        for k in acts(s) {
            for (t, _) in m.outcomes(k) {
                match t {
                    Next::State(j) => rev[*j as usize].push(s as u32),
                    Next::Terminal(x) if *x == kind && !live[s] => {
                        live[s] = true;
                        queue.push(s);
                    }
                    _ => {}
                }
            }
        }
    }
    while let Some(j) = queue.pop() {
        for &s in &rev[j] {
            if !live[s as usize] {
                live[s as usize] = true;
                queue.push(s as usize);
            }
        }
    }
    live
}

/// Reach probabilities of `kind` under the pair `pair(s)` of each state: 0 off `live`, the
/// exact solution on it (nonsingular: every live state leaves `live` with positive
/// probability within |S| steps).
fn reach_values(
    m: &StochMdp,
    kind: TerminalKind,
    live: &[bool],
    pair: impl Fn(usize) -> usize,
) -> Result<Vec<BigRational>, String> {
    let n = m.n_states();
    let ids: Vec<usize> = (0..n).filter(|&s| live[s]).collect();
    let mut local = vec![u32::MAX; n];
    for (i, &s) in ids.iter().enumerate() {
        local[s] = i as u32;
    }
    let mut rows: Vec<Row> = Vec::with_capacity(ids.len());
    let mut b = Vec::with_capacity(ids.len());
    for &s in &ids {
        let mut r = BigRational::zero();
        let mut row: Row = Vec::new();
        for (t, p) in m.outcomes(pair(s)) {
            match t {
                Next::State(j) if live[*j as usize] => {
                    let c = local[*j as usize];
                    match row.iter_mut().find(|(x, _)| *x == c) {
                        Some((_, x)) => *x += p,
                        None => row.push((c, p.clone())),
                    }
                }
                Next::Terminal(x) if *x == kind => r += p,
                _ => {}
            }
        }
        rows.push(row);
        b.push(r);
    }
    let sol = sparse_exact::solve(&rows, b)?;
    let mut out = vec![BigRational::zero(); n];
    for (i, &s) in ids.iter().enumerate() {
        out[s] = sol[i].clone();
    }
    Ok(out)
}

fn actions_of(mask: u8) -> impl Iterator<Item = usize> {
    (0..8).filter(move |a| mask >> a & 1 == 1)
}

/// The least (`max = false`) or greatest success probability from each state over the
/// policies taking only actions of `allowed`, exactly (see the module docs).
///
/// # Errors
/// A singular system (a bug) or no convergence.
pub fn success_extreme(
    m: &StochMdp,
    allowed: &[u8],
    max: bool,
) -> Result<Vec<BigRational>, String> {
    let n = m.n_states();
    let pairs_of = |s: usize| actions_of(allowed[s]).map(move |a| m.start[s] as usize + a);
    let q = |x: &[BigRational], k: usize, live: &[bool]| -> BigRational {
        let mut acc = BigRational::zero();
        for (t, p) in m.outcomes(k) {
            match t {
                Next::State(j) if live[*j as usize] => acc += p * &x[*j as usize],
                Next::Terminal(TerminalKind::Success) => acc += p,
                _ => {}
            }
        }
        acc
    };
    // `live`: states whose extreme is positive.
    let (live, mut policy): (Vec<bool>, Vec<usize>) = if max {
        // Some allowed path reaches success; start from actions that step closer to it.
        let live = can_reach(m, TerminalKind::Success, pairs_of);
        (live.clone(), closer_policy(m, allowed, &live))
    } else {
        // Zero where some allowed policy avoids success forever (greatest fixpoint).
        let mut avoid = vec![true; n];
        loop {
            let mut changed = false;
            for s in 0..n {
                if avoid[s]
                    && !pairs_of(s).any(|k| {
                        m.outcomes(k).iter().all(|(t, _)| match t {
                            Next::State(j) => avoid[*j as usize],
                            Next::Terminal(x) => *x != TerminalKind::Success,
                        })
                    })
                {
                    avoid[s] = false;
                    changed = true;
                }
            }
            if !changed {
                break;
            }
        }
        let live: Vec<bool> = avoid.iter().map(|a| !a).collect();
        let policy = (0..n)
            .map(|s| pairs_of(s).next().unwrap_or(m.start[s] as usize))
            .collect();
        (live, policy)
    };
    for _ in 0..10_000 {
        let x = reach_values(m, TerminalKind::Success, &live, |s| policy[s])?;
        let mut improved = false;
        for s in (0..n).filter(|&s| live[s]) {
            let mut best: Option<(usize, BigRational)> = None;
            for k in pairs_of(s) {
                let v = q(&x, k, &live);
                let better = match &best {
                    None => true,
                    Some((_, b)) => (max && v > *b) || (!max && v < *b),
                };
                if better {
                    best = Some((k, v));
                }
            }
            let (k, v) = best.expect("a live state has an allowed action");
            if (max && v > x[s]) || (!max && v < x[s]) {
                policy[s] = k;
                improved = true;
            }
        }
        if !improved {
            return Ok(x);
        }
    }
    Err("reachability policy iteration did not converge".into())
}

/// For states of `live`, an allowed pair with an outcome one step closer to success (BFS
/// distance over the allowed pairs); the first allowed pair elsewhere.
fn closer_policy(m: &StochMdp, allowed: &[u8], live: &[bool]) -> Vec<usize> {
    let n = m.n_states();
    let mut dist = vec![u32::MAX; n];
    let mut policy: Vec<usize> = (0..n)
        .map(|s| {
            m.start[s] as usize + (allowed[s] != 0) as usize * allowed[s].trailing_zeros() as usize
        })
        .collect();
    // Bellman-Ford style rounds are O(n · pairs); a BFS on the reversed graph is O(pairs).
    let mut rev: Vec<Vec<(u32, usize)>> = vec![Vec::new(); n];
    let mut frontier = Vec::new();
    for s in 0..n {
        for a in actions_of(allowed[s]) {
            let k = m.start[s] as usize + a;
            for (t, _) in m.outcomes(k) {
                match t {
                    Next::State(j) => rev[*j as usize].push((s as u32, k)),
                    Next::Terminal(TerminalKind::Success) if dist[s] == u32::MAX => {
                        dist[s] = 0;
                        policy[s] = k;
                        frontier.push(s);
                    }
                    _ => {}
                }
            }
        }
    }
    let mut head = 0;
    while head < frontier.len() {
        let j = frontier[head];
        head += 1;
        for &(s, k) in &rev[j] {
            if dist[s as usize] == u32::MAX {
                dist[s as usize] = dist[j] + 1;
                policy[s as usize] = k;
                frontier.push(s as usize);
            }
        }
    }
    debug_assert!((0..n).all(|s| !live[s] || dist[s] != u32::MAX));
    policy
}
