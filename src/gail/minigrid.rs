//! The learner on the real MiniGrid tasks: features, expert demonstrations and one run.
//!
//! INTERFACE CONTRACT (shared by the `gail` and `experiments` work):
//! [`RunSpec`] -> [`run`] -> [`RunOutput`].
//!
//! - [`feature_map`]: the one feature map of every env and reward row ([`FeatureMap`]).
//! - [`demos`]: the exact shortest-path expert, its JSONL file format, and [`Demos`].
//! - [`MiniGridEnv`]: a MiniGrid env as a [`LearnEnv`].
//! - [`run`]: one training run and its final evaluations (its files are written by
//!   `experiments::run_files`).
//!
//! # Feature map
//! One definition ([`feature_map`]: base one-hot, egocentric objects x phase, pose x phase,
//! front cell x phase), instantiated per env by enumerating its reachable states and keeping
//! the features active in some but not all of them (exact); built once per process
//! ([`FeatureMap::for_spec`]). Its sizes per env, the sanity baselines and the learner's
//! throughput, as measured, are in the README ("The learner, measured").
//!
//! # Seeds
//! - Learner: `gail::train` with the run seed (env `e` draws its actions and layout seeds
//!   from ChaCha8 stream `e` of the run seed, see [`crate::gail::train`]).
//! - Layouts: a drawn 64-bit seed `x` becomes the `reset` seed `2^63 | (x >> 2)` while
//!   training and `2^63 | 2^62 | (x >> 2)` while evaluating ([`SeedUse`]); demonstrations use
//!   `1_000_000 + i` ([`demos::DEMO_SEED_BASE`]). The three sets of seeds are disjoint by
//!   construction (the layouts are not: the tasks have few).
//! - Evaluation `k` (of `RunSpec::eval_episodes`) runs [`evaluate`] with the ChaCha8 seed
//!   [`eval_seed`]`(seed, k)`, so the evaluations of a run are independent of each other and
//!   of training.

pub mod demos;
pub mod feature_map;

use std::collections::HashMap;
use std::sync::{Arc, Mutex, OnceLock};

pub use feature_map::FeatureMap;

use crate::envs::{Action, Env, EnvKind, EnvSpec, Variant};
use crate::error::{Error, Result};
use crate::gail::{
    evaluate, train_with_checkpoints, Demos, Discriminator, Evaluation, GailConfig, GailError,
    GailReward, LearnEnv, LinearPolicy, RewardSpec, UpdateStats,
};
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
    /// The parameters at the updates of [`checkpoint_updates`], in update order.
    pub checkpoints: Vec<Checkpoint>,
}

/// The learner's parameters after one PPO update (update 0: the zero initialisation).
#[derive(Clone, Debug, PartialEq)]
pub struct Checkpoint {
    /// Updates made.
    pub update: u64,
    /// The policy and value weights.
    pub policy: LinearPolicy,
    /// The discriminator weights (zero for the env-reward and frozen rows).
    pub discriminator: Discriminator,
}

/// The updates after which a run of `num_updates` updates saves a checkpoint with `k`
/// checkpoints asked for: 0 and floor(i * num_updates / k) for i = 1..k (so the last update
/// always), without repeats; `k = 0`: the last update only.
pub fn checkpoint_updates(num_updates: u64, k: usize) -> Vec<u64> {
    let k = k as u64;
    let mut out: Vec<u64> = if k == 0 {
        vec![num_updates]
    } else {
        (0..=k).map(|i| i * num_updates / k).collect()
    };
    out.dedup();
    out
}

/// The paper's frame budget of a task (protocol §4): Empty 2e5, DoorKey 1e6, DistShift1 1e6,
/// GoToDoor 5e6, RedBlueDoors 1e7.
pub fn paper_frames(kind: EnvKind) -> u64 {
    match kind {
        EnvKind::Empty => 200_000,
        EnvKind::DoorKey | EnvKind::DistShift1 => 1_000_000,
        EnvKind::GoToDoor => 5_000_000,
        EnvKind::RedBlueDoors => 10_000_000,
    }
}

