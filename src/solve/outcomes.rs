//! What optimal agents do: the canonical policy's outcome per state, and the success range
//! over **all** optimal policies.
//!
//! For `gamma < 1` the optimal stationary policies are exactly the policies that choose only
//! exactly-optimal actions, so questions about "every optimal policy" are graph questions on
//! the optimal-action graph `G` (an edge `s -> next(s, a)` for each optimal `a`):
//!
//! * `success_max(s)`: some optimal policy reaches success from `s`, i.e. `G` has a path from
//!   `s` to the success terminal (least fixed point: backward search from success).
//! * `success_min(s)`: every optimal policy reaches success from `s`, i.e. the "avoider"
//!   cannot stay away from success forever (least fixed point of the attractor
//!   `must(s) = for all optimal a: next is success or must(next)`; cycles in `G` that avoid
//!   success stay outside it, as they should). Memoryless avoidance suffices (safety games),
//!   so the stationary-policy reading and the history-dependent one agree.
//!
//! # Complexity
//! [`analyse`]: O(n_states * n_actions) time and space. [`trajectory`]: O(length) time,
//! O(n_states) space.

use std::collections::VecDeque;

use super::policy_graph::{evaluation_order, Step};
use super::{DetMdp, Next, Solution, TerminalKind};

/// Where the canonical optimal policy takes a state.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Outcome {
    /// The episode ends in this kind of terminal.
    Terminal(TerminalKind),
    /// The policy never terminates; `cycle_start` is the first state on the cycle reached.
    Loop {
        /// First state of the trajectory that lies on its cycle.
        cycle_start: u32,
    },
}

/// Per-state outcomes of an optimal solution.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Outcomes {
    /// Outcome of the canonical policy (lowest-index optimal action).
    pub canonical: Vec<Outcome>,
    /// `true` iff every optimal policy reaches success from the state.
    pub success_min: Vec<bool>,
    /// `true` iff some optimal policy reaches success from the state.
    pub success_max: Vec<bool>,
}

/// Outcomes of `sol` (an optimal solution of `mdp`).
///
/// # Complexity
/// O(n_states * n_actions) time and auxiliary space.
pub fn analyse(mdp: &DetMdp, sol: &Solution) -> Outcomes {
    Outcomes {
        canonical: canonical_outcomes(mdp, &sol.policy),
        success_min: success_min(mdp, &sol.optimal),
        success_max: success_max(mdp, &sol.optimal),
    }
}

/// Outcome of following `policy` from each state.
///
/// # Complexity
/// O(n_states) time and space.
pub fn canonical_outcomes(mdp: &DetMdp, policy: &[u8]) -> Vec<Outcome> {
    let order = evaluation_order(mdp, policy);
    let placeholder = Outcome::Terminal(TerminalKind::Timeout);
    let mut out = vec![placeholder; mdp.n_states];
    let mut on_cycle = vec![false; mdp.n_states];
    for step in &order.steps {
        match *step {
            Step::Cycle { start, len } => {
                for &c in &order.cycle_states[start..start + len] {
                    on_cycle[c as usize] = true;
                    out[c as usize] = Outcome::Loop { cycle_start: c };
                }
            }
            Step::Tree(s) => {
                let s = s as usize;
                out[s] = match mdp.next(s, policy[s] as usize) {
                    Next::Terminal(k) => Outcome::Terminal(k),
                    Next::State(t) if on_cycle[t as usize] => Outcome::Loop { cycle_start: t },
                    Next::State(t) => out[t as usize],
                };
            }
        }
    }
    out
}

/// Reverse optimal edges in CSR form: for each state, the `(pred, action)` pairs leading to it.
fn reverse_edges(mdp: &DetMdp, optimal: &[u8]) -> (Vec<u32>, Vec<u32>) {
    let n = mdp.n_states;
    let mut offsets = vec![0u32; n + 1];
    for s in 0..n {
        for a in 0..mdp.n_actions {
            if optimal[s] >> a & 1 == 1 {
                if let Next::State(t) = mdp.next(s, a) {
                    offsets[t as usize + 1] += 1;
                }
            }
        }
    }
    for i in 0..n {
        offsets[i + 1] += offsets[i];
    }
    let mut fill = offsets.clone();
    let mut preds = vec![0u32; offsets[n] as usize];
    for s in 0..n {
        for a in 0..mdp.n_actions {
            if optimal[s] >> a & 1 == 1 {
                if let Next::State(t) = mdp.next(s, a) {
                    preds[fill[t as usize] as usize] = s as u32;
                    fill[t as usize] += 1;
                }
            }
        }
    }
    (offsets, preds)
}

/// `true` where some path of optimal actions reaches the success terminal.
pub fn success_max(mdp: &DetMdp, optimal: &[u8]) -> Vec<bool> {
    let (offsets, preds) = reverse_edges(mdp, optimal);
    let mut reach: Vec<bool> = (0..mdp.n_states)
        .map(|s| {
            (0..mdp.n_actions).any(|a| {
                optimal[s] >> a & 1 == 1 && mdp.next(s, a) == Next::Terminal(TerminalKind::Success)
            })
        })
        .collect();
    close_backward(&offsets, &preds, &mut reach);
    reach
}

