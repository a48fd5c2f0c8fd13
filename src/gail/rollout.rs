//! Rollout storage, the per-env stepping loop (with the on-policy DAC absorbing-state
//! wrapper), and GAE.
//!
//! Names follow CleanRL's ppo.py (`obs`, `actions`, `logprobs`, `rewards`, `dones`,
//! `values`, `advantages`, `returns`). Storage is env-major (sample `e * num_steps + t`)
//! rather than CleanRL's `t * num_envs + e`: each env's segment is then written by one
//! thread and GAE runs over contiguous slices. Minibatches are random permutations, so the
//! layout does not change the algorithm.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::features::SparseRows;
use super::policy::{self, LinearPolicy};
use super::simd::ExpImpl;
use super::{LearnEnv, N_ACTIONS};

/// One finished env episode (real steps only; DAC padding excluded).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EpisodeRecord {
    /// Sum of env rewards.
    pub ret: f64,
    /// Number of real env steps.
    pub len: u32,
}

/// The rollout of one env over `num_steps` steps.
#[derive(Clone, Debug, Default)]
pub struct Segment {
    /// Observation features at each step (the absorbing feature alone in absorbing steps).
    pub obs: SparseRows,
    /// Actions taken.
    pub actions: Vec<u8>,
    /// log pi_old(a_t | s_t) under the rollout policy.
    pub logprobs: Vec<f64>,
    /// V_old(s_t) under the rollout policy.
    pub values: Vec<f64>,
    /// The env's own reward of each step (0 in absorbing steps).
    pub env_rewards: Vec<f64>,
    /// CleanRL's `dones[t]`: obs `t` is the first of a new episode (the previous step ended one).
    pub dones: Vec<bool>,
    /// `dones` of the observation after the last step.
    pub last_done: bool,
    /// V(s_T) of the observation after the last step, for bootstrapping.
    pub last_value: f64,
    /// Env episodes that ended during this rollout, in order.
    pub episodes: Vec<EpisodeRecord>,
}

impl Segment {
    fn clear(&mut self) {
        self.obs.clear();
        self.actions.clear();
        self.logprobs.clear();
        self.values.clear();
        self.env_rewards.clear();
        self.dones.clear();
        self.episodes.clear();
    }
}

/// One env plus its wrapper state and its own RNG stream (actions and layout seeds), so
/// envs can step in parallel without changing any random draw.
pub struct Worker<E> {
    /// The wrapped env.
    pub env: E,
    rng: ChaCha8Rng,
    /// Inside the DAC absorbing phase of the current episode.
    absorbing: bool,
    /// Steps of the current (wrapped) episode, padding included.
    t: u32,
    ep_return: f64,
    ep_len: u32,
    next_done: bool,
    scratch: Vec<u32>,
    /// Each step's softmax normaliser, until the segment's `ln`s are taken together.
    norms: Vec<f64>,
}

/// Settings of the env wrapper shared by all workers.
#[derive(Clone, Copy, Debug)]
pub struct WrapperSpec {
    /// Pad episodes with the absorbing state after a real terminal step (on-policy DAC).
    pub dac: bool,
    /// The feature index of the absorbing state (no real state uses it).
    pub absorbing: u32,
    /// Episode length limit that padding runs up to.
    pub max_steps: u32,
}

