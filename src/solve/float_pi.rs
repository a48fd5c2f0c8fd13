//! `f64` policy iteration on a deterministic MDP: the candidate generator of the exact method
//! and the whole of [`super::Method::FloatPolicyIteration`].
//!
//! Policy evaluation is not iterative: along the policy each state's value is a path sum
//! ending in a terminal value or in a cycle value `(sum_{k<C} gamma^k r_k) / (1 - gamma^C)`,
//! computed in one pass over [`evaluation_order`]. That makes each round O(n * A) instead of
//! the O(n * A / (1 - gamma)) sweeps value iteration needs at `gamma = 0.99`.
//!
//! # Complexity
//! O(k * n_states * n_actions) time for k rounds (k is small in practice; capped at
//! [`MAX_ROUNDS`]), O(n_states) auxiliary space.

use super::policy_graph::{evaluation_order, Step};
use super::{DetMdp, Next};

/// Round cap; the exact stage repairs any remaining suboptimality, so stopping early is safe.
pub const MAX_ROUNDS: usize = 1000;

/// Result of [`policy_iteration`].
#[derive(Clone, Debug)]
pub struct FloatPolicy {
    /// The final policy (one action per state).
    pub policy: Vec<u8>,
    /// Its `f64` values.
    pub values: Vec<f64>,
    /// Rounds run.
    pub rounds: usize,
}

/// Relative improvement below which the float stage does not switch actions: float noise must
/// not make the policy oscillate between (near-)tied actions; the exact stage settles ties.
const SWITCH_TOL: f64 = 1e-11;

#[inline]
fn q_value(
    mdp: &DetMdp,
    rf: &[f64],
    gamma: f64,
    term: &[f64; 3],
    v: &[f64],
    s: usize,
    a: usize,
) -> f64 {
    let r = rf[mdp.reward_index(s, a) as usize];
    match mdp.next(s, a) {
        Next::State(t) => r + gamma * v[t as usize],
        Next::Terminal(k) => r + gamma * term[k.index()],
    }
}

/// `f64` values of `policy`, exact up to rounding (no iteration).
///
/// # Complexity
/// O(n_states) time and space.
pub fn evaluate(mdp: &DetMdp, gamma: f64, term: &[f64; 3], policy: &[u8]) -> Vec<f64> {
    let rf: Vec<f64> = mdp
        .reward_values
        .iter()
        .map(crate::rational::to_f64)
        .collect();
    evaluate_with(mdp, &rf, gamma, term, policy)
}

pub(crate) fn evaluate_with(
    mdp: &DetMdp,
    rf: &[f64],
    gamma: f64,
    term: &[f64; 3],
    policy: &[u8],
) -> Vec<f64> {
    let order = evaluation_order(mdp, policy);
    let mut v = vec![0.0; mdp.n_states];
    let r_of = |s: usize| rf[mdp.reward_index(s, policy[s] as usize) as usize];
    for step in &order.steps {
        match *step {
            Step::Tree(s) => {
                let s = s as usize;
                v[s] = q_value(mdp, rf, gamma, term, &v, s, policy[s] as usize);
            }
            Step::Cycle { start, len } => {
                let cyc = &order.cycle_states[start..start + len];
                let (mut sum, mut g) = (0.0, 1.0);
                for &c in cyc {
                    sum += g * r_of(c as usize);
                    g *= gamma;
                }
                // 1 - gamma^C without cancellation: -expm1(C ln gamma), with ln gamma from
                // ln_1p(gamma - 1) (the subtraction is exact for gamma in [1/2, 1]).
                let denom = -(len as f64 * (gamma - 1.0).ln_1p()).exp_m1();
                let c0 = cyc[0] as usize;
                v[c0] = sum / denom;
                for &c in cyc[1..].iter().rev() {
                    let c = c as usize;
                    v[c] = q_value(mdp, rf, gamma, term, &v, c, policy[c] as usize);
                }
            }
        }
    }
    v
}

/// States ordered by backward breadth-first distance from the terminal transitions (over all
/// actions), the rest after them in index order.
///
/// Improving states in this order, in place, lets an improvement near a terminal reach its
/// predecessors within the same sweep; plain Howard iteration on shortest-path-like problems
/// needs one round per step of path length (82 rounds instead of a handful on a 158 x 158
/// room with the constant negative reward).
pub(crate) fn sweep_order(mdp: &DetMdp) -> Vec<u32> {
    let n = mdp.n_states;
    let mut offsets = vec![0u32; n + 1];
    for i in 0..n * mdp.n_actions {
        if let Next::State(t) = mdp.next[i] {
            offsets[t as usize + 1] += 1;
        }
    }
    for i in 0..n {
        offsets[i + 1] += offsets[i];
    }
    let mut fill = offsets.clone();
    let mut preds = vec![0u32; offsets[n] as usize];
    for i in 0..n * mdp.n_actions {
        if let Next::State(t) = mdp.next[i] {
            preds[fill[t as usize] as usize] = (i / mdp.n_actions) as u32;
            fill[t as usize] += 1;
        }
    }
    let mut seen = vec![false; n];
    let mut order: Vec<u32> = Vec::with_capacity(n);
    for s in 0..n {
        if (0..mdp.n_actions).any(|a| matches!(mdp.next(s, a), Next::Terminal(_))) {
            seen[s] = true;
            order.push(s as u32);
        }
    }
    let mut head = 0;
    while head < order.len() {
        let t = order[head] as usize;
        head += 1;
        for &p in &preds[offsets[t] as usize..offsets[t + 1] as usize] {
            if !seen[p as usize] {
                seen[p as usize] = true;
                order.push(p);
            }
        }
    }
    order.extend((0..n as u32).filter(|&s| !seen[s as usize]));
    order
}