/// Puts protocol §4's per-task budget into `config` where the caller did not choose one:
/// [`paper_frames`] unless `frames_given`, [`paper_num_steps`] unless `num_steps_given`.
pub fn apply_paper_budget(
    config: &mut GailConfig,
    kind: EnvKind,
    frames_given: bool,
    num_steps_given: bool,
) {
    if !frames_given {
        config.frames = paper_frames(kind);
    }
    if !num_steps_given {
        config.num_steps = paper_num_steps(kind);
    }
}

/// The paper's steps per env per rollout (protocol §4): 2048, RedBlueDoors 4096 (8 envs, so
/// 16384 and 32768 samples per update).
pub fn paper_num_steps(kind: EnvKind) -> usize {
    match kind {
        EnvKind::RedBlueDoors => 4096,
        _ => 2048,
    }
}

/// What a layout seed is used for; the reset seed is made from the drawn seed so that the
/// uses never share a seed (module docs).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SeedUse {
    /// Training rollouts: `2^63 | (x >> 2)`.
    Train,
    /// Evaluation episodes: `2^63 | 2^62 | (x >> 2)`.
    Eval,
}

impl SeedUse {
    /// The `reset` seed for a drawn 64-bit value `x`.
    pub fn reset_seed(self, x: u64) -> u64 {
        match self {
            SeedUse::Train => (1 << 63) | (x >> 2),
            SeedUse::Eval => (3 << 62) | (x >> 2),
        }
    }
}

/// The ChaCha8 seed of evaluation `k` of a run with seed `seed`:
/// `splitmix64(splitmix64(seed) ^ (k + 1) * 0xE7A1_5EED_0000_0001)`, unrelated to the
/// training streams (which seed ChaCha8 with `seed` itself).
pub fn eval_seed(seed: u64, k: usize) -> u64 {
    use crate::envs::rng::splitmix64;
    splitmix64(splitmix64(seed) ^ (k as u64 + 1).wrapping_mul(0xE7A1_5EED_0000_0001))
}

impl RunSpec {
    /// The env spec of the run.
    pub fn env_spec(&self) -> EnvSpec {
        EnvSpec::new(self.env, self.variant)
    }

    /// An env of the run, as [`run`] builds it (the same feature map whatever the reward row).
    pub fn learn_env(&self, seeds: SeedUse) -> MiniGridEnv {
        MiniGridEnv::new(self.env_spec(), seeds)
    }
}

/// A MiniGrid env seen through the shared [`FeatureMap`].
#[derive(Clone, Debug)]
pub struct MiniGridEnv {
    /// The env (its state is the current state of the episode).
    pub env: Env,
    map: Arc<FeatureMap>,
    seeds: SeedUse,
}

impl MiniGridEnv {
    /// An env of `spec` (with its shared feature map) whose layouts are drawn for `seeds`.
    pub fn new(spec: EnvSpec, seeds: SeedUse) -> Self {
        Self::with_map(FeatureMap::for_spec(spec), seeds)
    }

    /// An env of the map's spec.
    pub fn with_map(map: Arc<FeatureMap>, seeds: SeedUse) -> Self {
        Self {
            env: Env::new(map.spec()),
            map,
            seeds,
        }
    }

    /// The feature map.
    pub fn map(&self) -> &Arc<FeatureMap> {
        &self.map
    }
}

impl LearnEnv for MiniGridEnv {
    fn n_features(&self) -> usize {
        self.map.n_features()
    }

    fn reset(&mut self, seed: u64) {
        self.env.reset(Some(self.seeds.reset_seed(seed)));
    }

    #[inline]
    fn step(&mut self, action: u8) -> (f64, bool, bool) {
        let a = Action::from_index(action).expect("the learner draws actions 0..7");
        let o = self.env.step(a);
        (o.reward, o.terminated, o.truncated)
    }

    #[inline]
    fn features(&self, out: &mut Vec<u32>) {
        self.map.features(&self.env.state, out)
    }

