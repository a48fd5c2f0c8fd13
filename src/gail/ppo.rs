//! The PPO update, in the order of CleanRL's ppo.py L241-293 ("Optimizing the policy and
//! value network"), for the linear actor-critic of [`super::policy`].
//!
//! Kept from the 13 core details: clipped surrogate, clipped value loss, per-minibatch
//! advantage normalisation, one optimiser over actor and critic with global grad-norm
//! clipping, Adam eps 1e-5, optional LR annealing (off by default: stable-baselines, the
//! authors' stack, keeps 3e-4 constant). Orthogonal init does not apply (linear, zero init).

use rand::seq::SliceRandom;
use rand::Rng;

use super::adam::{add_into_and_norm, clip_coef, Adam};
use super::policy::{flat_mut, forward, softmax_parts_with, LinearPolicy, Row, COLS};
use super::rollout::Batch;
use super::simd::{ExpImpl, ScalarExp};
use super::{GailConfig, N_ACTIONS};

mod samples;

use samples::{Packed, Samples};

/// Diagnostics of one minibatch (means over its samples).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct MinibatchStats {
    /// Total loss pg_loss - ent_coef * entropy + vf_coef * value_loss.
    pub loss: f64,
    /// Clipped surrogate loss.
    pub policy_loss: f64,
    /// 0.5 * mean squared (possibly clipped) value error.
    pub value_loss: f64,
    /// Mean policy entropy (nats).
    pub entropy: f64,
    /// k3 estimator of KL(old || new): mean((ratio - 1) - log ratio).
    pub approx_kl: f64,
    /// Fraction of samples with |ratio - 1| > clip_coef.
    pub clipfrac: f64,
}

/// Diagnostics of one PPO update: each a mean over all minibatches of all epochs
/// (stable-baselines' convention), plus the explained variance of the rollout values.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PpoStats {
    /// See [`MinibatchStats::policy_loss`].
    pub policy_loss: f64,
    /// See [`MinibatchStats::value_loss`].
    pub value_loss: f64,
    /// See [`MinibatchStats::entropy`].
    pub entropy: f64,
    /// See [`MinibatchStats::approx_kl`].
    pub approx_kl: f64,
    /// See [`MinibatchStats::clipfrac`].
    pub clipfrac: f64,
    /// 1 - Var(returns - values) / Var(returns) over the batch; `None` when Var(returns) = 0.
    pub explained_variance: Option<f64>,
}

/// The PPO loss of the minibatch `mb` (indices into `batch`) at parameters `params`;
/// adds its gradient to `grad` (same layout as `params`) and returns the diagnostics.
///
/// Advantages are normalised over the minibatch with the population standard deviation
/// (`(A - mean) / (std + 1e-8)`, stable-baselines PPO2) when `cfg.norm_adv`. The normalised
/// advantages do not depend on the parameters, so they are constants of the gradient.
///
/// This is the reference (single-buffer) form; [`ppo_update`] computes the same sum split
/// over [`GRAD_SHARDS`] buffers.
pub fn minibatch_loss_grad(
    params: &[f64],
    batch: &Batch,
    mb: &[usize],
    cfg: &GailConfig,
    grad: &mut [f64],
) -> MinibatchStats {
    let norm = AdvNorm::new(&batch.advantages, mb, cfg);
    let s = partial_loss_grad(params, batch, mb, mb.len(), norm, cfg, grad);
    s.scaled(1.0 / mb.len() as f64)
}

/// Number of gradient buffers a minibatch is split over (contiguous parts of the
/// minibatch, summed in part order afterwards). A constant, not the thread count, so the
/// floating-point result is the same however many threads run the parts.
pub const GRAD_SHARDS: usize = 2;

/// Advantage normalisation constants of one minibatch.
#[derive(Clone, Copy, Debug)]
struct AdvNorm {
    mean: f64,
    scale: f64,
}

