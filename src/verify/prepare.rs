//! Preparation of the rows: a task's MDP turned into solver inputs once, and the exact
//! rewards and absorbing reward each reward row pays on it.

use num_rational::BigRational;
use num_traits::Zero;
use rayon::prelude::*;

use super::options::{Discriminator, ExpertMode, Options};
use crate::envs::EnvSpec;
use crate::error::{Error, Result};
use crate::mdp::{builder, Component, TaskMdp, Transition};
use crate::rewards::{RewardFn, RewardPair};
use crate::solve::{DetMdp, Guarantee};

/// A task's MDP with each component turned into a solver input (reward indices: 1 = expert
/// action, 0 = any other), built once and shared by every reward row.
pub struct Prepared {
    /// The enumerated MDP.
    pub mdp: TaskMdp,
    /// One solver input per component; `reward_values` is filled per row.
    pub dets: Vec<DetMdp>,
}

/// Enumerates `spec` and marks the expert actions (the action oracle).
pub fn prepare(spec: EnvSpec, expert: ExpertMode) -> Prepared {
    prepare_with(spec, expert, Discriminator::Action)
}

/// [`prepare`] for either oracle: with [`Discriminator::Occupancy`] only the expert pairs of
/// states the expert visits from the initial states are paid the expert value.
pub fn prepare_with(spec: EnvSpec, expert: ExpertMode, disc: Discriminator) -> Prepared {
    let mdp = builder::build(spec);
    let dets = mdp
        .components
        .par_iter()
        .map(|c| oracle_det(c, expert, disc))
        .collect();
    Prepared { mdp, dets }
}

/// The states the expert's trajectories visit from the component's initial states: a
/// breadth-first search along the actions of `expert`'s masks. O(|S| · |A|).
fn expert_visited(c: &Component, expert: &[u8]) -> Vec<bool> {
    let mut seen = vec![false; c.len()];
    let mut queue: std::collections::VecDeque<u32> = c.initial.iter().map(|&(s, _)| s).collect();
    for &s in &queue {
        seen[s as usize] = true;
    }
    while let Some(s) = queue.pop_front() {
        for a in 0..7 {
            if expert[s as usize] >> a & 1 == 1 {
                if let Transition::State(j) = c.next[s as usize * 7 + a] {
                    if !seen[j as usize] {
                        seen[j as usize] = true;
                        queue.push_back(j);
                    }
                }
            }
        }
    }
    seen
}

/// One component as a solver input for an oracle: reward index 1 on the pairs the oracle
/// scores as expert (under `disc`), 0 elsewhere; `reward_values` is left for the row to fill.
pub fn oracle_det(c: &Component, mode: ExpertMode, disc: Discriminator) -> DetMdp {
    let expert: Vec<u8> = c
        .shortest
        .iter()
        .map(|&m| match mode {
            ExpertMode::All => m,
            ExpertMode::First if m == 0 => 0,
            ExpertMode::First => 1 << m.trailing_zeros(),
        })
        .collect();
    let next = c
        .next
        .iter()
        .map(|&t| crate::pairsolve::per_pair::solver_next(t))
        .collect();
    let paid = match disc {
        Discriminator::Action => vec![true; c.len()],
        // The equilibrium's D = 1/2 region is the occupancy support.
        Discriminator::Occupancy | Discriminator::Equilibrium => expert_visited(c, &expert),
    };
    let reward = (0..c.len() * 7)
        .map(|k| (paid[k / 7] && expert[k / 7] >> (k % 7) & 1 == 1) as u16)
        .collect();
    DetMdp {
        n_states: c.len(),
        n_actions: 7,
        next,
        reward,
        reward_values: vec![BigRational::zero(), BigRational::zero()],
        expert,
    }
}

/// The exact rewards a row's discriminator pays, and what they are known to be.
pub fn row_rewards(row: RewardFn, opts: &Options) -> Result<(RewardPair<BigRational>, Guarantee)> {
    match &opts.eps {
        None => row
            .oracle(&opts.scale)
            .map(|p| (p, Guarantee::Exact))
            .map_err(|e| Error::Usage(e.to_string())),
        Some(eps) => {
            let p = row
                .imperfect(eps)
                .map_err(|e| Error::Usage(e.to_string()))?;
            let g = if p.expert.guarantee == Guarantee::Exact
                && p.other.guarantee == Guarantee::Exact
            {
                Guarantee::Exact
            } else {
                Guarantee::Float
            };
            let scale = &opts.scale;
            Ok((
                RewardPair {
                    expert: &p.expert.value * scale,
                    other: &p.other.value * scale,
                },
                g,
            ))
        }
    }
}

/// The per-step reward of the DAC rows' absorbing state for this run (0 for every other row).
pub fn absorbing_reward(
    row: RewardFn,
    pair: &RewardPair<BigRational>,
    opts: &Options,
) -> BigRational {
    if !row.absorbing() {
        return BigRational::zero();
    }
    opts.dac_absorbing
        .clone()
        .unwrap_or_else(|| pair.expert.clone())
}
