//! The statistics that say *why* a learned reward loops or not: the learned D on and off the
//! expert's support, and the learned reward on the oracle's witness cycle against the
//! expert's path from the same start.
//!
//! D alone does not separate the rows: a learned D below 1/2 on the oracle's loop is as true
//! of the positive row as of the neutral one, but `-log(1-D)` is positive for every D while
//! `log D - log(1-D)` is negative below 1/2. What decides whether an optimum loops is the sign
//! and size of the learned *reward* on the loop, against what the expert's path earns from the
//! same start, so both are reported, in the reward's own units.
//!
//! # Complexity
//! O(|pairs| · active features) per checkpoint for the D means (every pair's logit), O(|S|)
//! for the expert's path and O(cycle) for the loop.

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::task::OracleLoop;
use crate::gail::discriminator::sigmoid;
use crate::gail::minigrid::Checkpoint;
use crate::gail::N_ACTIONS;
use crate::mdp::pairs::Pairs;
use crate::mdp::Transition;
use crate::rewards::RewardFn;

/// The learned D averaged over three sets of pairs.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct DStats {
    /// Mean D over the expert's occupancy support (the pairs the expert visits).
    pub support: f64,
    /// Mean D over every other reachable pair.
    pub off_support: f64,
    /// Mean D over the pairs whose action ends the episode in failure (`null`: the task has
    /// none).
    pub failure_actions: Option<f64>,
}

/// The learned reward along the oracle optimum's witness (when the oracle loops).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct LoopReward {
    /// The witness's start (pair-space state id).
    #[serde(default)]
    pub start: u32,
    /// The cycle's length in steps.
    #[serde(default)]
    pub cycle_length: usize,
    /// Mean learned reward per step on the cycle.
    pub mean_per_step: f64,
    /// Discounted value of running the cycle forever from its first state.
    #[serde(default)]
    pub cycle_value: f64,
    /// Discounted value of the witness from its start (the path, then the cycle forever).
    pub witness_value: f64,
    /// Discounted value of the expert's path from the same start (to its terminal, absorbing
    /// state included for the absorbing rows).
    pub expert_value: f64,
}

/// Mean D on, off the support and on the failure actions. Per-state sums are collected in
/// state order and added sequentially, so the doubles do not depend on the threads.
pub fn d_stats(c: &Checkpoint, pairs: &Pairs, features: &[Vec<u32>], support: &[bool]) -> DStats {
    let per_state: Vec<[f64; 3]> = (0..pairs.n_states())
        .into_par_iter()
        .map(|s| {
            let h = c.discriminator.logits(&features[s]);
            let mut sums = [0.0; 3];
            for (a, &h) in h.iter().enumerate() {
                let id = Pairs::pair_id(s as u32, a);
                let d = sigmoid(h);
                sums[if support[id] { 0 } else { 1 }] += d;
                if pairs.next[id] == Transition::Failure {
                    sums[2] += d;
                }
            }
            sums
        })
        .collect();
    let mut total = [0.0; 3];
    for s in &per_state {
        for k in 0..3 {
            total[k] += s[k];
        }
    }
    let n_on = support.iter().filter(|&&b| b).count();
    let n_off = pairs.n_pairs() - n_on;
    let n_fail = pairs
        .next
        .iter()
        .filter(|&&t| t == Transition::Failure)
        .count();
    let mean = |s: f64, n: usize| if n == 0 { f64::NAN } else { s / n as f64 };
    DStats {
        support: mean(total[0], n_on),
        off_support: mean(total[1], n_off),
        failure_actions: (n_fail > 0).then(|| total[2] / n_fail as f64),
    }
}

/// The learned reward of `(s, a)`.
fn reward(c: &Checkpoint, features: &[Vec<u32>], row: RewardFn, s: u32, a: u8) -> f64 {
    row.from_logit(c.discriminator.logit(&features[s as usize], a))
}

/// [`LoopReward`] at discount `gamma`, with `absorbing` the learned absorbing reward per
/// step of an absorbing row (terminals are then worth `absorbing / (1 - gamma)`).
pub fn loop_reward(
    c: &Checkpoint,
    pairs: &Pairs,
    features: &[Vec<u32>],
    row: RewardFn,
    witness: &OracleLoop,
    gamma: f64,
    absorbing: Option<f64>,
) -> LoopReward {
    let cycle = witness.cycle();
    let rewards: Vec<f64> = cycle
        .iter()
        .map(|&(s, a)| reward(c, features, row, s, a))
        .collect();
    let len = rewards.len();
    let mut disc = 0.0;
    let mut g = 1.0;
    for r in &rewards {
        disc += g * r;
        g *= gamma;
    }
    // g is now gamma^len.
    let cycle_value = disc / (1.0 - g);
    let mut prefix = 0.0;
    let mut gp = 1.0;
    for k in 0..witness.cycle_start {
        prefix += gp * reward(c, features, row, witness.states[k], witness.actions[k]);
        gp *= gamma;
    }
    let start = witness.states[0];
    LoopReward {
        start,
        cycle_length: len,
        mean_per_step: rewards.iter().sum::<f64>() / len.max(1) as f64,
        cycle_value,
        witness_value: prefix + gp * cycle_value,
        expert_value: expert_value(c, pairs, features, row, start, gamma, absorbing),
    }
}

/// The discounted learned reward along the first-action expert's path from `start` to its
/// terminal (at most |S| steps: the expert's paths are shortest paths).
fn expert_value(
    c: &Checkpoint,
    pairs: &Pairs,
    features: &[Vec<u32>],
    row: RewardFn,
    start: u32,
    gamma: f64,
    absorbing: Option<f64>,
) -> f64 {
    let (mut v, mut g, mut s) = (0.0, 1.0, start);
    for _ in 0..pairs.n_states() {
        let Some(a) = pairs.first_expert(s) else {
            return f64::NAN;
        };
        v += g * reward(c, features, row, s, a as u8);
        g *= gamma;
        match pairs.next[Pairs::pair_id(s, a)] {
            Transition::State(j) => s = j,
            Transition::Success | Transition::Failure => {
                return v + g * absorbing.map_or(0.0, |b| b / (1.0 - gamma));
            }
        }
    }
    f64::NAN
}

/// [`N_ACTIONS`] is the discriminator's action count; the pair ids assume it.
const _: () = assert!(N_ACTIONS == 7);