impl AdvNorm {
    /// The constants of minibatch `mb`, `advantages` the batch's advantage column (read
    /// there, not from [`Packed`]'s records: the column is a quarter of a megabyte and stays
    /// in cache, while the first read of each record in random order is a cache miss).
    #[inline(always)]
    fn new(advantages: &[f64], mb: &[usize], cfg: &GailConfig) -> Self {
        if !cfg.norm_adv {
            return Self {
                mean: 0.0,
                scale: 1.0,
            };
        }
        let m = mb.len() as f64;
        let mean = mb.iter().map(|&i| advantages[i]).sum::<f64>() / m;
        let var = mb
            .iter()
            .map(|&i| (advantages[i] - mean).powi(2))
            .sum::<f64>()
            / m;
        Self {
            mean,
            scale: 1.0 / (var.sqrt() + 1e-8),
        }
    }
}

impl MinibatchStats {
    fn scaled(self, k: f64) -> Self {
        Self {
            loss: self.loss * k,
            policy_loss: self.policy_loss * k,
            value_loss: self.value_loss * k,
            entropy: self.entropy * k,
            approx_kl: self.approx_kl * k,
            clipfrac: self.clipfrac * k,
        }
    }

    fn add(&mut self, o: &Self) {
        self.loss += o.loss;
        self.policy_loss += o.policy_loss;
        self.value_loss += o.value_loss;
        self.entropy += o.entropy;
        self.approx_kl += o.approx_kl;
        self.clipfrac += o.clipfrac;
    }
}

/// The samples `part` of a minibatch of `mb_len` samples: adds their share of the
/// minibatch-mean gradient to `grad`, returns their diagnostics summed (not averaged).
#[allow(clippy::too_many_arguments)]
fn partial_loss_grad(
    params: &[f64],
    batch: &Batch,
    part: &[usize],
    mb_len: usize,
    norm: AdvNorm,
    cfg: &GailConfig,
    grad: &mut [f64],
) -> MinibatchStats {
    let mut scratch = Vec::new();
    partial_loss_grad_with(
        ScalarExp,
        params,
        batch,
        part,
        mb_len,
        norm,
        cfg,
        grad,
        &mut scratch,
    )
}

/// How many samples ahead the forward pass prefetches records: enough to cover a miss to
/// memory (~100 ns) with the ~20 ns of work per sample.
const PREFETCH_AHEAD: usize = 8;

/// What the forward pass of one sample leaves for its backward pass. Until
/// [`finish_forward`] has taken the `ln`s, `logp` holds the shifted scores, `entropy` the
/// softmax's normaliser and `ratio` the old log-probability.
#[derive(Clone, Copy, Debug, Default)]
struct Forward {
    logp: [f64; N_ACTIONS],
    probs: [f64; N_ACTIONS],
    entropy: f64,
    newvalue: f64,
    /// log pi_new(a) - log pi_old(a), then (after the batched exp) the ratio.
    ratio: f64,
    action: u8,
}

/// [`partial_loss_grad`] in three passes over `part` (forward and softmax; the probability
/// ratios' `exp` batched across samples; losses and backward), with `exp` from `x`. Each value
/// is computed by the same operations in the same order as in the one-pass form, so the
/// results are the same bits; the passes only let the `exp`s run four lanes at a time.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn partial_loss_grad_with<X: ExpImpl, S: Samples>(
    x: X,
    params: &[f64],
    batch: &S,
    part: &[usize],
    mb_len: usize,
    norm: AdvNorm,
    cfg: &GailConfig,
    grad: &mut [f64],
    scratch: &mut Vec<Forward>,
) -> MinibatchStats {
    forward_pass(x, params, batch, part, scratch);
    // One loop per form of the division by the minibatch size, so that neither pays for the
    // other (a select of both costs two vector divisions per sample).
    match OverM::new(mb_len) {
        OverM::Times(k) => backward_pass(batch, part, norm, cfg, grad, scratch, |v| v * k),
        OverM::Divide(m) => backward_pass(batch, part, norm, cfg, grad, scratch, |v| v / m),
    }
}

