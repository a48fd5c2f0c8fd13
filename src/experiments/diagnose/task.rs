//! What every checkpoint of one task shares, whatever the run's row: the pairs, the features,
//! the expert's support, the learner's chain; and the oracle optimum's witness per row.

use std::sync::Arc;

use num_rational::BigRational;

use crate::envs::EnvSpec;
use crate::error::{Error, Result};
use crate::gail::minigrid::FeatureMap;
use crate::gail::N_ACTIONS;
use crate::mdp::pairs::Pairs;
use crate::mdp::Transition;
use crate::pairsolve::{chain, per_pair};
use crate::rational::{self, Gamma};
use crate::rewards::table::{PairRewards, TableGuarantee};
use crate::rewards::RewardFn;

/// A task's shared data (module docs).
pub(super) struct Task {
    pub(super) pairs: Pairs,
    /// Active features of every state.
    pub(super) features: Vec<Vec<u32>>,
    /// Expert pairs (state, first shortest-path action), every state that has one.
    pub(super) expert: Vec<(u32, u8)>,
    /// Per pair id: on the expert's occupancy support (the pairs the first-action expert
    /// visits from the initial states of positive probability).
    pub(super) support: Vec<bool>,
    /// The learner's chain (predecessor lists), shared by every checkpoint.
    pub(super) chain: chain::ChainModel,
}

impl Task {
    pub(super) fn build(spec: EnvSpec) -> Result<Task> {
        let pairs = Pairs::build(spec);
        let map: Arc<FeatureMap> = FeatureMap::for_spec(spec);
        let features = map.features_of_all(&pairs.states);
        let expert: Vec<(u32, u8)> = (0..pairs.n_states() as u32)
            .filter_map(|s| pairs.first_expert(s).map(|a| (s, a as u8)))
            .collect();
        let chain = chain::ChainModel::new(&pairs.next, N_ACTIONS, &pairs.initial_p)
            .map_err(|e| Error::Other(format!("the learner's chain: {e}")))?;
        let support = occupancy_support(&pairs);
        Ok(Task {
            chain,
            pairs,
            features,
            expert,
            support,
        })
    }
}

/// The pairs the first-action expert visits from the initial states: a breadth-first search
/// along its actions. O(|S|).
pub fn occupancy_support(pairs: &Pairs) -> Vec<bool> {
    let mut on = vec![false; pairs.n_pairs()];
    let mut seen = vec![false; pairs.n_states()];
    let mut queue: std::collections::VecDeque<u32> = (0..pairs.n_states() as u32)
        .filter(|&s| pairs.initial_p[s as usize] > BigRational::default())
        .collect();
    for &s in &queue {
        seen[s as usize] = true;
    }
    while let Some(s) = queue.pop_front() {
        let Some(a) = pairs.first_expert(s) else {
            continue;
        };
        let id = Pairs::pair_id(s, a);
        on[id] = true;
        if let Transition::State(j) = pairs.next[id] {
            if !seen[j as usize] {
                seen[j as usize] = true;
                queue.push_back(j);
            }
        }
    }
    on
}

/// The witness of the oracle optimum (`verify`'s row) when it loops: the path from its
/// start, with the cycle's first index.
#[derive(Clone, Debug)]
pub struct OracleLoop {
    /// The states visited, from the start.
    pub states: Vec<u32>,
    /// The actions taken.
    pub actions: Vec<u8>,
    /// Where the cycle begins.
    pub cycle_start: usize,
}

impl OracleLoop {
    /// The cycle's pairs.
    pub fn cycle(&self) -> Vec<(u32, u8)> {
        self.states[self.cycle_start..]
            .iter()
            .zip(&self.actions[self.cycle_start..])
            .map(|(&s, &a)| (s, a))
            .collect()
    }
}

/// The absorbing reward a row's solve uses: the row's own [`RewardFn::absorbing`] decides,
/// for the learned and the oracle reward alike (the one place that does).
pub fn row_absorbing<T>(row: RewardFn, value: impl FnOnce() -> T) -> Option<T> {
    row.absorbing().then(value)
}

/// The oracle optimum's witness under `row` at `gamma`, if it loops.
pub fn oracle_loop(pairs: &Pairs, row: RewardFn, gamma: &Gamma) -> Result<Option<OracleLoop>> {
    let opts = crate::verify::Options::new(gamma.clone());
    let (pair, _) = crate::verify::row_rewards(row, &opts)?;
    let absorbing = crate::verify::absorbing_reward(row, &pair, &opts);
    // The two values in order of first use, as `PairRewards::from_exact` would give them,
    // without hashing a rational per pair.
    let mut values: Vec<BigRational> = Vec::with_capacity(2);
    // Index of the other's value and of the expert's, once first used.
    let mut slot: [Option<u32>; 2] = [None; 2];
    let index = (0..pairs.n_pairs())
        .map(|id| {
            let expert = pairs.first_expert((id / N_ACTIONS) as u32) == Some(id % N_ACTIONS);
            *slot[expert as usize].get_or_insert_with(|| {
                let v = if expert { &pair.expert } else { &pair.other };
                match values.iter().position(|x| x == v) {
                    Some(k) => k as u32,
                    None => {
                        values.push(v.clone());
                        values.len() as u32 - 1
                    }
                }
            })
        })
        .collect();
    let rewards = PairRewards {
        floats: values.iter().map(rational::to_f64).collect(),
        values,
        index,
        guarantee: TableGuarantee::Exact,
    };
    let absorbing = row_absorbing(row, || absorbing);
    let ev = per_pair::evaluate_optimum(pairs, &rewards, gamma, absorbing.as_ref())
        .map_err(|e| Error::Other(format!("the oracle solve failed: {e}")))?;
    Ok(ev.witness.and_then(|w| {
        Some(OracleLoop {
            cycle_start: w.cycle_start?,
            states: w.states,
            actions: w.actions,
        })
    }))
}
