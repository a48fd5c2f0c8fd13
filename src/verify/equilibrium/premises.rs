//! The premises of `proofs/claim6-equilibrium.md`, checked on each component of a task: the
//! theorem that the neutral, bounded-neutral, DAC-logit and DAC rows succeed for every
//! discount factor and every `d_off` under the equilibrium discriminator holds on an MDP
//! where all three hold.
//!
//! The support is the set of pairs with reward index 1 (the expert's actions in the states the
//! expert visits from the initial states, [`crate::verify::prepare_with`]).
//!
//! # Complexity
//! O(n_states * n_actions) per component: one breadth-first search and one topological sort
//! of the support.

use std::collections::VecDeque;

use crate::solve::{DetMdp, Next, TerminalKind};

/// One premise of the equilibrium theorem.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Premise {
    /// Every state the expert visits from an initial state has a support action.
    ExpertNeverStranded,
    /// No support pair ends the episode in failure (or a timeout): the expert's paths end in
    /// success.
    SupportEndsInSuccess,
    /// The support pairs contain no cycle.
    SupportAcyclic,
}

impl Premise {
    /// The premise as the proof states it.
    pub fn text(self) -> &'static str {
        match self {
            Premise::ExpertNeverStranded => {
                "every state the expert visits from an initial state has a support action"
            }
            Premise::SupportEndsInSuccess => {
                "no support pair ends the episode other than in success"
            }
            Premise::SupportAcyclic => "the support contains no cycle",
        }
    }

    /// All of them, in the proof's order.
    pub const ALL: [Premise; 3] = [
        Premise::ExpertNeverStranded,
        Premise::SupportEndsInSuccess,
        Premise::SupportAcyclic,
    ];
}

/// A premise that fails on a component, with the state that breaks it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Broken {
    /// Which premise.
    pub premise: Premise,
    /// A state of the component that breaks it.
    pub state: usize,
}

impl std::fmt::Display for Broken {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "premise broken at state {}: {}",
            self.state,
            self.premise.text()
        )
    }
}

/// Checks every premise on one component whose support is reward index 1, from `initial`.
///
/// # Errors
/// The first premise broken (in [`Premise::ALL`] order) and a state breaking it.
pub fn check(d: &DetMdp, initial: &[u32]) -> Result<(), Broken> {
    check_graph(
        d.n_states,
        |_| d.n_actions,
        |s, a| d.reward_index(s, a) == 1,
        |s, a| std::iter::once(d.next(s, a)),
        initial,
    )
}

/// [`check`] on any MDP: `n` states, `actions(s)` actions in state `s`, support pairs `on`,
/// and every possible outcome of a pair (a stochastic MDP's support is acyclic, ends in
/// success and never strands the expert when every outcome of its pairs does: the proof
/// then holds trajectory by trajectory, almost surely).
///
/// # Errors
/// As [`check`].
pub fn check_graph<I: Iterator<Item = Next>>(
    n: usize,
    actions: impl Fn(usize) -> usize,
    on: impl Fn(usize, usize) -> bool,
    outcomes: impl Fn(usize, usize) -> I,
    initial: &[u32],
) -> Result<(), Broken> {
    // States the support reaches from the initial states.
    let mut seen = vec![false; n];
    let mut queue: VecDeque<usize> = VecDeque::new();
    for &s in initial {
        if !seen[s as usize] {
            seen[s as usize] = true;
            queue.push_back(s as usize);
        }
    }
    let mut order = Vec::new();
    while let Some(s) = queue.pop_front() {
        order.push(s);
        let mut any = false;
        for a in 0..actions(s) {
            if !on(s, a) {
                continue;
            }
            any = true;
            for t in outcomes(s, a) {
                match t {
                    Next::State(t) => {
                        if !seen[t as usize] {
                            seen[t as usize] = true;
                            queue.push_back(t as usize);
                        }
                    }
                    Next::Terminal(TerminalKind::Success) => {}
                    Next::Terminal(_) => {
                        return Err(Broken {
                            premise: Premise::SupportEndsInSuccess,
                            state: s,
                        })
                    }
                }
            }
        }
        if !any {
            return Err(Broken {
                premise: Premise::ExpertNeverStranded,
                state: s,
            });
        }
    }
    // Kahn's algorithm on the support edges among the reached states: a cycle leaves some
    // state with a positive in-degree.
    let mut indeg = vec![0usize; n];
    for &s in &order {
        for a in (0..actions(s)).filter(|&a| on(s, a)) {
            for t in outcomes(s, a) {
                if let Next::State(t) = t {
                    indeg[t as usize] += 1;
                }
            }
        }
    }
    let mut ready: Vec<usize> = order.iter().copied().filter(|&s| indeg[s] == 0).collect();
    let mut done = 0usize;
    while let Some(s) = ready.pop() {
        done += 1;
        for a in (0..actions(s)).filter(|&a| on(s, a)) {
            for t in outcomes(s, a) {
                if let Next::State(t) = t {
                    indeg[t as usize] -= 1;
                    if indeg[t as usize] == 0 {
                        ready.push(t as usize);
                    }
                }
            }
        }
    }
    if done < order.len() {
        let state = *order
            .iter()
            .find(|&&s| indeg[s] > 0)
            .expect("a state left on a cycle");
        return Err(Broken {
            premise: Premise::SupportAcyclic,
            state,
        });
    }
    Ok(())
}