/// Second pass over `part`: each sample's losses into the returned sums and its gradient
/// scattered into `grad`, `over_m` dividing by the minibatch size.
#[inline(always)]
fn backward_pass<S: Samples>(
    batch: &S,
    part: &[usize],
    norm: AdvNorm,
    cfg: &GailConfig,
    grad: &mut [f64],
    scratch: &[Forward],
    over_m: impl Fn(f64) -> f64 + Copy,
) -> MinibatchStats {
    let mut s = MinibatchStats::default();
    let (rows, _) = grad.as_chunks_mut::<COLS>();
    let last = rows.len() - 1;
    for (k, &i) in part.iter().enumerate() {
        let d = sample_loss_grad(&scratch[k], batch, i, norm, cfg, over_m, &mut s);
        for &f in batch.features(i) {
            let g = &mut rows[f as usize];
            for c in 0..COLS {
                g[c] += d[c];
            }
        }
        let g = &mut rows[last];
        for c in 0..COLS {
            g[c] += d[c];
        }
    }
    s
}

/// Division by the minibatch size: `x / m` equals `x * (1 / m)` bit for bit when `m` is a
/// power of two (both are the exact quotient rounded once); otherwise divide.
#[derive(Clone, Copy)]
enum OverM {
    Times(f64),
    Divide(f64),
}

impl OverM {
    #[inline(always)]
    fn new(mb_len: usize) -> Self {
        let m = mb_len as f64;
        if mb_len.is_power_of_two() {
            OverM::Times(1.0 / m)
        } else {
            OverM::Divide(m)
        }
    }
}

/// First pass: each sample's scores, softmax and value into `scratch`, then its `ln`,
/// entropy and probability ratio batched; the records are prefetched [`PREFETCH_AHEAD`] ahead.
#[inline(always)]
fn forward_pass<X: ExpImpl, S: Samples>(
    x: X,
    params: &[f64],
    batch: &S,
    part: &[usize],
    scratch: &mut Vec<Forward>,
) {
    scratch.clear();
    for &i in part.iter().take(PREFETCH_AHEAD) {
        batch.prefetch(i);
    }
    for (k, &i) in part.iter().enumerate() {
        if let Some(&ahead) = part.get(k + PREFETCH_AHEAD) {
            batch.prefetch(ahead);
        }
        let out = forward(params, batch.features(i));
        let logits: [f64; N_ACTIONS] = out[..N_ACTIONS].try_into().unwrap();
        let (shifted, probs, norm) = softmax_parts_with(x, &logits);
        scratch.push(Forward {
            logp: shifted,
            probs,
            entropy: norm,
            newvalue: out[N_ACTIONS],
            ratio: batch.logprob(i),
            action: batch.action(i),
        });
    }
    finish_forward(x, scratch);
}

/// Second pass, one sample: its clipped policy loss, value loss and entropy added to `s`,
/// and the derivative of the minibatch-mean loss with respect to its (scores, value).
#[inline(always)]
fn sample_loss_grad<S: Samples>(
    fw: &Forward,
    batch: &S,
    i: usize,
    norm: AdvNorm,
    cfg: &GailConfig,
    over_m: impl Fn(f64) -> f64,
    s: &mut MinibatchStats,
) -> [f64; COLS] {
    let clip = cfg.clip_coef;
    let (logp, probs, entropy, newvalue) = (&fw.logp, &fw.probs, fw.entropy, fw.newvalue);
    let a = batch.action(i) as usize;
    let ratio = fw.ratio;
    let logratio = logp[a] - batch.logprob(i);
    s.approx_kl += (ratio - 1.0) - logratio;
    s.clipfrac += f64::from(u8::from((ratio - 1.0).abs() > clip));

    // Policy loss
    let mb_adv = (batch.advantage(i) - norm.mean) * norm.scale;
    let pg_loss1 = -mb_adv * ratio;
    let pg_loss2 = -mb_adv * ratio.clamp(1.0 - clip, 1.0 + clip);
    let pg_loss = pg_loss1.max(pg_loss2);
    // The max picks the clipped term strictly only when the clip is active, where it is
    // constant in the parameters; otherwise both terms equal -A * ratio.
    let dpg_dlogp = if pg_loss1 >= pg_loss2 {
        -mb_adv * ratio
    } else {
        0.0
    };

    // Value loss
    let (v_loss_max, dv) = value_loss_grad(newvalue, batch.ret(i), batch.value(i), cfg);
    let v_loss = 0.5 * v_loss_max;

    s.policy_loss += pg_loss;
    s.value_loss += v_loss;
    s.entropy += entropy;
    s.loss += pg_loss - cfg.ent_coef * entropy + cfg.vf_coef * v_loss;

    // d/dz_b: log pi(a) -> 1[b = a] - pi_b; entropy -> -pi_b (log pi_b + H).
    let mut d = [0.0; COLS];
    for b in 0..N_ACTIONS {
        let dlogp = f64::from(u8::from(b == a)) - probs[b];
        let dent = -probs[b] * (logp[b] + entropy);
        d[b] = over_m(dpg_dlogp * dlogp - cfg.ent_coef * dent);
    }
    d[N_ACTIONS] = over_m(cfg.vf_coef * 0.5 * dv);
    d
}

