//! Preparation of the rows: a task's MDP turned into solver inputs once, and the exact
//! rewards and absorbing reward each reward row pays on it.

use num_rational::BigRational;
use num_traits::Zero;
use rayon::prelude::*;

use super::options::{ExpertMode, Options};
use crate::envs::EnvSpec;
use crate::error::{Error, Result};
use crate::mdp::{builder, Component, TaskMdp, Transition};
use crate::rewards::{RewardFn, RewardPair};
use crate::solve::{DetMdp, Guarantee, Next, TerminalKind};

/// A task's MDP with each component turned into a solver input (reward indices: 1 = expert
/// action, 0 = any other), built once and shared by every reward row.
pub struct Prepared {
    /// The enumerated MDP.
    pub mdp: TaskMdp,
    /// One solver input per component; `reward_values` is filled per row.
    pub dets: Vec<DetMdp>,
}

/// Enumerates `spec` and marks the expert actions.
pub fn prepare(spec: EnvSpec, expert: ExpertMode) -> Prepared {
    let mdp = builder::build(spec);
    let dets = mdp
        .components
        .par_iter()
        .map(|c| det_of(c, expert))
        .collect();
    Prepared { mdp, dets }
}

fn det_of(c: &Component, mode: ExpertMode) -> DetMdp {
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
        .map(|t| match *t {
            Transition::State(j) => Next::State(j),
            Transition::Success => Next::Terminal(TerminalKind::Success),
            Transition::Failure => Next::Terminal(TerminalKind::Failure),
        })
        .collect();
    let reward = (0..c.len() * 7)
        .map(|k| (expert[k / 7] >> (k % 7) & 1) as u16)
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
