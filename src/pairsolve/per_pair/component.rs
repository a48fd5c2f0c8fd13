//! The problems of one component (its raw layouts, each with its own rewards) solved over one
//! shared copy of the component's transitions.
//!
//! Each problem is solved by the float policy iteration of [`crate::solve::solve`] (the same
//! doubles: `PairRewards::floats` are the nearest doubles of the exact rewards, as the
//! one-problem path rounds them) and then certified by [`bounded_cert`] without exact
//! arithmetic. Under a learned `D` the rewards of a layout are distinct doubles and the
//! optimal action of almost every state is unique and clearly so, which that certificate
//! proves; any problem it cannot prove (ties, near-ties) is solved by the exact path
//! ([`super::solve_one`]: exact evaluation, exact certificate and improvement), so every
//! answer is the exact one either way.
//!
//! What the problems of a component share: the successor table, the expert's starting policy
//! and the improvement sweep order (built once per group), and no per-problem exact MDP is
//! built unless the exact path runs (or, for the exact values, one with the rewards of the
//! certified policy's pairs only).
//!
//! # Complexity
//! Per problem, O(k n_states n_actions) `f64` operations for k float rounds plus one
//! O(n_states n_actions) bounded certificate, no big numbers; per group, O(n_states
//! n_actions) to build the shared shape.

use std::sync::Arc;

use num_rational::BigRational;
use num_traits::Zero;

use super::{component_shape, solve_one, PairSolveError, Solved};
use crate::mdp::pairs::Pairs;
use crate::rational::Gamma;
use crate::rewards::table::PairRewards;
use crate::solve::bounded_cert::{self, Floats};
use crate::solve::{exact_eval, float_pi, outcomes, DetMdp, Outcome, TerminalKind, TerminalValues};

/// Problems of one component per group at most: groups are the unit of parallel work, so a
/// component with many layouts still spreads over the threads.
pub(super) const GROUP: usize = 16;

/// Solves the problems `ids` (`(component, reward index per pair)` of `problems`) of
/// component `c`, in order; `with_value`: each with the exact values of its optimal policy
/// (on the fast path, one exact evaluation of the certified policy).
#[allow(clippy::too_many_arguments)]
pub(super) fn solve_group(
    pairs: &Pairs,
    c: usize,
    ids: &[usize],
    problems: &[(usize, Vec<u32>)],
    rewards: &PairRewards,
    gamma: &Gamma,
    terminal: &TerminalValues,
    with_value: bool,
) -> Vec<Result<Solved, PairSolveError>> {
    let exact_one = |i: usize| solve_one(pairs, c, &problems[i].1, rewards, gamma, terminal);
    let Some(shape) = shared_shape(pairs, c) else {
        return ids.iter().map(|&i| exact_one(i)).collect();
    };
    let shape = Arc::new(shape);
    let order = float_pi::sweep_order(&shape);
    let f = Floats::new(gamma, terminal);
    let start = shape.expert_policy();
    let mut rf = vec![0.0f64; shape.next.len()];
    ids.iter()
        .map(|&i| {
            for (x, &g) in rf.iter_mut().zip(&problems[i].1) {
                *x = rewards.floats[g as usize];
            }
            let fp = float_pi::policy_iteration_ordered(
                &shape,
                &rf,
                f.gamma,
                &f.term,
                start.clone(),
                &order,
            );
            if !bounded_cert::unique_optimal(&shape, &rf, &f, &fp.policy, &fp.values) {
                return exact_one(i);
            }
            let mut solved = unique(Arc::clone(&shape), fp.policy);
            if with_value {
                let det = policy_mdp(&shape, &problems[i].1, rewards, &solved.policy);
                solved.exact = Some(exact_eval::evaluate(&det, gamma, terminal, &solved.policy));
            }
            Ok(solved)
        })
        .collect()
}

/// Component `c`'s transitions with reward index `i` at pair `i` (the problem's doubles are
/// then `rf[i]`), or `None` when its pairs do not fit the solver's `u16` indices.
fn shared_shape(pairs: &Pairs, c: usize) -> Option<DetMdp> {
    let mut shape = component_shape(pairs, c);
    let n = shape.next.len();
    if n > usize::from(u16::MAX) + 1 {
        return None;
    }
    shape.reward = (0..n).map(|i| i as u16).collect();
    // Never read: the exact path builds its own MDP.
    shape.reward_values.clear();
    Some(shape)
}

/// The component's transitions with the problem's exact rewards on `policy`'s pairs only (0
/// elsewhere): all that the exact evaluation of `policy` reads, without converting the
/// rewards of the other pairs (six in seven).
fn policy_mdp(shape: &DetMdp, idx: &[u32], rewards: &PairRewards, policy: &[u8]) -> DetMdp {
    let na = shape.n_actions;
    let mut reward = vec![0u16; shape.next.len()];
    let mut reward_values = Vec::with_capacity(policy.len() + 1);
    reward_values.push(BigRational::zero());
    for (s, &a) in policy.iter().enumerate() {
        let i = s * na + a as usize;
        // At most n_states + 1 values, below the pairs' count that `shared_shape` bounds.
        reward[i] = reward_values.len() as u16;
        reward_values.push(rewards.values[idx[i] as usize].clone());
    }
    DetMdp {
        n_states: shape.n_states,
        n_actions: na,
        next: shape.next.clone(),
        reward,
        reward_values,
        expert: shape.expert.clone(),
    }
}

/// A problem whose optimal policy is `policy`, its only optimal action per state: every
/// optimal policy is this one, so success over all of them is its own outcome.
fn unique(shape: Arc<DetMdp>, policy: Vec<u8>) -> Solved {
    let canonical = outcomes::canonical_outcomes(&shape, &policy);
    let success: Vec<bool> = canonical
        .iter()
        .map(|o| matches!(o, Outcome::Terminal(TerminalKind::Success)))
        .collect();
    Solved {
        det: shape,
        policy,
        exact: None,
        out: outcomes::Outcomes {
            canonical,
            success_min: success.clone(),
            success_max: success,
        },
    }
}
