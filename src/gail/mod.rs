//! Linear PPO and GAIL on sparse binary features (protocol §3-4).
//!
//! Read in this order: [`GailConfig`] (every hyperparameter, protocol defaults), [`LearnEnv`]
//! (what an env must offer), [`train`] (the outer loop: rollout -> GAIL rewards -> GAE ->
//! [`ppo::ppo_update`] -> discriminator update -> one [`UpdateStats`] row), [`evaluate`].
//!
//! Order within an update follows the authors' stack (`imitation`'s AdversarialTrainer over
//! stable-baselines): the rewards of a rollout come from the discriminator *as it was during
//! that rollout* (a reward wrapper around the env), then the generator (PPO) trains on them,
//! then the discriminator trains on that same rollout against the expert. Computing the
//! rewards right after the rollout, with the discriminator not yet updated, is therefore
//! exactly the authors' order.
//!
//! Fidelity to PPO (CleanRL's 13 core details, docs/rl-algorithms/ppo.md):
//! - kept: Adam eps 1e-5; clipped surrogate; clipped value loss; advantage normalisation per
//!   minibatch; one optimiser and one global grad-norm clip (0.5) over actor and critic;
//!   GAE; minibatch shuffling; no bootstrap through time-outs (treated as terminal, as the
//!   authors' 2020 gym did); entropy coefficient configurable (0 by default).
//! - changed: learning-rate annealing off by default (stable-baselines keeps 3e-4 constant);
//!   advantage std is the population std (numpy, as stable-baselines) rather than torch's
//!   unbiased one; env-major storage.
//! - not applicable: orthogonal init (linear models, zero init), shared network trunk,
//!   vectorised env resets (each env resets itself when its episode ends).
//!
//! Discriminator: logistic regression, Adam (lr 1e-3, eps 1e-8), `disc_steps` steps of
//! `disc_batch_size` learner + as many expert pairs, learner pairs from the latest rollout
//! only (protocol §4). No entropy bonus on the discriminator (stable-baselines' GAIL has one,
//! 1e-3; the protocol asks for the plain logistic loss).
//!
//! Determinism: every random draw comes from a `ChaCha8Rng` seeded from the run seed, one
//! stream per consumer (env `e` uses stream `e`; see [`train`]). Envs step in parallel with
//! rayon, but each writes its own segment and all reductions run in index order, so results
//! are bit-identical for any thread count. Only [`UpdateStats::fps`] depends on the machine.
#![deny(missing_docs)]

pub mod adam;
pub mod discriminator;
pub mod features;
pub mod minigrid;
pub mod policy;
pub mod ppo;
pub mod rollout;
pub mod simd;
mod train;

use clap::Parser;
use serde::{Deserialize, Serialize};

pub use discriminator::Discriminator;
pub use features::{Demos, SparseRows};
pub use policy::LinearPolicy;
pub use train::{
    evaluate, phase_clock, train, train_with_checkpoints, train_with_progress, Evaluation,
    PhaseTimes, TrainResult, UpdateStats,
};

/// Size of the action space: MiniGrid's 7 actions, all kept, as in the authors' code (one
/// definition, [`crate::envs::Action::COUNT`]).
pub const N_ACTIONS: usize = crate::envs::Action::COUNT;

/// The learner's numerics version, recorded in every run's `done.json` (`numerics`). 1: the
/// learner up to issue 27 (PyTorch's Adam ordering). 2: Adam with the bias corrections folded
/// into the step size and epsilon ([`adam::Adam::step_scaled_clear`]; docs/performance.md
/// "Issue 27: the numerics change"). `report` and `diagnose` refuse runs of another version.
pub const NUMERICS: u32 = 2;

/// What the learner needs from an environment.
pub trait LearnEnv: Send {
    /// Number of distinct binary state features (the feature space size).
    fn n_features(&self) -> usize;
    /// Reset to a fresh layout drawn from `seed`.
    fn reset(&mut self, seed: u64);
    /// Apply action 0..7; returns (env_reward, terminated, truncated).
    fn step(&mut self, action: u8) -> (f64, bool, bool);
    /// Append the indices of the active (value 1) features of the current state to `out`
    /// (sparse one-hot; each index below `n_features`, no duplicates).
    fn features(&self, out: &mut Vec<u32>);
    /// max_steps of the episode (needed for the DAC absorbing-state padding).
    fn max_steps(&self) -> u32;
}

