//! What a row is computed on: the solver inputs of independent components with their initial
//! states, and how a witness names a state and an action. A task's [`Prepared`] MDP is one;
//! a user's deterministic file ([`crate::mdpfile::det::DetFile`]) is another, so that every
//! analysis of a row (values, witnesses, thresholds in gamma, DAC windows, finite horizons)
//! is the same code on both.

use num_rational::BigRational;

use super::prepare::Prepared;
use crate::solve::DetMdp;

/// Independent components to solve (see the module docs).
pub trait Solvable: Sync {
    /// One solver input per component (`reward_values` is filled per row).
    fn dets(&self) -> &[DetMdp];
    /// Component `c`'s initial states with their exact probabilities (summing to 1 over all).
    fn initial(&self, c: usize) -> &[(u32, BigRational)];
    /// State `s` of component `c` as a witness shows it.
    fn state_label(&self, c: usize, s: usize) -> serde_json::Value;
    /// Action names.
    fn action_names(&self, actions: &[u8]) -> Vec<String>;
}

impl Solvable for Prepared {
    fn dets(&self) -> &[DetMdp] {
        &self.dets
    }
    fn initial(&self, c: usize) -> &[(u32, BigRational)] {
        &self.mdp.components[c].initial
    }
    fn state_label(&self, c: usize, s: usize) -> serde_json::Value {
        super::state_json(self.mdp.spec, &self.mdp.components[c].states[s])
    }
    fn action_names(&self, actions: &[u8]) -> Vec<String> {
        super::evaluate::action_names(actions)
    }
}
