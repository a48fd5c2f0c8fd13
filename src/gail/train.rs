//! The outer training loop and the evaluation of a trained policy.

use std::time::Instant;

use rand::seq::SliceRandom;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::adam::Adam;
use super::discriminator::{self, correct, sigmoid, DiscEval, Discriminator};
use super::features::Demos;
use super::policy::{self, LinearPolicy};
use super::ppo::{ppo_update_with, PpoScratch};
use super::rollout::{gae_into, Batch, Segment, Worker, WrapperSpec};
use super::{GailConfig, GailError, GailReward, LearnEnv, RewardSpec, N_ACTIONS};

/// RNG streams of a run beyond the per-env ones (env `e` uses stream `e`).
const STREAM_MINIBATCH: u64 = 1 << 32;
const STREAM_DISC: u64 = (1 << 32) + 1;
const STREAM_PADDING: u64 = (1 << 32) + 2;

/// One row of the learning-curve CSV: the state of the run after one PPO update.
/// Optional fields are empty cells when undefined (no finished episode, or no discriminator).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct UpdateStats {
    /// PPO update number, from 1.
    pub update: u64,
    /// Env frames consumed so far (update * batch_size; DAC padding steps count as frames).
    pub frames: u64,
    /// Env episodes that ended during this update's rollout (a DAC-padded episode counts
    /// when its real part ends).
    pub episodes: u64,
    /// Mean env return of those episodes (the env's own reward, whatever PPO optimised).
    pub env_return: Option<f64>,
    /// Fraction of those episodes with env return > 0 (the env paid a reward: success).
    pub success_rate: Option<f64>,
    /// Mean real length (env steps) of those episodes.
    pub episode_length: Option<f64>,
    /// Mean per-step reward PPO optimised in this rollout (env or GAIL reward).
    pub reward_mean: f64,
    /// Mean D over all expert pairs (DAC-padded when DAC), with the discriminator that
    /// produced this rollout's rewards, i.e. before this update's discriminator training.
    pub d_expert: Option<f64>,
    /// Mean D over all learner pairs of this rollout, same discriminator.
    pub d_learner: Option<f64>,
    /// Fraction of expert pairs with h > 0 (ties count 1/2), same discriminator.
    pub disc_accuracy_expert: Option<f64>,
    /// Fraction of learner pairs with h < 0 (ties count 1/2), same discriminator.
    pub disc_accuracy_learner: Option<f64>,
    /// Mean logistic loss over this update's discriminator steps (each measured before its
    /// Adam step); empty when the discriminator is frozen or absent.
    pub disc_loss: Option<f64>,
    /// Mean policy entropy (nats) over all PPO minibatches of the update.
    pub entropy: f64,
    /// Mean k3 estimate of KL(old || new), mean((ratio - 1) - log ratio), over all minibatches.
    pub approx_kl: f64,
    /// Mean fraction of samples whose probability ratio was clipped, over all minibatches.
    pub clipfrac: f64,
    /// Mean (clipped) value loss 0.5 * (V - return)^2 over all minibatches.
    pub value_loss: f64,
    /// Mean clipped-surrogate policy loss over all minibatches.
    pub policy_loss: f64,
    /// 1 - Var(returns - values) / Var(returns) of the rollout's value predictions.
    pub explained_variance: Option<f64>,
    /// Frames per second of wall-clock time since the start of the run (the only column
    /// that is not a deterministic function of config and seed).
    pub fps: f64,
    /// Mean GAIL reward over all expert pairs (DAC-padded when DAC), same discriminator as
    /// `d_expert`; empty for the env-reward baseline.
    pub reward_expert: Option<f64>,
    /// Mean GAIL reward over all learner pairs of this rollout (equal to `reward_mean` for a
    /// GAIL row); empty for the env-reward baseline.
    pub reward_learner: Option<f64>,
    /// Real env frames consumed so far (`frames` without the DAC padding steps).
    pub real_frames: u64,
    /// DAC padding frames (absorbing-state steps) consumed so far; 0 for every other row.
    pub padding_frames: u64,
}