/// Every hyperparameter of a PPO/GAIL run. Defaults are protocol §4's values.
///
/// The same struct is the `[train]` table of a scenario file (serde; unknown keys are an
/// error, missing keys take the defaults) and the flags of `rewardbias train` (clap), so the
/// doc comments below are both the schema documentation and the `--help` text.
#[derive(clap::Args, Serialize, Deserialize, Clone, Debug, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct GailConfig {
    /// Total env frames of the run (steps summed over all parallel envs, DAC padding steps
    /// included); the run makes frames / batch_size PPO updates, rounded down, at least one.
    #[arg(long, default_value_t = 1_000_000)]
    pub frames: u64,
    /// Number of parallel envs.
    #[arg(long, default_value_t = 8)]
    pub num_envs: usize,
    /// Steps per env per rollout (batch_size = num_envs * num_steps).
    #[arg(long, default_value_t = 2048)]
    pub num_steps: usize,
    /// Adam step size of the policy and value parameters.
    #[arg(long, default_value_t = 3e-4)]
    pub learning_rate: f64,
    /// Anneal the policy learning rate linearly to 0 over the run (CleanRL's default; the
    /// authors' stable-baselines PPO kept it constant, hence off).
    #[arg(long, default_value_t = false, action = clap::ArgAction::Set)]
    pub anneal_lr: bool,
    /// Discount factor gamma.
    #[arg(long, default_value_t = 0.99)]
    pub gamma: f64,
    /// GAE lambda.
    #[arg(long, default_value_t = 0.95)]
    pub gae_lambda: f64,
    /// Minibatches per epoch (minibatch_size = batch_size / num_minibatches).
    #[arg(long, default_value_t = 32)]
    pub num_minibatches: usize,
    /// Passes over the batch per PPO update.
    #[arg(long, default_value_t = 10)]
    pub update_epochs: usize,
    /// Normalise advantages per minibatch ((A - mean) / (std + 1e-8), population std), as
    /// stable-baselines PPO2 and CleanRL do.
    #[arg(long, default_value_t = true, action = clap::ArgAction::Set)]
    pub norm_adv: bool,
    /// Surrogate clipping coefficient (also the value clipping range).
    #[arg(long, default_value_t = 0.2)]
    pub clip_coef: f64,
    /// Clip the value loss around the rollout values (CleanRL's clip_vloss form).
    #[arg(long, default_value_t = true, action = clap::ArgAction::Set)]
    pub clip_vloss: bool,
    /// Entropy bonus coefficient.
    #[arg(long, default_value_t = 0.0)]
    pub ent_coef: f64,
    /// Value loss coefficient.
    #[arg(long, default_value_t = 0.5)]
    pub vf_coef: f64,
    /// Global gradient-norm clip over all policy and value parameters together.
    #[arg(long, default_value_t = 0.5)]
    pub max_grad_norm: f64,
    /// Adam epsilon of the policy optimiser.
    #[arg(long, default_value_t = 1e-5)]
    pub adam_eps: f64,
    /// Adam step size of the discriminator (0 freezes it, as the constant D = 0.5 rows do).
    #[arg(long, default_value_t = 1e-3)]
    pub disc_learning_rate: f64,
    /// Adam epsilon of the discriminator optimiser (TensorFlow/PyTorch default).
    #[arg(long, default_value_t = 1e-8)]
    pub disc_adam_eps: f64,
    /// Discriminator Adam steps per PPO update.
    #[arg(long, default_value_t = 32)]
    pub disc_steps: usize,
    /// Learner pairs per discriminator step, and as many expert pairs.
    #[arg(long, default_value_t = 512)]
    pub disc_batch_size: usize,
    /// Checkpoints of the policy, value and discriminator weights to save over the run, K:
    /// before the first update, after updates floor(i * updates / K) for i = 1..K (the last
    /// one is the end), docs/checkpoints.md. Does not change the run.
    #[arg(long, default_value_t = 10)]
    pub checkpoints: usize,
}

