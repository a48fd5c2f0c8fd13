//! Exact tabular MDPs of the five tasks.
//!
//! Transitions are deterministic given the layout, so a task's MDP decomposes into one
//! [`Component`] per initial layout: the states reachable from that layout's initial agent
//! poses. Layouts that differ only by a consistent renaming of colours have identical
//! dynamics (every rule that depends on a colour compares two colours, or uses the door's
//! position), so they are merged into one component with their probabilities added: this is
//! what makes the reference GoToDoor's 2,079,360 initial states a few hundred components.
//!
//! - [`builder`]: enumeration (breadth first from the exact initial distribution).
//! - [`expert`]: the exact shortest-path planner to success.
//! - [`pairs`]: every reachable state-action pair with its real colours and observations,
//!   with stable ids (the table format of a user's own discriminator).

pub mod builder;
pub mod expert;
pub mod pairs;
pub mod reachable;

use num_rational::BigRational;

use crate::envs::{EnvSpec, EnvState};

/// Where an action leads.
#[derive(Clone, Copy, PartialEq, Eq, Hash, Debug)]
pub enum Transition {
    /// A non-terminal state of the same component.
    State(u32),
    /// The episode ends and the env pays a positive reward.
    Success,
    /// The episode ends without reward (lava, the wrong door, blue before red).
    Failure,
}

/// The reachable states of one initial layout (or of a class of colour-equivalent layouts).
#[derive(Clone, Debug)]
pub struct Component {
    /// The states, by id; `step_count` is 0 in all of them (time is not part of the state
    /// in the infinite-horizon analysis).
    pub states: Vec<EnvState>,
    /// `next[s * 7 + a]`.
    pub next: Vec<Transition>,
    /// Initial states of this component with their exact probability under `reset`
    /// (summing, over all components, to exactly 1).
    pub initial: Vec<(u32, BigRational)>,
    /// Steps from each state to success under the best policy (`u32::MAX`: unreachable).
    pub dist: Vec<u32>,
    /// Bitmask of the actions on a shortest path to success, per state (0 where success is
    /// unreachable).
    pub shortest: Vec<u8>,
    /// How many raw initial layouts were merged into this component.
    pub merged_layouts: usize,
}

impl Component {
    /// Number of states.
    pub fn len(&self) -> usize {
        self.states.len()
    }
    /// True when the component has no state.
    pub fn is_empty(&self) -> bool {
        self.states.is_empty()
    }
    /// The transition of action `a` in state `s`.
    #[inline]
    pub fn next(&self, s: usize, a: usize) -> Transition {
        self.next[s * 7 + a]
    }
}

/// A task's whole MDP: its components.
#[derive(Clone, Debug)]
pub struct TaskMdp {
    /// Task and rules.
    pub spec: EnvSpec,
    /// The components, in a fixed order (first appearance in the support enumeration).
    pub components: Vec<Component>,
    /// Number of distinct initial states of `reset` (before merging).
    pub initial_states: usize,
}

impl TaskMdp {
    /// Total number of states over all components.
    pub fn n_states(&self) -> usize {
        self.components.iter().map(Component::len).sum()
    }
}