/// Everything a finished run returns.
#[derive(Clone, Debug)]
pub struct TrainResult {
    /// One row per PPO update.
    pub stats: Vec<UpdateStats>,
    /// The final policy.
    pub policy: LinearPolicy,
    /// The final discriminator (all zeros for env-reward and frozen runs).
    pub discriminator: Discriminator,
    /// Seconds per phase (machine-dependent, never written to a run file).
    pub phases: PhaseTimes,
}

/// Seconds this thread has run on a CPU (`CLOCK_THREAD_CPUTIME_ID` on 64-bit Linux, so a
/// loaded machine does not inflate the phases), else wall-clock seconds since the first call.
pub fn phase_clock() -> f64 {
    #[cfg(all(target_os = "linux", target_pointer_width = "64"))]
    {
        #[repr(C)]
        struct Timespec {
            sec: i64,
            nsec: i64,
        }
        extern "C" {
            fn clock_gettime(clock: i32, ts: *mut Timespec) -> i32;
        }
        const CLOCK_THREAD_CPUTIME_ID: i32 = 3;
        let mut ts = Timespec { sec: 0, nsec: 0 };
        // SAFETY: `ts` is a valid timespec (two 64-bit fields on 64-bit Linux).
        if unsafe { clock_gettime(CLOCK_THREAD_CPUTIME_ID, &mut ts) } == 0 {
            return ts.sec as f64 + ts.nsec as f64 * 1e-9;
        }
    }
    static START: std::sync::OnceLock<Instant> = std::sync::OnceLock::new();
    START.get_or_init(Instant::now).elapsed().as_secs_f64()
}

/// Seconds spent in each phase of [`train`] (on-CPU time of the training thread where the
/// OS reports it, see [`phase_clock`]), for the benches and profiles.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PhaseTimes {
    /// Demo validation and DAC padding of the expert data, model setup.
    pub setup: f64,
    /// Env stepping, features and the rollout policy's forward passes and sampling.
    pub rollout: f64,
    /// Batch assembly, GAIL rewards of the rollout, GAE, and the expert-side D evaluation.
    pub advantage: f64,
    /// The PPO epochs (forward, backward, grad clip and Adam per minibatch).
    pub ppo: f64,
    /// The discriminator's Adam steps.
    pub discriminator: f64,
    /// The per-update statistics row.
    pub stats: f64,
}

impl PhaseTimes {
    /// Sum over all phases.
    pub fn total(&self) -> f64 {
        self.setup + self.rollout + self.advantage + self.ppo + self.discriminator + self.stats
    }
}

/// [`train_with_progress`] without a progress callback.
pub fn train<E: LearnEnv>(
    cfg: &GailConfig,
    make_env: impl Fn() -> E,
    reward: RewardSpec<'_>,
    demos: &Demos,
    seed: u64,
) -> Result<TrainResult, GailError> {
    train_with_progress(cfg, make_env, reward, demos, seed, |_| {})
}

/// Trains a linear PPO agent for `cfg.num_updates(cfg.frames)` updates on `cfg.num_envs`
/// envs made by `make_env`, with the reward `reward` (demos are ignored for
/// [`RewardSpec::Env`]); calls `on_update` after every update (progress bars).
///
/// Random streams of `seed`: env `e` (actions, layout seeds) stream `e`; minibatch
/// permutations 2^32; discriminator sampling 2^32 + 1; DAC demo padding 2^32 + 2.
pub fn train_with_progress<E: LearnEnv>(
    cfg: &GailConfig,
    make_env: impl Fn() -> E,
    reward: RewardSpec<'_>,
    demos: &Demos,
    seed: u64,
    on_update: impl FnMut(&UpdateStats),
) -> Result<TrainResult, GailError> {
    train_with_checkpoints(cfg, make_env, reward, demos, seed, on_update, |_, _, _| {})
}

