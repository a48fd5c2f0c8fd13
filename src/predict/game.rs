//! GAIL's two-player game played with exact expectations on a [`GameMdp`], in the learner's
//! order within an update (`gail::train`): the rollout of `π_k` is scored with `D_k` (the
//! discriminator as it was during the rollout), the policy improves on those rewards
//! ([`Actor::step`]), then the discriminator trains on that rollout's pair distribution
//! against the expert's ([`Disc::train`]). One game step is one PPO update.
//!
//! **Stopping and convergence.** The game runs for the budget (the learner's number of
//! updates) unless it reaches a fixed point first: a step that moves no visited state's
//! policy by more than [`FIXED_POINT_TOL`] in total variation and no logit by more than as
//! much. `converged` is true at a fixed point, or when the predicted success moved by less
//! than [`SETTLE_TOL`] over the last `max(5, budget / 10)` steps (a game can approach its
//! fixed point for ever without reaching it: a mirror step never makes a softmax
//! deterministic). A cycle is reported as not converged. `settled_at` is the first step
//! from which the success stays within [`SETTLED_WITHIN`] of its final value.
//!
//! **Divergence.** Any non-finite action value, visit, advantage scale or parameter ends the
//! game at that step, reported as `diverged` with the step (the success is the last finite
//! one, flagged).
//!
//! # Complexity
//! Per step: two passes of [`super::occupancy::pass`] (O(T · |pairs|); the second only
//! at the end), one policy step, `disc_steps` discriminator steps.

use serde::Serialize;

use super::actor::Actor;
use super::disc::{Class, Disc};
use super::mdp::GameMdp;
use super::occupancy::{pass, pass_into, Pass};
use crate::gail::discriminator::sigmoid;
use crate::rewards::RewardFn;

/// Largest per-step change of a fixed point (module docs).
pub const FIXED_POINT_TOL: f64 = 1e-10;
/// Largest success change over the last steps of a converged game (module docs).
pub const SETTLE_TOL: f64 = 1e-3;
/// Band around the final success that defines `settled_at`.
pub const SETTLED_WITHIN: f64 = 0.01;

/// The step sizes and optimiser settings of a game.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Settings {
    /// Discount of the action values (the learner's gamma).
    pub gamma: f64,
    /// Policy step size η of the proximal step ([`Actor::step`]).
    pub eta: f64,
    /// Clip range of the policy's probability ratios per step (the learner's `clip_coef`).
    pub clip: f64,
    /// Discriminator Adam step size (`disc_learning_rate`).
    pub disc_learning_rate: f64,
    /// Discriminator Adam epsilon (`disc_adam_eps`).
    pub disc_adam_eps: f64,
    /// Discriminator Adam steps per game step (`disc_steps`).
    pub disc_steps: usize,
    /// Game steps (the learner's PPO updates).
    pub budget: u64,
}

/// How a game ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Status {
    /// A fixed point (module docs) before the budget.
    FixedPoint,
    /// The budget ran out with the success settled (module docs).
    Settled,
    /// The budget ran out with the success still moving (or cycling).
    Moving,
    /// A non-finite number appeared.
    Diverged,
}

/// The outcome of one game.
#[derive(Clone, Debug, PartialEq)]
pub struct GameOutcome {
    /// Success within the step limit of the final policy (exact chain from the initial
    /// distribution), or the last finite one when diverged.
    pub success: f64,
    /// Success of the policy before each game step, then the final one (`steps + 1` values).
    pub curve: Vec<f64>,
    /// Game steps played.
    pub steps: u64,
    /// See the module docs.
    pub converged: bool,
    /// How it ended.
    pub status: Status,
    /// The step at which a fixed point or the divergence was found.
    pub stopped_at: Option<u64>,
    /// First step from which the success stays within [`SETTLED_WITHIN`] of its final value.
    pub settled_at: u64,
    /// Final mean D over the expert's pair distribution.
    pub d_expert: f64,
    /// Final logistic loss of the discriminator on the expert's and the final policy's pairs.
    pub disc_loss: f64,
    /// Final mean D over the learner's pair distribution off the expert's support (`None`:
    /// the learner has no mass there).
    pub d_off: Option<f64>,
    /// Final logits per pair (all 0 for a frozen discriminator).
    pub logits: Vec<f64>,
    /// Final policy per pair.
    pub policy: Vec<f64>,
}

/// `v / Σ v`, in place.
fn normalise(mut v: Vec<f64>) -> Vec<f64> {
    normalise_in_place(&mut v);
    v
}

fn normalise_in_place(v: &mut [f64]) {
    let t: f64 = v.iter().sum();
    for x in v.iter_mut() {
        *x /= t;
    }
}

fn all_finite(v: &[f64]) -> bool {
    v.iter().all(|x| x.is_finite())
}