impl<E: LearnEnv> Worker<E> {
    /// Wraps `env`, drawing from stream `stream` of `seed`, and resets it.
    pub fn new(mut env: E, seed: u64, stream: u64) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(stream);
        env.reset(rng.gen());
        Self {
            env,
            rng,
            absorbing: false,
            t: 0,
            ep_return: 0.0,
            ep_len: 0,
            next_done: true,
            scratch: Vec::new(),
            norms: Vec::new(),
        }
    }

    /// Steps the env `num_steps` times with `policy`, overwriting `seg`.
    ///
    /// DAC wrapper (protocol §3): after a real terminal step the wrapper reports
    /// done = false and from then on shows the absorbing observation (env reward 0) until the
    /// episode has lasted `max_steps` steps; then the episode ends and the env is reset.
    /// Time-outs (`truncated`) end the episode, and the learner treats them as terminal.
    pub fn collect(
        &mut self,
        policy: &LinearPolicy,
        num_steps: usize,
        spec: WrapperSpec,
        seg: &mut Segment,
    ) {
        self.collect_with(super::simd::ScalarExp, policy, num_steps, spec, seg)
    }

    #[inline(always)]
    fn collect_with<X: ExpImpl>(
        &mut self,
        x: X,
        policy: &LinearPolicy,
        num_steps: usize,
        spec: WrapperSpec,
        seg: &mut Segment,
    ) {
        seg.clear();
        self.norms.clear();
        for _ in 0..num_steps {
            // ALGO LOGIC: action logic
            let absorbing = self.absorbing;
            let env = &self.env;
            let row = seg.obs.push_with(|v| {
                if absorbing {
                    v.push(spec.absorbing)
                } else {
                    env.features(v)
                }
            });
            let out = policy.forward(seg.obs.row(row));
            let logits: [f64; N_ACTIONS] = out[..N_ACTIONS].try_into().unwrap();
            let (action, shifted, norm) = policy::sample_parts_with(x, &logits, self.rng.gen());
            seg.actions.push(action);
            // Completed below: `shifted - ln norm`, the `ln`s four steps at a time.
            seg.logprobs.push(shifted);
            self.norms.push(norm);
            seg.values.push(out[N_ACTIONS]);
            seg.dones.push(self.next_done);

            // TRY NOT TO MODIFY: execute the game
            let (reward, done) = self.step(action, spec, &mut seg.episodes);
            seg.env_rewards.push(reward);
            self.next_done = done;
        }
        x.ln_slice(&mut self.norms);
        for (l, ln_norm) in seg.logprobs.iter_mut().zip(&self.norms) {
            *l -= *ln_norm;
        }
        self.scratch.clear();
        if self.absorbing {
            self.scratch.push(spec.absorbing);
        } else {
            self.env.features(&mut self.scratch);
        }
        seg.last_value = policy.forward(&self.scratch)[N_ACTIONS];
        seg.last_done = self.next_done;
    }

    /// One wrapped step: returns (env reward, episode over).
    fn step(
        &mut self,
        action: u8,
        spec: WrapperSpec,
        episodes: &mut Vec<EpisodeRecord>,
    ) -> (f64, bool) {
        self.t += 1;
        let (reward, done) = if self.absorbing {
            (0.0, self.t >= spec.max_steps)
        } else {
            let (r, terminated, truncated) = self.env.step(action);
            self.ep_return += r;
            self.ep_len += 1;
            if terminated || truncated {
                episodes.push(EpisodeRecord {
                    ret: self.ep_return,
                    len: self.ep_len,
                });
            }
            if spec.dac && terminated && self.t < spec.max_steps {
                self.absorbing = true;
                (r, false)
            } else {
                (r, terminated || truncated)
            }
        };
        if done {
            self.env.reset(self.rng.gen());
            self.absorbing = false;
            self.t = 0;
            self.ep_return = 0.0;
            self.ep_len = 0;
        }
        (reward, done)
    }
}

/// Generalised advantage estimation over one env's trajectory (CleanRL ppo.py L217-231).
///
/// `dones[t]` follows CleanRL: obs `t` starts a new episode, so the transition out of obs
/// `t` is terminal iff `dones[t + 1]` (or `last_done` for the last step), and no value is
/// bootstrapped across it. Returns `(advantages, returns)` with `returns = advantages + values`.
pub fn gae(
    rewards: &[f64],
    values: &[f64],
    dones: &[bool],
    last_value: f64,
    last_done: bool,
    gamma: f64,
    lambda: f64,
) -> (Vec<f64>, Vec<f64>) {
    let n = rewards.len();
    let (mut adv, mut ret) = (vec![0.0; n], vec![0.0; n]);
    gae_into(
        rewards, values, dones, last_value, last_done, gamma, lambda, &mut adv, &mut ret,
    );
    (adv, ret)
}

/// [`gae`] writing into caller-provided slices (no allocation in the training loop).
#[allow(clippy::too_many_arguments)]
pub fn gae_into(
    rewards: &[f64],
    values: &[f64],
    dones: &[bool],
    last_value: f64,
    last_done: bool,
    gamma: f64,
    lambda: f64,
    advantages: &mut [f64],
    returns: &mut [f64],
) {
    let n = rewards.len();
    assert!(values.len() == n && dones.len() == n && advantages.len() == n && returns.len() == n);
    let mut lastgaelam = 0.0;
    for t in (0..n).rev() {
        let (nextnonterminal, nextvalues) = if t == n - 1 {
            (1.0 - f64::from(u8::from(last_done)), last_value)
        } else {
            (1.0 - f64::from(u8::from(dones[t + 1])), values[t + 1])
        };
        let delta = rewards[t] + gamma * nextvalues * nextnonterminal - values[t];
        lastgaelam = delta + gamma * lambda * nextnonterminal * lastgaelam;
        advantages[t] = lastgaelam;
        returns[t] = lastgaelam + values[t];
    }
}

/// The flattened training batch of one PPO update (CleanRL's `b_*` tensors), env-major.
#[derive(Clone, Debug, Default)]
pub struct Batch {
    /// State features of each sample.
    pub obs: SparseRows,
    /// Actions taken.
    pub actions: Vec<u8>,
    /// log pi_old(a|s).
    pub logprobs: Vec<f64>,
    /// V_old(s).
    pub values: Vec<f64>,
    /// The reward PPO optimises (env reward, or the GAIL reward of the logit).
    pub rewards: Vec<f64>,
    /// GAE advantages.
    pub advantages: Vec<f64>,
    /// Value targets: advantages + values.
    pub returns: Vec<f64>,
}

impl Batch {
    /// Number of samples.
    pub fn len(&self) -> usize {
        self.actions.len()
    }

    /// True when empty.
    pub fn is_empty(&self) -> bool {
        self.actions.is_empty()
    }

    /// Empties the batch, keeping allocations.
    pub fn clear(&mut self) {
        self.obs.clear();
        self.actions.clear();
        self.logprobs.clear();
        self.values.clear();
        self.rewards.clear();
        self.advantages.clear();
        self.returns.clear();
    }
}