/// [`train_with_progress`] that also shows `on_params(update, policy, discriminator)` the
/// parameters before the first update (update 0) and after every update, so the caller can
/// save checkpoints; the callback cannot change the run.
///
/// Longer than 100 lines on purpose: it is the algorithm read top to bottom, as CleanRL's
/// single-file `ppo.py` is, its banners marking the phases. Each phase is already a call of
/// its own (`Worker::collect`, `rewards_and_advantages`, `ppo_update_with`,
/// `train_discriminator`, `stats_row`); what is left here is the setup and the state passed
/// between the phases, which a cut would only move into a struct of a dozen fields.
pub fn train_with_checkpoints<E: LearnEnv>(
    cfg: &GailConfig,
    make_env: impl Fn() -> E,
    reward: RewardSpec<'_>,
    demos: &Demos,
    seed: u64,
    mut on_update: impl FnMut(&UpdateStats),
    mut on_params: impl FnMut(u64, &LinearPolicy, &Discriminator),
) -> Result<TrainResult, GailError> {
    cfg.validate()?;
    let start = Instant::now();
    let mut phases = PhaseTimes::default();
    let mut lap = phase_clock();
    let mut clock = |slot: &mut f64| {
        let now = phase_clock();
        *slot += now - lap;
        lap = now;
    };
    let stream = |s: u64| {
        let mut r = ChaCha8Rng::seed_from_u64(seed);
        r.set_stream(s);
        r
    };

    // TRY NOT TO MODIFY: env setup
    let mut workers: Vec<Worker<E>> = (0..cfg.num_envs)
        .map(|e| Worker::new(make_env(), seed, e as u64))
        .collect();
    let n_features = workers[0].env.n_features();
    let spec = WrapperSpec {
        dac: matches!(reward, RewardSpec::Gail(g) if g.absorbing),
        // One extra input no real state uses; always allocated so that every reward row
        // has the same parameter shapes.
        absorbing: u32::try_from(n_features).expect("feature count fits in u32"),
        max_steps: workers[0].env.max_steps(),
    };
    let n_inputs = n_features + 1;
    let gail = match reward {
        RewardSpec::Env => None,
        RewardSpec::Gail(g) => Some(g),
    };
    let expert = expert_pairs(gail, demos, n_features, spec, &mut stream(STREAM_PADDING))?;
    let disc_trains = gail.is_some_and(|g| !g.frozen) && cfg.disc_learning_rate != 0.0;

    // ALGO LOGIC: model and optimiser setup
    let mut policy = LinearPolicy::new(n_inputs);
    let mut optimizer = Adam::new(policy.params().len(), cfg.learning_rate, cfg.adam_eps);
    let mut disc = Discriminator::new(n_inputs);
    let mut disc_optimizer =
        Adam::new(disc.params.len(), cfg.disc_learning_rate, cfg.disc_adam_eps);
    let mut mb_rng = stream(STREAM_MINIBATCH);
    let mut disc_rng = stream(STREAM_DISC);
    let mut expert_sampler = Sampler::new(expert.len(), &mut disc_rng);
    let mut segments: Vec<Segment> = (0..cfg.num_envs).map(|_| Segment::default()).collect();
    let mut batch = Batch::default();
    let mut ppo_scratch = PpoScratch::default();
    let mut expert_logits: Vec<f64> = Vec::new();

    let num_updates = cfg.num_updates(cfg.frames);
    let mut stats = Vec::with_capacity(num_updates as usize);
    on_params(0, &policy, &disc);
    let mut padding_frames = 0u64;
    clock(&mut phases.setup);
    for update in 1..=num_updates {
        if cfg.anneal_lr {
            let frac = 1.0 - (update - 1) as f64 / num_updates as f64;
            optimizer.lr = frac * cfg.learning_rate;
        }

        // ALGO LOGIC: rollout (envs in parallel, each into its own segment)
        workers
            .par_iter_mut()
            .zip(segments.par_iter_mut())
            .for_each(|(w, seg)| w.collect(&policy, cfg.num_steps, spec, seg));
        clock(&mut phases.rollout);

        // ALGO LOGIC: rewards, with the discriminator that was current during the rollout
        let learner_eval = rewards_and_advantages(
            &segments,
            &mut batch,
            gail,
            &disc,
            spec,
            cfg,
            &mut padding_frames,
        );
        // The expert pairs' logits once, for both their evaluation and their mean reward.
        expert_logits.clear();
        if gail.is_some() {
            expert_logits.extend(
                (0..expert.len()).map(|j| disc.logit(expert.features(j), expert.action(j))),
            );
        }
        let expert_eval = gail.map(|_| DiscEval::of_logits(expert_logits.iter().copied(), true));
        let reward_expert = gail.map(|g| {
            let total: f64 = expert_logits.iter().map(|&h| (g.from_logit)(h)).sum();
            total / expert.len() as f64
        });

        clock(&mut phases.advantage);

        // ALGO LOGIC: PPO update
        let ppo = ppo_update_with(
            &mut policy,
            &mut optimizer,
            &batch,
            cfg,
            &mut mb_rng,
            &mut ppo_scratch,
        );
        clock(&mut phases.ppo);

        // ALGO LOGIC: discriminator update on this rollout vs the expert
        let disc_loss = if disc_trains {
            Some(train_discriminator(
                &mut disc,
                &mut disc_optimizer,
                &batch,
                &expert,
                &mut expert_sampler,
                cfg,
                &mut disc_rng,
            ))
        } else {
            None
        };
        clock(&mut phases.discriminator);

        // TRY NOT TO MODIFY: record statistics
        let row = stats_row(
            update,
            cfg,
            &segments,
            &batch,
            Measured {
                gail: gail.is_some(),
                learner_eval,
                expert_eval,
                reward_expert,
                disc_loss,
                ppo,
                padding_frames,
                elapsed: start.elapsed().as_secs_f64(),
            },
        );
        on_update(&row);
        on_params(update, &policy, &disc);
        stats.push(row);
        clock(&mut phases.stats);
    }
    Ok(TrainResult {
        stats,
        policy,
        discriminator: disc,
        phases,
    })
}

