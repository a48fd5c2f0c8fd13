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
    let rf: Vec<f64> = mdp.reward_values.iter().map(super::to_f64).collect();
    evaluate_with(mdp, &rf, gamma, term, policy)
}

fn evaluate_with(mdp: &DetMdp, rf: &[f64], gamma: f64, term: &[f64; 3], policy: &[u8]) -> Vec<f64> {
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
                let c0 = cyc[0] as usize;
                v[c0] = sum / (1.0 - g);
                for &c in cyc[1..].iter().rev() {
                    let c = c as usize;
                    v[c] = q_value(mdp, rf, gamma, term, &v, c, policy[c] as usize);
                }
            }
        }
    }
    v
}

/// Howard policy iteration from `policy`, switching a state only when an action beats its
/// current value by more than a relative `1e-11`.
///
/// # Complexity
/// See the module docs.
pub fn policy_iteration(
    mdp: &DetMdp,
    gamma: f64,
    term: &[f64; 3],
    mut policy: Vec<u8>,
) -> FloatPolicy {
    let rf: Vec<f64> = mdp.reward_values.iter().map(super::to_f64).collect();
    let mut rounds = 0;
    loop {
        let values = evaluate_with(mdp, &rf, gamma, term, &policy);
        rounds += 1;
        let mut changed = false;
        for s in 0..mdp.n_states {
            let cur = values[s];
            let mut best = (cur + SWITCH_TOL * (1.0 + cur.abs()), usize::MAX);
            for a in 0..mdp.n_actions {
                let q = q_value(mdp, &rf, gamma, term, &values, s, a);
                if q > best.0 {
                    best = (q, a);
                }
            }
            if best.1 != usize::MAX {
                policy[s] = best.1 as u8;
                changed = true;
            }
        }
        if !changed || rounds >= MAX_ROUNDS {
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
    let rf: Vec<f64> = mdp.reward_values.iter().map(super::to_f64).collect();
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