/// The (possibly clipped) squared value error of one sample and its derivative in the new
/// value, `ret` the return and `old` the rollout's value.
#[inline(always)]
fn value_loss_grad(newvalue: f64, ret: f64, old: f64, cfg: &GailConfig) -> (f64, f64) {
    let clip = cfg.clip_coef;
    let v_loss_unclipped = (newvalue - ret).powi(2);
    if !cfg.clip_vloss {
        return (v_loss_unclipped, 2.0 * (newvalue - ret));
    }
    let delta = newvalue - old;
    let v_clipped = old + delta.clamp(-clip, clip);
    let v_loss_clipped = (v_clipped - ret).powi(2);
    // Autograd's rules, as in CleanRL: `clamp` passes the gradient on its closed range
    // and `maximum` splits it evenly on a tie. Inside the range `old + delta` can round
    // an ulp away from `newvalue`, so the clipped branch can win the max there and must
    // still carry the gradient.
    let d_unclipped = 2.0 * (newvalue - ret);
    let d_clipped = if (-clip..=clip).contains(&delta) {
        2.0 * (v_clipped - ret)
    } else {
        0.0
    };
    if v_loss_unclipped > v_loss_clipped {
        (v_loss_unclipped, d_unclipped)
    } else if v_loss_unclipped < v_loss_clipped {
        (v_loss_clipped, d_clipped)
    } else {
        (v_loss_unclipped, 0.5 * (d_unclipped + d_clipped))
    }
}

/// Completes each sample's log-softmax (its `ln`), entropy and probability ratio, the `ln`s
/// and `exp`s four samples at a time.
#[inline(always)]
fn finish_forward<X: ExpImpl>(x: X, scratch: &mut [Forward]) {
    let mut buf = [0.0; 64];
    for chunk in scratch.chunks_mut(64) {
        let n = chunk.len();
        for (b, f) in buf.iter_mut().zip(chunk.iter()) {
            *b = f.entropy;
        }
        x.ln_slice(&mut buf[..n]);
        for (b, f) in buf.iter_mut().zip(chunk.iter_mut()) {
            let ln_s = *b;
            f.logp = f.logp.map(|v| v - ln_s);
            f.entropy = -f.probs.iter().zip(&f.logp).map(|(p, l)| p * l).sum::<f64>();
            *b = f.logp[f.action as usize] - f.ratio;
        }
        x.exp_slice(&mut buf[..n]);
        for (b, f) in buf.iter().zip(chunk.iter_mut()) {
            f.ratio = *b;
        }
    }
}

/// Reusable buffers of [`ppo_update`]: the gradient shards and the per-sample forward results.
#[derive(Debug, Default)]
pub struct PpoScratch {
    shards: Vec<Vec<Row>>,
    forward: Vec<Forward>,
    packed: Packed,
}

/// One PPO update of `policy` on `batch`: `update_epochs` passes, each over a fresh random
/// permutation split into `num_minibatches` minibatches; per minibatch one gradient, clipped
/// to global norm `max_grad_norm`, and one Adam step.
pub fn ppo_update(
    policy: &mut LinearPolicy,
    optimizer: &mut Adam,
    batch: &Batch,
    cfg: &GailConfig,
    rng: &mut impl Rng,
) -> PpoStats {
    ppo_update_with(
        policy,
        optimizer,
        batch,
        cfg,
        rng,
        &mut PpoScratch::default(),
    )
}