/// The expert pairs the discriminator trains on: none for the env reward, the demos
/// (validated), padded with the absorbing state for DAC.
fn expert_pairs(
    gail: Option<GailReward<'_>>,
    demos: &Demos,
    n_features: usize,
    spec: WrapperSpec,
    padding_rng: &mut ChaCha8Rng,
) -> Result<Demos, GailError> {
    Ok(match gail {
        None => Demos::new(),
        Some(_) if demos.is_empty() => return Err(GailError::EmptyDemos),
        Some(g) => {
            demos.validate(n_features)?;
            if g.absorbing {
                demos.padded_with_absorbing(spec.absorbing, spec.max_steps, padding_rng)
            } else {
                demos.clone()
            }
        }
    })
}

/// The rollout's segments into `batch`, with their rewards (the env's, or the GAIL reward of
/// the discriminator `disc` that was current during the rollout) and GAE per env; returns the
/// learner side's D statistics (sums) and counts the DAC padding steps into `padding_frames`.
fn rewards_and_advantages(
    segments: &[Segment],
    batch: &mut Batch,
    gail: Option<GailReward<'_>>,
    disc: &Discriminator,
    spec: WrapperSpec,
    cfg: &GailConfig,
    padding_frames: &mut u64,
) -> DiscEval {
    batch.clear();
    let mut learner_eval = DiscEval::default();
    for seg in segments {
        let base = batch.len();
        batch.obs.extend_from(&seg.obs);
        batch.actions.extend_from_slice(&seg.actions);
        batch.logprobs.extend_from_slice(&seg.logprobs);
        batch.values.extend_from_slice(&seg.values);
        match gail {
            None => batch.rewards.extend_from_slice(&seg.env_rewards),
            Some(g) => {
                for t in 0..seg.actions.len() {
                    *padding_frames += u64::from(spec.dac && seg.obs.row(t) == [spec.absorbing]);
                    let h = disc.logit(seg.obs.row(t), seg.actions[t]);
                    learner_eval.mean_d += sigmoid(h);
                    learner_eval.accuracy += correct(h, false);
                    batch.rewards.push((g.from_logit)(h));
                }
            }
        }
        // GAE per env: its segment is a contiguous slice of the batch.
        let n = seg.actions.len();
        batch.advantages.resize(base + n, 0.0);
        batch.returns.resize(base + n, 0.0);
        gae_into(
            &batch.rewards[base..],
            &seg.values,
            &seg.dones,
            seg.last_value,
            seg.last_done,
            cfg.gamma,
            cfg.gae_lambda,
            &mut batch.advantages[base..],
            &mut batch.returns[base..],
        );
    }
    learner_eval
}

