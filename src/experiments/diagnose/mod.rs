//! `rewardbias diagnose RUN_DIR...`: the task solved exactly under the discriminator that
//! learning produced, checkpoint by checkpoint, and why a run ends where it does.
//!
//! For each checkpoint of a run (`run_files::checkpoints`): the checkpoint's logit `h(s, a)`
//! on every reachable state-action pair ([`Pairs`], un-merged real colours) through the run's
//! own feature map (DAC: the absorbing input too), the run's reward row applied in `f64` and
//! each double converted to the rational it is ([`table::logit_rewards`]), then
//! - **optimum** (infinite horizon): [`per_pair::evaluate`] at the run's gamma (the decimal
//!   the run was configured with, e.g. 0.99 = 99/100): success over all optimal policies
//!   (`success_min`, `success_max`) and the canonical optimal policy's outcome mix, with a
//!   witness trajectory when it does not succeed. Guarantee `exact-for-learned`: exact for the
//!   learned doubles.
//! - **optimum_episode** (the episode's step limit): the same fields from the exact
//!   finite-horizon solve ([`per_pair::evaluate_finite`]).
//! - **learner**: the checkpoint's own stochastic policy evaluated on the MDP from the exact
//!   initial distribution within the step limit ([`chain::ChainModel`], `f64` with a
//!   rigorous error bound; [`chain::LANES`] checkpoints side by side, each with the doubles
//!   it gets alone).
//! - **D on the oracle's loop**: the mean learned `D` over the pairs of the cycle that the
//!   oracle discriminator's optimum loops on (the witness of `verify`'s row, if it loops),
//!   against the mean learned `D` over the expert's pairs (every state's first shortest-path
//!   action).
//!
//! **Attribution**, with "succeeds" meaning a success probability of at least 1/2 (the
//! optimum: `success_min`, every optimal policy): `biased` (neither the optimum nor the
//! learner succeeds), `optimisation` (the optimum succeeds, the learner does not),
//! `not-converged` (the learner succeeds although the optimum of its own reward does not),
//! `ok` (both succeed). A run's attribution is its final checkpoint's.
//!
//! # Complexity
//! Per checkpoint: O(|pairs| · active features) for the logits, one exact solve per distinct
//! (component, reward vector) (a learned, colour-sensitive `D` gives one per raw layout), and
//! O(T · |pairs|) for the learner's chain over T steps. Pairs, features and the oracle's
//! witness are built once per env and row.

use std::path::{Path, PathBuf};

use num_rational::BigRational;
use rayon::prelude::*;

use super::run_files::{checkpoints, files};
use super::scenario::Row;
use crate::error::{Error, Result};
use crate::gail::minigrid::Checkpoint;
use crate::gail::N_ACTIONS;
use crate::mdp::pairs::Pairs;
use crate::pairsolve::chain;
use crate::rational::{self, Gamma};
use crate::rewards::table::{self, PairRewards, TableKind};
use crate::rewards::RewardFn;

mod batch;
pub mod command;
pub mod labels;
mod model;
mod optimum;
mod output;
pub mod pictures;
mod stats;
mod task;
pub use batch::diagnose_with;
use batch::read_record;
pub use model::*;
pub use output::{render, Format};
pub use stats::{d_stats, loop_reward};
pub use task::{occupancy_support, oracle_loop, row_absorbing, OracleLoop};

/// The guarantee of every optimum reported.
pub const GUARANTEE: &str = "exact-for-learned";

/// A checkpoint's labels (module docs, [`labels`]): the optimum's verdict over both
/// horizons, the learner's label, and the attribution.
pub fn checkpoint_labels(
    stationary: &Learner,
    episode: Option<&Optimum>,
    learner: &Learner,
) -> (&'static str, &'static str, &'static str) {
    let st = labels::outcome(stationary.success);
    let opt = match episode {
        // The worst optimal policy's success, as for the other optima: a reward "succeeds"
        // only if every policy optimal for it does.
        Some(e) => labels::optimum(st, labels::outcome(e.success_min)),
        None => st,
    };
    let learner = labels::outcome(learner.success);
    (opt, learner, labels::attribution(opt, learner))
}

/// Run directories under `path`: itself if it holds `done.json`, else every
/// `runs/<env>/<row>/seed<S>/` of a reproduce output that does, in sorted order.
///
/// # Errors
/// Neither a run nor a reproduce directory.
pub fn run_dirs(path: &Path) -> Result<Vec<PathBuf>> {
    if path.join(files::DONE).is_file() {
        return Ok(vec![path.to_path_buf()]);
    }
    let runs = path.join("runs");
    if !runs.is_dir() {
        return Err(Error::Usage(format!(
            "{}: neither a finished run (no {}) nor a reproduce output (no runs/): pass a run directory or a reproduce -o directory",
            path.display(),
            files::DONE
        )));
    }
    let mut out = Vec::new();
    let list = |d: &Path| -> Result<Vec<PathBuf>> {
        let mut v: Vec<PathBuf> = std::fs::read_dir(d)
            .map_err(|e| Error::io(d, e))?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.is_dir())
            .collect();
        v.sort();
        Ok(v)
    };
    for env in list(&runs)? {
        for row in list(&env)? {
            for seed in list(&row)? {
                if seed.join(files::DONE).is_file() {
                    out.push(seed);
                }
            }
        }
    }
    Ok(out)
}