/// Plays the game of `row` on `mdp` (already with its absorbing state for the DAC rows)
/// with policy and discriminator of `class` (module docs).
pub fn play(mdp: &GameMdp, row: RewardFn, class: Class, s: &Settings) -> GameOutcome {
    let expert = pass(mdp, &mdp.expert_policy(), None, s.gamma);
    let w_e = normalise(expert.visits);
    let mut actor = Actor::new(mdp, class);
    let mut disc = Disc::new(
        mdp,
        class,
        s.disc_learning_rate,
        s.disc_adam_eps,
        row.frozen_discriminator(),
    );
    let mut probs = actor.probs(mdp);
    let mut logits = disc.logits(mdp);
    let mut curve = Vec::with_capacity(s.budget as usize + 1);
    let mut status = None;
    let mut stopped_at = None;
    let mut steps = 0;
    let mut w_l = Vec::new();
    let mut rewards = Vec::with_capacity(logits.len());
    // Per-pair buffers kept across steps (fresh vectors of |pairs| doubles are fresh pages
    // every step): the pass's, and the next policy and logits (swapped in).
    let mut p = Pass {
        visits: Vec::new(),
        qbar: Vec::new(),
        success: 0.0,
        length: 0.0,
    };
    let (mut new_probs, mut new_logits) = (Vec::new(), Vec::new());
    for k in 1..=s.budget {
        rewards.clear();
        rewards.extend(logits.iter().map(|&h| row.from_logit(h)));
        pass_into(mdp, &probs, Some(&rewards), s.gamma, &mut p);
        curve.push(p.success);
        if !(all_finite(&p.qbar) && all_finite(&p.visits) && p.length > 0.0) {
            status = Some(Status::Diverged);
            stopped_at = Some(k);
            break;
        }
        std::mem::swap(&mut w_l, &mut p.visits);
        normalise_in_place(&mut w_l);
        let std = actor.step(mdp, &probs, &w_l, &p.qbar, s.eta, s.clip);
        disc.train(mdp, &w_e, &w_l, s.disc_steps);
        steps = k;
        actor.probs_into(mdp, &mut new_probs);
        disc.logits_into(mdp, &mut new_logits);
        if !(std.is_finite() && all_finite(&new_probs) && all_finite(&new_logits)) {
            status = Some(Status::Diverged);
            stopped_at = Some(k);
            break;
        }
        let moved = policy_moved(mdp, &w_l, &new_probs, &probs);
        let dh = new_logits
            .iter()
            .zip(&logits)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f64::max);
        std::mem::swap(&mut probs, &mut new_probs);
        std::mem::swap(&mut logits, &mut new_logits);
        if moved <= FIXED_POINT_TOL && dh <= FIXED_POINT_TOL {
            status = Some(Status::FixedPoint);
            stopped_at = Some(k);
            break;
        }
    }
    let diverged = status == Some(Status::Diverged);
    let success = if diverged {
        curve
            .iter()
            .rev()
            .copied()
            .find(|x| x.is_finite())
            .unwrap_or(f64::NAN)
    } else {
        let f = pass(mdp, &probs, None, s.gamma);
        w_l = normalise(f.visits);
        curve.push(f.success);
        f.success
    };
    let status = status.unwrap_or_else(|| budget_status(&curve, s.budget));
    let settled_at = curve
        .iter()
        .rposition(|x| (x - success).abs() > SETTLED_WITHIN)
        .map_or(0, |i| i as u64 + 1);
    if w_l.is_empty() {
        w_l = vec![0.0; w_e.len()];
    }
    let (de, d_off) = mean_d(&logits, &w_e, &w_l);
    GameOutcome {
        success,
        curve,
        steps,
        converged: matches!(status, Status::FixedPoint | Status::Settled),
        status,
        stopped_at,
        settled_at,
        d_expert: de,
        disc_loss: disc.loss(mdp, &w_e, &w_l),
        d_off,
        logits,
        policy: probs,
    }
}

/// The largest total-variation move of a visited state's policy in one step.
fn policy_moved(mdp: &GameMdp, w_l: &[f64], new_probs: &[f64], probs: &[f64]) -> f64 {
    let a = mdp.n_actions;
    let mut moved: f64 = 0.0;
    for st in 0..mdp.n_states() {
        let r = st * a..(st + 1) * a;
        if w_l[r.clone()].iter().all(|&w| w == 0.0) {
            continue;
        }
        let tv: f64 = r.map(|x| (new_probs[x] - probs[x]).abs()).sum::<f64>() / 2.0;
        moved = moved.max(tv);
    }
    moved
}

/// How a game that played its whole budget ended: settled when the success moved by less
/// than [`SETTLE_TOL`] over the last `max(5, budget / 10)` steps (module docs).
fn budget_status(curve: &[f64], budget: u64) -> Status {
    let window = 5.max(budget / 10) as usize;
    let tail = &curve[curve.len().saturating_sub(window + 1)..];
    let (lo, hi) = tail
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), &x| {
            (l.min(x), h.max(x))
        });
    if hi - lo < SETTLE_TOL {
        Status::Settled
    } else {
        Status::Moving
    }
}

/// Mean D over the expert's pairs, and over the learner's pairs off the expert's support
/// (`None`: no learner mass there).
fn mean_d(logits: &[f64], w_e: &[f64], w_l: &[f64]) -> (f64, Option<f64>) {
    let (mut de, mut off, mut off_w) = (0.0, 0.0, 0.0);
    for (k, &h) in logits.iter().enumerate() {
        let d = sigmoid(h);
        de += w_e[k] * d;
        if w_e[k] == 0.0 {
            off += w_l[k] * d;
            off_w += w_l[k];
        }
    }
    (de, (off_w > 0.0).then(|| off / off_w))
}