/// What one update measured, for its [`UpdateStats`] row.
struct Measured {
    gail: bool,
    learner_eval: DiscEval,
    expert_eval: Option<DiscEval>,
    reward_expert: Option<f64>,
    disc_loss: Option<f64>,
    ppo: super::ppo::PpoStats,
    padding_frames: u64,
    elapsed: f64,
}

/// The statistics row of update `update`.
fn stats_row(
    update: u64,
    cfg: &GailConfig,
    segments: &[Segment],
    batch: &Batch,
    m: Measured,
) -> UpdateStats {
    let Measured {
        gail,
        learner_eval,
        expert_eval,
        reward_expert,
        disc_loss,
        ppo,
        padding_frames,
        elapsed,
    } = m;
    let gail = gail.then_some(());
    let episodes: Vec<_> = segments.iter().flat_map(|s| s.episodes.iter()).collect();
    let n_ep = episodes.len();
    let mean_ep = |f: &dyn Fn(&super::rollout::EpisodeRecord) -> f64| {
        (n_ep > 0).then(|| episodes.iter().map(|e| f(e)).sum::<f64>() / n_ep as f64)
    };
    let bs = batch.len() as f64;
    let frames = update * cfg.batch_size() as u64;
    UpdateStats {
        update,
        frames,
        episodes: n_ep as u64,
        env_return: mean_ep(&|e| e.ret),
        success_rate: mean_ep(&|e| f64::from(u8::from(e.ret > 0.0))),
        episode_length: mean_ep(&|e| f64::from(e.len)),
        reward_mean: batch.rewards.iter().sum::<f64>() / bs,
        d_expert: expert_eval.map(|e| e.mean_d),
        d_learner: gail.map(|_| learner_eval.mean_d / bs),
        disc_accuracy_expert: expert_eval.map(|e| e.accuracy),
        disc_accuracy_learner: gail.map(|_| learner_eval.accuracy / bs),
        disc_loss,
        entropy: ppo.entropy,
        approx_kl: ppo.approx_kl,
        clipfrac: ppo.clipfrac,
        value_loss: ppo.value_loss,
        policy_loss: ppo.policy_loss,
        explained_variance: ppo.explained_variance,
        fps: frames as f64 / elapsed,
        reward_expert,
        reward_learner: gail.map(|_| batch.rewards.iter().sum::<f64>() / bs),
        real_frames: frames - padding_frames,
        padding_frames,
    }
}

