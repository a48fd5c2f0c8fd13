//! The learner on the real MiniGrid tasks: features, expert demonstrations and one run.
//!
//! INTERFACE CONTRACT (shared by the `gail` and `experiments` work):
//! [`RunSpec`] -> [`run`] -> [`RunOutput`]. The body of [`run`] is being written.

use crate::envs::{EnvKind, Variant};
use crate::error::{Error, Result};
use crate::gail::{Evaluation, GailConfig, UpdateStats};
use crate::rewards::RewardFn;

/// One training run.
#[derive(Clone, Debug)]
pub struct RunSpec {
    /// The task.
    pub env: EnvKind,
    /// Its rules (paper by default).
    pub variant: Variant,
    /// The GAIL reward row; `None` trains PPO on the env's own reward (the sanity baseline).
    pub reward: Option<RewardFn>,
    /// The run's seed (learner, env streams and evaluation all derive from it).
    pub seed: u64,
    /// Hyperparameters (shared by every row; `config.frames` is the budget).
    pub config: GailConfig,
    /// Expert episodes used as demonstrations.
    pub demo_episodes: usize,
    /// Evaluation sizes, e.g. `[20, 1000]`: one [`Evaluation`] each, from separate seeds.
    pub eval_episodes: Vec<usize>,
}

/// What one run produces.
#[derive(Clone, Debug)]
pub struct RunOutput {
    /// One row per PPO update.
    pub curve: Vec<UpdateStats>,
    /// One evaluation per entry of `RunSpec::eval_episodes`, in the same order.
    pub evals: Vec<Evaluation>,
}

/// Trains and evaluates one run, calling `on_update` after every PPO update.
pub fn run(spec: &RunSpec, on_update: impl FnMut(&UpdateStats)) -> Result<RunOutput> {
    let _ = (spec, on_update);
    Err(Error::Other(
        "gail::minigrid::run is not written yet".into(),
    ))
}