    fn max_steps(&self) -> u32 {
        self.env.spec.max_steps()
    }
}

/// The learner's demonstrations of `spec`: the first `n` expert episodes
/// ([`demos::expert_episodes`]) under the env's feature map, built once per process.
pub fn expert_demos(spec: EnvSpec, n: usize) -> Arc<Demos> {
    type Cache = Mutex<HashMap<(EnvSpec, usize), Arc<Demos>>>;
    static CACHE: OnceLock<Cache> = OnceLock::new();
    let cache = CACHE.get_or_init(Default::default);
    if let Some(d) = cache.lock().expect("demo cache").get(&(spec, n)) {
        return d.clone();
    }
    let map = FeatureMap::for_spec(spec);
    let d = Arc::new(demos::to_demos(&demos::expert_episodes(spec, n), &map));
    cache
        .lock()
        .expect("demo cache")
        .entry((spec, n))
        .or_insert(d)
        .clone()
}

fn gail_error(e: GailError) -> Error {
    match e {
        GailError::InvalidConfig(_) => Error::Usage(e.to_string()),
        _ => Error::Other(e.to_string()),
    }
}

/// Trains and evaluates one run, calling `on_update` after every PPO update.
///
/// - Env reward (`reward == None`): plain PPO on the env's reward.
/// - GAIL rows: the reward of the logit from [`RewardFn::from_logit`]; the two constant rows
///   freeze the zero-initialised discriminator (D = 0.5, learning rate 0); `dac` (positive
///   reward) and `dac-logit` (neutral reward) add the on-policy absorbing state (protocol §3).
/// - Demonstrations: [`expert_demos`]`(spec, demo_episodes)` (ignored by the env-reward run).
/// - Evaluation: for each `eval_episodes[k]`, [`evaluate`] of the final policy with the
///   ChaCha8 seed [`eval_seed`]`(seed, k)` on evaluation layouts ([`SeedUse::Eval`]).
pub fn run(spec: &RunSpec, on_update: impl FnMut(&UpdateStats)) -> Result<RunOutput> {
    spec.config.validate().map_err(gail_error)?;
    let env_spec = spec.env_spec();
    if spec.reward.is_some() && spec.demo_episodes == 0 {
        return Err(Error::Usage(
            "a GAIL run needs expert demonstrations: set demo_episodes > 0 (e.g. 1000)".into(),
        ));
    }
    let map = spec.learn_env(SeedUse::Train).map().clone();
    let demos = match spec.reward {
        None => Arc::new(Demos::new()),
        Some(_) => expert_demos(env_spec, spec.demo_episodes),
    };
    let from_logit = |h: f64| spec.reward.map_or(0.0, |r| r.from_logit(h));
    let reward = match spec.reward {
        None => RewardSpec::Env,
        Some(r) => RewardSpec::Gail(GailReward {
            from_logit: &from_logit,
            frozen: r.frozen_discriminator(),
            absorbing: r.absorbing(),
        }),
    };
    let wanted = checkpoint_updates(
        spec.config.num_updates(spec.config.frames),
        spec.config.checkpoints,
    );
    let mut checkpoints = Vec::with_capacity(wanted.len());
    let res = train_with_checkpoints(
        &spec.config,
        || MiniGridEnv::with_map(map.clone(), SeedUse::Train),
        reward,
        &demos,
        spec.seed,
        on_update,
        |update, policy, discriminator| {
            if wanted.binary_search(&update).is_ok() {
                checkpoints.push(Checkpoint {
                    update,
                    policy: policy.clone(),
                    discriminator: discriminator.clone(),
                });
            }
        },
    )
    .map_err(gail_error)?;
    let mut eval_env = MiniGridEnv::with_map(map.clone(), SeedUse::Eval);
    let evals = spec
        .eval_episodes
        .iter()
        .enumerate()
        .map(|(k, &n)| evaluate(&res.policy, &mut eval_env, n, eval_seed(spec.seed, k)))
        .collect();
    Ok(RunOutput {
        curve: res.stats,
        evals,
        checkpoints,
    })
}