/// Marks every state with a path to a marked one: the backward closure of `reach` over the
/// reverse edges `preds[offsets[t]..offsets[t + 1]]` of each state `t`. O(states + edges).
pub(crate) fn close_backward(offsets: &[u32], preds: &[u32], reach: &mut [bool]) {
    let mut queue: VecDeque<usize> = (0..reach.len()).filter(|&s| reach[s]).collect();
    while let Some(t) = queue.pop_front() {
        for &p in &preds[offsets[t] as usize..offsets[t + 1] as usize] {
            if !reach[p as usize] {
                reach[p as usize] = true;
                queue.push_back(p as usize);
            }
        }
    }
}

/// The states that cannot avoid the marked ones: `remaining[s]` counts the edges of `s` not
/// yet known to lead there (0: `s` is marked), and a state is marked once every edge is. Each
/// reverse edge `preds[offsets[t]..offsets[t + 1]]` is one (predecessor, action) pair, so
/// parallel actions count separately. O(states + edges).
pub(crate) fn close_forced(offsets: &[u32], preds: &[u32], remaining: &mut [u32]) -> Vec<bool> {
    let mut must: Vec<bool> = remaining.iter().map(|&r| r == 0).collect();
    let mut queue: VecDeque<usize> = (0..must.len()).filter(|&s| must[s]).collect();
    while let Some(t) = queue.pop_front() {
        for &p in &preds[offsets[t] as usize..offsets[t + 1] as usize] {
            let p = p as usize;
            if !must[p] {
                remaining[p] -= 1;
                if remaining[p] == 0 {
                    must[p] = true;
                    queue.push_back(p);
                }
            }
        }
    }
    must
}

/// `true` where every policy using only optimal actions reaches the success terminal.
pub fn success_min(mdp: &DetMdp, optimal: &[u8]) -> Vec<bool> {
    let (offsets, preds) = reverse_edges(mdp, optimal);
    // remaining[s]: optimal actions of s not yet known to force success.
    let mut remaining: Vec<u32> = (0..mdp.n_states)
        .map(|s| {
            (0..mdp.n_actions)
                .filter(|&a| {
                    optimal[s] >> a & 1 == 1
                        && mdp.next(s, a) != Next::Terminal(TerminalKind::Success)
                })
                .count() as u32
        })
        .collect();
    close_forced(&offsets, &preds, &mut remaining)
}

/// How a [`Trajectory`] ends.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum End {
    /// In a terminal after the last action.
    Terminal(TerminalKind),
    /// The last action returns to `states[cycle_start]`; the cycle repeats forever.
    Loop,
}

/// A witness: the states visited and actions taken by a policy from a start state.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Trajectory {
    /// `states[i]` is where `actions[i]` is taken; `states[0]` is the start.
    pub states: Vec<u32>,
    /// One action per state in `states`.
    pub actions: Vec<u8>,
    /// For a loop: the index in `states` where the repeating cycle begins.
    pub cycle_start: Option<usize>,
    /// How it ends.
    pub end: End,
}

/// The trajectory of `policy` from `start`, up to termination or the first repeated state.
///
/// # Complexity
/// O(length) time (at most n_states steps), O(n_states) space.
pub fn trajectory(mdp: &DetMdp, start: usize, policy: &[u8]) -> Trajectory {
    let mut seen = vec![u32::MAX; mdp.n_states];
    let (mut states, mut actions) = (Vec::new(), Vec::new());
    let mut cur = start;
    loop {
        if seen[cur] != u32::MAX {
            return Trajectory {
                states,
                actions,
                cycle_start: Some(seen[cur] as usize),
                end: End::Loop,
            };
        }
        seen[cur] = states.len() as u32;
        let a = policy[cur];
        states.push(cur as u32);
        actions.push(a);
        match mdp.next(cur, a as usize) {
            Next::Terminal(k) => {
                return Trajectory {
                    states,
                    actions,
                    cycle_start: None,
                    end: End::Terminal(k),
                }
            }
            Next::State(t) => cur = t as usize,
        }
    }
}

/// The exact discounted return of a trajectory (for a loop, the cycle repeats forever).
///
/// Witness reports put this beside the expert's return.
///
/// # Complexity
/// O(length) rational operations.
pub fn trajectory_return(
    mdp: &DetMdp,
    gamma: &num_rational::BigRational,
    terminal: &super::TerminalValues,
    t: &Trajectory,
) -> num_rational::BigRational {
    use num_rational::BigRational;
    use num_traits::{One, Zero};
    let r = |i: usize| mdp.reward_value(t.states[i] as usize, t.actions[i] as usize);
    let n = t.states.len();
    // Horner from the back: G_i = r_i + gamma G_{i+1}.
    let tail = match (t.end, t.cycle_start) {
        (End::Terminal(k), _) => terminal.get(k).clone(),
        (End::Loop, Some(c)) => {
            // Value at the cycle start: cycle sum / (1 - gamma^C); G_n is that value again.
            let mut sum = BigRational::zero();
            for i in (c..n).rev() {
                sum = r(i) + gamma * &sum;
            }
            sum / (BigRational::one() - num_traits::pow(gamma.clone(), n - c))
        }
        (End::Loop, None) => BigRational::zero(),
    };
    let mut g = tail;
    for i in (0..n).rev() {
        g = r(i) + gamma * &g;
    }
    g
}
