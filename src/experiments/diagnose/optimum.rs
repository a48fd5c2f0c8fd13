//! A checkpoint's optimum under its learned reward, and which checkpoints share one.
//!
//! The optimum (infinite horizon, episode horizon, witness) is a function of the rewards
//! alone. Checkpoints whose rewards are bound to coincide therefore share one solve: a row
//! with a frozen discriminator (`const-positive`, `const-negative`) pays the same constant at
//! every checkpoint of every seed, and two checkpoints with bit-identical discriminator
//! parameters (say the initial ones of two seeds) give bit-identical logits. The key
//! ([`SolveKey`]) is built from what the rewards are computed from, never from a hash of
//! the results, so sharing cannot change an answer; only the solves repeated are saved.

use std::collections::HashMap;

use num_rational::BigRational;
use num_traits::ToPrimitive;

use super::model::{Learner, Optimum, Outcomes, Witness};
use super::GUARANTEE;
use crate::error::{Error, Result};
use crate::gail::minigrid::Checkpoint;
use crate::mdp::pairs::Pairs;
use crate::pairsolve::chain::ChainModel;
use crate::pairsolve::per_pair::{self, OutcomeMix};
use crate::rational::{self, Gamma};
use crate::rewards::table::PairRewards;
use crate::rewards::RewardFn;

/// What [`optimum`] finds for one reward.
#[derive(Clone, Debug)]
pub(super) struct Found {
    /// The infinite-horizon optimum.
    pub(super) optimum: Optimum,
    /// The time-aware optimum within the step limit (when asked for).
    pub(super) episode: Option<Optimum>,
    /// The canonical infinite-horizon policy run within the step limit.
    pub(super) stationary: Learner,
    /// The infinite-horizon optimum's witness.
    pub(super) witness: Option<Witness>,
}

/// Everything a checkpoint's learned rewards are computed from (besides the task): equal
/// keys, equal rewards.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub(super) struct SolveKey {
    row: RewardFn,
    gamma: String,
    /// The discriminator's parameters as bits, and DAC's absorbing input; `None` for a
    /// frozen discriminator, whose rewards do not read them.
    params: Option<(Vec<u64>, usize)>,
}

impl SolveKey {
    pub(super) fn new(
        row: RewardFn,
        gamma: &Gamma,
        absorbing_input: usize,
        c: &Checkpoint,
    ) -> Self {
        let params = (!row.frozen_discriminator()).then(|| {
            let bits = c.discriminator.params.iter().map(|x| x.to_bits()).collect();
            (bits, absorbing_input)
        });
        SolveKey {
            row,
            gamma: rational::format(gamma.get()),
            params,
        }
    }
}

/// For each key of `keys`, the index of its first occurrence (the one solved); and those
/// first occurrences in order, each with how many keys share it.
pub(super) fn first_of(keys: &[SolveKey]) -> (Vec<usize>, Vec<(usize, u64)>) {
    let mut seen: HashMap<&SolveKey, usize> = HashMap::new();
    let mut firsts: Vec<(usize, u64)> = Vec::new();
    let rep = keys
        .iter()
        .enumerate()
        .map(|(j, k)| {
            let slot = *seen.entry(k).or_insert_with(|| {
                firsts.push((j, 0));
                firsts.len() - 1
            });
            firsts[slot].1 += 1;
            firsts[slot].0
        })
        .collect();
    (rep, firsts)
}

fn optimum_of(success_min: &BigRational, success_max: &BigRational, mix: &OutcomeMix) -> Optimum {
    let f = |q: &BigRational| q.to_f64().unwrap_or(f64::NAN);
    Optimum {
        success_min: f(success_min),
        success_max: f(success_max),
        success_min_exact: rational::format(success_min),
        success_max_exact: rational::format(success_max),
        outcomes: Outcomes {
            success: f(&mix.success),
            failure: f(&mix.failure),
            looping: f(&mix.looping),
            timeout: f(&mix.timeout),
        },
        guarantee: GUARANTEE.into(),
    }
}

/// The infinite-horizon optimum under `rewards`, the optimum within the episode's step limit
/// (when `episode`), the first's canonical policy run on `chain` within the step limit, and
/// the first's witness.
pub(super) fn optimum(
    pairs: &Pairs,
    rewards: &PairRewards,
    absorbing: Option<&BigRational>,
    gamma: &Gamma,
    chain: &ChainModel,
    episode: bool,
) -> Result<Found> {
    let ev = per_pair::evaluate_optimum(pairs, rewards, gamma, absorbing)
        .map_err(|e| Error::Other(format!("exact solve failed: {e}")))?;
    let fin = episode
        .then(|| {
            per_pair::evaluate_finite(pairs, rewards, gamma, absorbing, pairs.spec().max_steps())
                .map_err(|e| Error::Other(format!("exact finite-horizon solve failed: {e}")))
        })
        .transpose()?;
    let witness = ev.witness.map(|w| Witness {
        end: w.end.into(),
        state: w.state,
        probability: rational::format(&w.probability),
        states: w.states,
        actions: w.actions,
        cycle_start: w.cycle_start,
    });
    // The canonical policy as a one-hot stochastic policy, for the chain.
    let mut onehot = vec![0.0; pairs.n_pairs()];
    for (s, &a) in ev.policy.iter().enumerate() {
        onehot[Pairs::pair_id(s as u32, a as usize)] = 1.0;
    }
    let ch = chain
        .evaluate(&onehot, pairs.spec().max_steps())
        .map_err(|e| Error::Other(format!("the optimum's chain: {e}")))?;
    Ok(Found {
        optimum: optimum_of(&ev.success_min, &ev.success_max, &ev.mix),
        episode: fin.map(|f| optimum_of(&f.success_min, &f.success_max, &f.mix)),
        stationary: super::learner_of(&ch),
        witness,
    })
}