/// Wraps the config so clap can parse it alone: the clap defaults are the single source of
/// the default values, and [`Default`] reads them from here.
#[derive(Parser)]
struct DefaultsOnly {
    #[command(flatten)]
    cfg: GailConfig,
}

impl Default for GailConfig {
    fn default() -> Self {
        DefaultsOnly::parse_from(["rewardbias"]).cfg
    }
}

impl GailConfig {
    /// Samples per PPO update: num_envs * num_steps.
    pub fn batch_size(&self) -> usize {
        self.num_envs * self.num_steps
    }

    /// Samples per minibatch: batch_size / num_minibatches.
    pub fn minibatch_size(&self) -> usize {
        self.batch_size() / self.num_minibatches
    }

    /// PPO updates for a budget of `frames`: floor(frames / batch_size), at least one.
    pub fn num_updates(&self, frames: u64) -> u64 {
        (frames / self.batch_size() as u64).max(1)
    }

    /// Rejects settings the algorithm cannot run with.
    pub fn validate(&self) -> Result<(), GailError> {
        let bad = |m: &str| Err(GailError::InvalidConfig(m.to_string()));
        if self.num_envs == 0 || self.num_steps == 0 {
            return bad("num_envs and num_steps must be positive");
        }
        if self.num_minibatches == 0 || !self.batch_size().is_multiple_of(self.num_minibatches) {
            return bad("num_minibatches must divide num_envs * num_steps");
        }
        if self.disc_batch_size == 0 || self.disc_batch_size > self.batch_size() {
            return bad("disc_batch_size must be in 1..=num_envs * num_steps");
        }
        if !(0.0..=1.0).contains(&self.gamma) || !(0.0..=1.0).contains(&self.gae_lambda) {
            return bad("gamma and gae_lambda must be in [0, 1]");
        }
        Ok(())
    }
}

/// Which reward PPO maximises.
#[derive(Clone, Copy)]
pub enum RewardSpec<'a> {
    /// The env's own reward (`--env-reward`): plain PPO, the sanity baseline.
    Env,
    /// A GAIL reward from the discriminator.
    Gail(GailReward<'a>),
}

/// A GAIL reward row: a function of the logit, plus how the discriminator is run.
#[derive(Clone, Copy)]
pub struct GailReward<'a> {
    /// Reward as a function of h = log D - log(1 - D) (e.g. `rewards::RewardFn::from_logit`).
    pub from_logit: &'a (dyn Fn(f64) -> f64 + Sync),
    /// Never train the discriminator (learning rate 0): with its zero initialisation D = 0.5
    /// exactly, giving the constant +-log 0.5 rows.
    pub frozen: bool,
    /// On-policy DAC: pad episodes with a learned absorbing state (protocol §3).
    pub absorbing: bool,
}

impl std::fmt::Debug for RewardSpec<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            RewardSpec::Env => write!(f, "Env"),
            RewardSpec::Gail(g) => write!(
                f,
                "Gail {{ frozen: {}, absorbing: {} }}",
                g.frozen, g.absorbing
            ),
        }
    }
}

/// Errors of the learning code.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum GailError {
    /// A hyperparameter combination the algorithm cannot run with.
    #[error("invalid GAIL/PPO config: {0}")]
    InvalidConfig(String),
    /// GAIL needs at least one demonstration pair.
    #[error("GAIL needs expert demonstrations, got none")]
    EmptyDemos,
    /// A demo state uses a feature the env does not have.
    #[error("expert pair {pair} has feature index {index}, but the env has {n_features} features")]
    FeatureOutOfRange {
        /// Index of the offending (state, action) pair over all episodes.
        pair: usize,
        /// The out-of-range feature index.
        index: u32,
        /// The env's feature count.
        n_features: usize,
    },
    /// A demo action outside 0..7.
    #[error("expert pair {pair} has action {action}, outside 0..7")]
    InvalidAction {
        /// Index of the offending pair.
        pair: usize,
        /// The action.
        action: u8,
    },
}