/// `disc_steps` Adam steps of the logistic loss, each on `disc_batch_size` learner pairs and
/// as many expert pairs. Learner pairs: successive chunks of a random permutation of the
/// rollout (each pair used once per pass, like stable-baselines' `iterbatches`). Expert pairs:
/// a running cursor over a permutation of all demo pairs, reshuffled when exhausted.
/// Returns the mean loss (each step's loss measured before its update).
fn train_discriminator(
    disc: &mut Discriminator,
    optimizer: &mut Adam,
    batch: &Batch,
    expert: &Demos,
    expert_sampler: &mut Sampler,
    cfg: &GailConfig,
    rng: &mut ChaCha8Rng,
) -> f64 {
    let mut learner_sampler = Sampler::new(batch.len(), rng);
    let mut grad = vec![0.0; disc.params.len()];
    let mut total = 0.0;
    let mut ex: Vec<(&[u32], u8)> = Vec::with_capacity(cfg.disc_batch_size);
    let mut le: Vec<(&[u32], u8)> = Vec::with_capacity(cfg.disc_batch_size);
    let mut buf = Vec::with_capacity(cfg.disc_batch_size);
    for _ in 0..cfg.disc_steps {
        ex.clear();
        ex.extend((0..cfg.disc_batch_size).map(|_| {
            let j = expert_sampler.next(rng);
            (expert.features(j), expert.action(j))
        }));
        le.clear();
        le.extend((0..cfg.disc_batch_size).map(|_| {
            let j = learner_sampler.next(rng);
            (batch.obs.row(j), batch.actions[j])
        }));
        total += crate::with_exp!(|x| {
            let l =
                discriminator::loss_and_grad_with(x, &disc.params, &ex, &le, &mut grad, &mut buf);
            optimizer.step_scaled_clear(&mut disc.params, &mut grad, 1.0);
            l
        });
    }
    total / cfg.disc_steps as f64
}

/// Draws indices 0..n without replacement, starting a new random permutation when one is used up.
struct Sampler {
    perm: Vec<u32>,
    pos: usize,
}

impl Sampler {
    fn new(n: usize, rng: &mut impl Rng) -> Self {
        let mut perm: Vec<u32> = (0..n as u32).collect();
        perm.shuffle(rng);
        Self { perm, pos: 0 }
    }

    fn next(&mut self, rng: &mut impl Rng) -> usize {
        if self.pos == self.perm.len() {
            self.perm.shuffle(rng);
            self.pos = 0;
        }
        self.pos += 1;
        self.perm[self.pos - 1] as usize
    }
}

/// Outcome of [`evaluate`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Evaluation {
    /// Episodes played.
    pub episodes: u64,
    /// Episodes with env return > 0.
    pub successes: u64,
    /// successes / episodes.
    pub success_rate: f64,
    /// Mean env return.
    pub mean_return: f64,
    /// Env return of each episode, in order.
    pub returns: Vec<f64>,
}

/// Plays `n_episodes` episodes of `env` with `policy`, layouts and actions drawn from a
/// `ChaCha8Rng` seeded with `seed`. Actions are *sampled* from the stochastic policy, not
/// taken greedily: that is the policy PPO optimised and the one the authors evaluated
/// (stable-baselines' `predict` is stochastic by default). No DAC padding: only the real
/// episode matters. An episode also stops after `max_steps` steps should the env not
/// truncate by itself.
pub fn evaluate<E: LearnEnv>(
    policy: &LinearPolicy,
    env: &mut E,
    n_episodes: usize,
    seed: u64,
) -> Evaluation {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut feats = Vec::new();
    let mut returns = Vec::with_capacity(n_episodes);
    for _ in 0..n_episodes {
        env.reset(rng.gen());
        let mut ret = 0.0;
        for _ in 0..env.max_steps() {
            feats.clear();
            env.features(&mut feats);
            let out = policy.forward(&feats);
            let logits: [f64; N_ACTIONS] = out[..N_ACTIONS].try_into().unwrap();
            let (a, _) = policy::sample(&logits, rng.gen());
            let (r, terminated, truncated) = env.step(a);
            ret += r;
            if terminated || truncated {
                break;
            }
        }
        returns.push(ret);
    }
    let successes = returns.iter().filter(|&&r| r > 0.0).count() as u64;
    let n = n_episodes.max(1) as f64;
    Evaluation {
        episodes: n_episodes as u64,
        successes,
        success_rate: successes as f64 / n,
        mean_return: returns.iter().sum::<f64>() / n,
        returns,
    }
}