/// Policy iteration from `policy`, switching a state only when an action beats the current
/// action by more than a relative `1e-11` (so float noise cannot make ties oscillate).
///
/// The improvement sweep runs in backward-BFS order from the terminals, then in reverse, and updates values in place (Gauss-Seidel):
/// every state's value becomes its best Q-value under the values updated so far. Values
/// updated this way never exceed the new policy's true values (they only increase, and each
/// is attained by the new policy's action against smaller values), so this only speeds up
/// the search; each round still starts from a fresh path + cycle evaluation.
///
/// # Complexity
/// See the module docs.
pub fn policy_iteration(mdp: &DetMdp, gamma: f64, term: &[f64; 3], policy: Vec<u8>) -> FloatPolicy {
    policy_iteration_with(mdp, &reward_f64(mdp), gamma, term, policy)
}

/// The rewards of `mdp` rounded to nearest (without allocating, unlike `BigRational`'s
/// conversion of a double's rational, whose denominator is often above 2^53).
pub(crate) fn reward_f64(mdp: &DetMdp) -> Vec<f64> {
    mdp.reward_values
        .iter()
        .map(|v| super::exact_eval::nearest_f64(v.numer(), v.denom(), 0))
        .collect()
}

/// [`policy_iteration`] with the rewards already rounded ([`reward_f64`]).
pub(crate) fn policy_iteration_with(
    mdp: &DetMdp,
    rf: &[f64],
    gamma: f64,
    term: &[f64; 3],
    policy: Vec<u8>,
) -> FloatPolicy {
    policy_iteration_ordered(mdp, rf, gamma, term, policy, &sweep_order(mdp))
}

/// [`policy_iteration_with`] with the sweep order ([`sweep_order`]) computed already: the
/// problems of one component share it.
pub(crate) fn policy_iteration_ordered(
    mdp: &DetMdp,
    rf: &[f64],
    gamma: f64,
    term: &[f64; 3],
    mut policy: Vec<u8>,
    order: &[u32],
) -> FloatPolicy {
    let mut rounds = 0;
    loop {
        let mut values = evaluate_with(mdp, rf, gamma, term, &policy);
        rounds += 1;
        let mut changed = false;
        // Forward (outwards from the terminals), then backward: improvements that spread
        // from terminals and those that spread from profitable cycles both travel far
        // within one round.
        for &s in order.iter().chain(order.iter().rev()) {
            let s = s as usize;
            let p = policy[s] as usize;
            let qp = q_value(mdp, rf, gamma, term, &values, s, p);
            let mut best = (qp + SWITCH_TOL * (1.0 + qp.abs()), usize::MAX);
            for a in 0..mdp.n_actions {
                let q = q_value(mdp, rf, gamma, term, &values, s, a);
                if q > best.0 {
                    best = (q, a);
                }
            }
            if best.1 != usize::MAX {
                policy[s] = best.1 as u8;
                values[s] = best.0;
                changed = true;
            } else if qp > values[s] {
                values[s] = qp;
            }
        }
        if !changed || rounds >= MAX_ROUNDS {
            if changed {
                // In-place updates mixed policies; report the final policy's own values.
                values = evaluate_with(mdp, rf, gamma, term, &policy);
            }
            return FloatPolicy {
                policy,
                values,
                rounds,
            };
        }
    }
}

/// Bitmask of the actions within a relative `1e-9` of the best Q-value (float ties).
pub fn near_optimal_actions(mdp: &DetMdp, gamma: f64, term: &[f64; 3], values: &[f64]) -> Vec<u8> {
    let rf: Vec<f64> = mdp
        .reward_values
        .iter()
        .map(crate::rational::to_f64)
        .collect();
    (0..mdp.n_states)
        .map(|s| {
            let qs: Vec<f64> = (0..mdp.n_actions)
                .map(|a| q_value(mdp, &rf, gamma, term, values, s, a))
                .collect();
            let best = qs.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
            let tol = 1e-9 * (1.0 + best.abs());
            qs.iter()
                .enumerate()
                .filter(|(_, &q)| q >= best - tol)
                .fold(0u8, |m, (a, _)| m | (1 << a))
        })
        .collect()
}