/// The learned rewards of a checkpoint: per pair (ids in the order of `features`, one entry
/// per state), the row's reward of the checkpoint's logit (exact rationals of the doubles),
/// and DAC's absorbing reward (the best action's there).
pub fn learned_rewards(
    features: &[Vec<u32>],
    c: &Checkpoint,
    row: RewardFn,
    absorbing_input: u32,
    path: &Path,
) -> Result<(PairRewards, Option<BigRational>)> {
    let per_state: Vec<[f64; N_ACTIONS]> = features
        .par_iter()
        .map(|f| c.discriminator.logits(f))
        .collect();
    let logits: Vec<f64> = per_state.into_iter().flatten().collect();
    let rewards = table::logit_rewards(&logits, row)
        .map_err(|(id, r)| table::not_finite(path, 0, id, row, TableKind::Logit, logits[id], r))?;
    let absorbing = row_absorbing(row, || {
        let best = learned_absorbing(c, row, absorbing_input as usize);
        rational::exact_double(best).ok_or_else(|| Error::Malformed {
            path: path.to_path_buf(),
            line: 1,
            field: "absorbing reward".into(),
            message: format!(
                "the checkpoint of update {} has a learned absorbing reward of {best}, not a finite number: its discriminator diverged; re-train the run",
                c.update
            ),
        })
    })
    .transpose()?;
    Ok((rewards, absorbing))
}

/// An absorbing row's learned absorbing reward per step: the best action's there.
fn learned_absorbing(c: &Checkpoint, row: RewardFn, absorbing_input: usize) -> f64 {
    (0..N_ACTIONS as u8)
        .map(|a| row.from_logit(c.discriminator.logit(&[absorbing_input as u32], a)))
        .fold(f64::NEG_INFINITY, f64::max)
}

/// The checkpoint's policy as `pi(a|s)` per pair id.
pub fn learner_policy(pairs: &Pairs, features: &[Vec<u32>], c: &Checkpoint) -> Vec<f64> {
    let per_state: Vec<[f64; N_ACTIONS]> = (0..pairs.n_states())
        .into_par_iter()
        .map(|s| c.policy.probs(&features[s]))
        .collect();
    per_state.into_iter().flatten().collect()
}

/// What [`diagnose_rewards`] finds for one checkpoint.
pub struct Diagnosed {
    /// The infinite-horizon optimum.
    pub optimum: Optimum,
    /// The optimum within the episode's step limit (when asked for).
    pub optimum_episode: Option<Optimum>,
    /// The canonical infinite-horizon optimal policy run within the step limit.
    pub optimum_stationary: Learner,
    /// A witness when the canonical infinite-horizon optimum does not succeed.
    pub witness: Option<Witness>,
    /// The learner's own policy on the chain.
    pub learner: Learner,
}

fn learner_of(ch: &chain::ChainOutcome) -> Learner {
    Learner {
        success: ch.success,
        failure: ch.failure,
        timeout: ch.timeout,
        error_bound: ch.error_bound,
    }
}

/// The optimum under `rewards` (infinite horizon, its canonical policy within the step limit,
/// and, when `episode`, the time-aware optimum within the step limit) and the learner's
/// chain, as a checkpoint report (without the D statistics, which need the discriminator).
pub fn diagnose_rewards(
    pairs: &Pairs,
    rewards: &PairRewards,
    absorbing: Option<&BigRational>,
    gamma: &Gamma,
    chain: &chain::ChainModel,
    policy: &[f64],
    episode: bool,
) -> Result<Diagnosed> {
    let found = optimum::optimum(pairs, rewards, absorbing, gamma, chain, episode)?;
    let ch = chain
        .evaluate(policy, pairs.spec().max_steps())
        .map_err(|e| Error::Other(format!("the learner's chain: {e}")))?;
    Ok(Diagnosed {
        optimum: found.optimum,
        optimum_episode: found.episode,
        optimum_stationary: found.stationary,
        witness: found.witness,
        learner: learner_of(&ch),
    })
}

fn mean_d(c: &Checkpoint, features: &[Vec<u32>], pairs: &[(u32, u8)]) -> f64 {
    if pairs.is_empty() {
        return f64::NAN;
    }
    let total: f64 = pairs
        .iter()
        .map(|&(s, a)| {
            crate::gail::discriminator::sigmoid(c.discriminator.logit(&features[s as usize], a))
        })
        .sum();
    total / pairs.len() as f64
}

/// Diagnoses every run under `paths` (module docs), `optimum_episode` included;
/// `on_checkpoint` is called after each checkpoint (progress). Everything is read and checked
/// before any solve.
///
/// # Errors
/// A path that is neither a run nor a reproduce output; a run of the stand-in runner; a run
/// without checkpoints (older than them); a checkpoint over another feature count; I/O.
pub fn diagnose(paths: &[PathBuf], on_checkpoint: &(dyn Fn(u64) + Sync)) -> Result<Diagnosis> {
    diagnose_with(paths, true, on_checkpoint)
}

/// The number of checkpoints `diagnose` will solve under `paths` (for a progress bar);
/// unreadable runs count 0 (`diagnose` reports them).
pub fn count_checkpoints(paths: &[PathBuf]) -> u64 {
    let mut n = 0;
    for p in paths {
        for dir in run_dirs(p).unwrap_or_default() {
            let ip = dir.join(checkpoints::DIR).join(checkpoints::INDEX);
            if let Ok(t) = std::fs::read_to_string(ip) {
                if let Ok(i) = serde_json::from_str::<checkpoints::CheckpointIndex>(&t) {
                    if i.reward != Row::EnvReward {
                        n += i.checkpoints.len() as u64;
                    }
                }
            }
        }
    }
    n
}