/// [`ppo_update`] reusing `scratch` across updates.
pub fn ppo_update_with(
    policy: &mut LinearPolicy,
    optimizer: &mut Adam,
    batch: &Batch,
    cfg: &GailConfig,
    rng: &mut impl Rng,
    scratch: &mut PpoScratch,
) -> PpoStats {
    let batch_size = batch.len();
    let minibatch_size = batch_size / cfg.num_minibatches;
    let n_rows = policy.params().len() / COLS;
    if scratch.shards.len() != GRAD_SHARDS || scratch.shards[0].len() != n_rows {
        scratch.shards = (0..GRAD_SHARDS)
            .map(|_| vec![Row::default(); n_rows])
            .collect();
    }
    scratch.packed.pack(batch);
    let mut b_inds: Vec<usize> = (0..batch_size).collect();
    let mut sum = MinibatchStats::default();
    let mut n = 0.0;
    for _epoch in 0..cfg.update_epochs {
        b_inds.shuffle(rng);
        for mb_inds in b_inds.chunks_exact(minibatch_size) {
            let s = crate::with_exp!(|x| minibatch_step(
                x,
                policy,
                optimizer,
                (&batch.advantages, mb_inds),
                cfg,
                scratch
            ));
            sum.policy_loss += s.policy_loss;
            sum.value_loss += s.value_loss;
            sum.entropy += s.entropy;
            sum.approx_kl += s.approx_kl;
            sum.clipfrac += s.clipfrac;
            n += 1.0;
        }
    }
    PpoStats {
        policy_loss: sum.policy_loss / n,
        value_loss: sum.value_loss / n,
        entropy: sum.entropy / n,
        approx_kl: sum.approx_kl / n,
        clipfrac: sum.clipfrac / n,
        explained_variance: explained_variance(&batch.values, &batch.returns),
    }
}

/// One minibatch: the gradient in [`GRAD_SHARDS`] contiguous parts (each into its own
/// zeroed shard), the shards summed in order, clipped, one Adam step; leaves the shards zero.
#[inline(always)]
fn minibatch_step<X: ExpImpl>(
    x: X,
    policy: &mut LinearPolicy,
    optimizer: &mut Adam,
    (advantages, mb): (&[f64], &[usize]),
    cfg: &GailConfig,
    scratch: &mut PpoScratch,
) -> MinibatchStats {
    let batch = &scratch.packed;
    let norm = AdvNorm::new(advantages, mb, cfg);
    let part_len = mb.len().div_ceil(GRAD_SHARDS);
    let mut s = MinibatchStats::default();
    let mut used = 0;
    for (part, g) in mb.chunks(part_len).zip(scratch.shards.iter_mut()) {
        let p = partial_loss_grad_with(
            x,
            policy.params(),
            batch,
            part,
            mb.len(),
            norm,
            cfg,
            flat_mut(g),
            &mut scratch.forward,
        );
        s.add(&p);
        used += 1;
    }
    let (first, rest) = scratch.shards.split_first_mut().unwrap();
    let total = flat_mut(first);
    let coef = match rest {
        // The usual case: the second shard summed in and the norm taken in one pass.
        [second, ..] if used == 2 && GRAD_SHARDS == 2 => {
            let norm = add_into_and_norm(total, flat_mut(second));
            cfg.max_grad_norm / (norm + 1e-6)
        }
        _ => {
            for other in rest.iter_mut().take(used - 1) {
                let o = flat_mut(other);
                for (t, o) in total.iter_mut().zip(o.iter_mut()) {
                    *t += *o;
                    *o = 0.0;
                }
            }
            clip_coef(total, cfg.max_grad_norm)
        }
    };
    optimizer.step_scaled_clear(policy.params_mut(), total, coef);
    s.scaled(1.0 / mb.len() as f64)
}

/// 1 - Var(y - y_pred) / Var(y) (population variances); `None` when Var(y) = 0.
pub fn explained_variance(y_pred: &[f64], y: &[f64]) -> Option<f64> {
    let n = y.len() as f64;
    let var = |it: &mut dyn Iterator<Item = f64>| {
        let v: Vec<f64> = it.collect();
        let mean = v.iter().sum::<f64>() / n;
        v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n
    };
    let var_y = var(&mut y.iter().copied());
    if var_y == 0.0 || y.is_empty() {
        return None;
    }
    let var_diff = var(&mut y.iter().zip(y_pred).map(|(a, b)| a - b));
    Some(1.0 - var_diff / var_y)
}

#[cfg(test)]
mod tests;
