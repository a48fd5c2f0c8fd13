//! The structure of a deterministic stationary policy: every state's path ends in a terminal
//! or in a cycle, so the states can be ordered so that each is evaluated after its successor.
//!
//! This is the shared skeleton of the float evaluation ([`super::float_pi`]), the exact
//! evaluation ([`super::exact_eval`]) and the outcome analysis ([`super::outcomes`]).
//!
//! # Complexity
//! [`evaluation_order`] is O(n_states) time and space: each state is pushed on the walk once.

use super::{DetMdp, Next};

/// One step of an evaluation order.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Step {
    /// A policy cycle: `cycle_states[start..start + len]`, in the order the policy visits them
    /// (the last one's successor is the first). Evaluate the cycle as a whole.
    Cycle {
        /// Offset in [`EvaluationOrder::cycle_states`].
        start: usize,
        /// Number of states on the cycle (1 for a self-loop).
        len: usize,
    },
    /// A state off any cycle whose successor is a terminal or an already evaluated state.
    Tree(u32),
}

/// States in an order where every successor comes first, cycles grouped.
#[derive(Clone, Debug, Default)]
pub struct EvaluationOrder {
    /// The steps.
    pub steps: Vec<Step>,
    /// Concatenated cycles (see [`Step::Cycle`]).
    pub cycle_states: Vec<u32>,
}

const NEW: u8 = 0;
const ON_PATH: u8 = 1;
const DONE: u8 = 2;

/// The evaluation order of `policy` on `mdp`.
///
/// Follows the policy from each unvisited state until it meets a terminal, an evaluated
/// state, or a state on the current walk (a new cycle); then emits the cycle and the walk's
/// remaining states in reverse.
///
/// # Complexity
/// O(n_states) time, O(n_states) auxiliary space.
pub fn evaluation_order(mdp: &DetMdp, policy: &[u8]) -> EvaluationOrder {
    let n = mdp.n_states;
    let mut walker = Walker {
        mark: vec![NEW; n],
        pos: vec![0u32; n],
        walk: Vec::new(),
    };
    let mut order = EvaluationOrder {
        steps: Vec::with_capacity(n),
        cycle_states: Vec::new(),
    };
    walker.order_from(mdp, policy, 0..n as u32, &mut order);
    order
}

/// The walks of [`evaluation_order`] as a reusable state, for orders of a few states at a
/// time: every state is *done* except those [`Walker::reopen`]ed, and a walk stops at a done
/// state (its value is known), so only the reopened states are ordered.
#[derive(Clone, Debug)]
pub(crate) struct Walker {
    mark: Vec<u8>,
    pos: Vec<u32>,
    walk: Vec<u32>,
}

impl Walker {
    /// A walker over `n` states, all done.
    pub(crate) fn all_done(n: usize) -> Walker {
        Walker {
            mark: vec![DONE; n],
            pos: vec![0u32; n],
            walk: Vec::new(),
        }
    }

    /// Marks `s` as still to be ordered.
    pub(crate) fn reopen(&mut self, s: u32) {
        self.mark[s as usize] = NEW;
    }

    /// Appends to `order` (cleared first) the evaluation order of the states not done that
    /// are reachable from `starts` along `policy`, and marks them done.
    ///
    /// # Complexity
    /// O(number of states ordered + length of `starts`).
    pub(crate) fn order_from(
        &mut self,
        mdp: &DetMdp,
        policy: &[u8],
        starts: impl IntoIterator<Item = u32>,
        order: &mut EvaluationOrder,
    ) {
        order.steps.clear();
        order.cycle_states.clear();
        let (mark, pos, walk) = (&mut self.mark, &mut self.pos, &mut self.walk);
        for s0 in starts {
            if mark[s0 as usize] != NEW {
                continue;
            }
            let mut cur = s0 as usize;
            loop {
                match mark[cur] {
                    DONE => break,
                    ON_PATH => {
                        let p = pos[cur] as usize;
                        let start = order.cycle_states.len();
                        order.cycle_states.extend_from_slice(&walk[p..]);
                        for &c in &walk[p..] {
                            mark[c as usize] = DONE;
                        }
                        order.steps.push(Step::Cycle {
                            start,
                            len: walk.len() - p,
                        });
                        walk.truncate(p);
                        break;
                    }
                    _ => {
                        mark[cur] = ON_PATH;
                        pos[cur] = walk.len() as u32;
                        walk.push(cur as u32);
                        match mdp.next(cur, policy[cur] as usize) {
                            Next::Terminal(_) => break,
                            Next::State(t) => cur = t as usize,
                        }
                    }
                }
            }
            while let Some(s) = walk.pop() {
                mark[s as usize] = DONE;
                order.steps.push(Step::Tree(s));
            }
        }
    }
}
