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
    let mut g = Game::new(mdp, row, class, s);
    let mut end = None;
    for k in 1..=s.budget {
        if let Some(status) = g.step(k) {
            end = Some((status, k));
            break;
        }
    }
    g.finish(end)
}

/// A game in play: both players and the per-pair vectors kept across steps (fresh vectors
/// of |pairs| doubles are fresh pages every step).
struct Game<'a> {
    mdp: &'a GameMdp,
    row: RewardFn,
    s: &'a Settings,
    actor: Actor,
    disc: Disc,
    /// The expert's pair distribution.
    w_e: Vec<f64>,
    /// The learner's pair distribution of the last pass.
    w_l: Vec<f64>,
    probs: Vec<f64>,
    logits: Vec<f64>,
    rewards: Vec<f64>,
    /// The pass's buffers.
    p: Pass,
    /// The next policy and logits, swapped in.
    new_probs: Vec<f64>,
    new_logits: Vec<f64>,
    curve: Vec<f64>,
    /// Game steps played.
    steps: u64,
}

impl<'a> Game<'a> {
    fn new(mdp: &'a GameMdp, row: RewardFn, class: Class, s: &'a Settings) -> Game<'a> {
        let expert = pass(mdp, &mdp.expert_policy(), None, s.gamma);
        let actor = Actor::new(mdp, class);
        let disc = Disc::new(
            mdp,
            class,
            s.disc_learning_rate,
            s.disc_adam_eps,
            row.frozen_discriminator(),
        );
        let probs = actor.probs(mdp);
        let logits = disc.logits(mdp);
        Game {
            mdp,
            row,
            s,
            actor,
            disc,
            w_e: normalise(expert.visits),
            w_l: Vec::new(),
            probs,
            rewards: Vec::with_capacity(logits.len()),
            logits,
            p: Pass {
                visits: Vec::new(),
                qbar: Vec::new(),
                success: 0.0,
                length: 0.0,
            },
            new_probs: Vec::new(),
            new_logits: Vec::new(),
            curve: Vec::with_capacity(s.budget as usize + 1),
            steps: 0,
        }
    }

    /// Game step `k` (the learner's order, module docs); `Some` when the game ends there.
    fn step(&mut self, k: u64) -> Option<Status> {
        let (mdp, s, row) = (self.mdp, self.s, self.row);
        self.rewards.clear();
        self.rewards
            .extend(self.logits.iter().map(|&h| row.from_logit(h)));
        pass_into(mdp, &self.probs, Some(&self.rewards), s.gamma, &mut self.p);
        self.curve.push(self.p.success);
        let p = &mut self.p;
        if !(all_finite(&p.qbar) && all_finite(&p.visits) && p.length > 0.0) {
            return Some(Status::Diverged);
        }
        std::mem::swap(&mut self.w_l, &mut p.visits);
        normalise_in_place(&mut self.w_l);
        let std = self
            .actor
            .step(mdp, &self.probs, &self.w_l, &p.qbar, s.eta, s.clip);
        self.disc.train(mdp, &self.w_e, &self.w_l, s.disc_steps);
        self.steps = k;
        self.actor.probs_into(mdp, &mut self.new_probs);
        self.disc.logits_into(mdp, &mut self.new_logits);
        if !(std.is_finite() && all_finite(&self.new_probs) && all_finite(&self.new_logits)) {
            return Some(Status::Diverged);
        }
        let moved = policy_moved(mdp, &self.w_l, &self.new_probs, &self.probs);
        let dh = self
            .new_logits
            .iter()
            .zip(&self.logits)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f64::max);
        std::mem::swap(&mut self.probs, &mut self.new_probs);
        std::mem::swap(&mut self.logits, &mut self.new_logits);
        (moved <= FIXED_POINT_TOL && dh <= FIXED_POINT_TOL).then_some(Status::FixedPoint)
    }

    /// The outcome, after the game ended at `end` (a status and its step) or ran its budget.
    fn finish(mut self, end: Option<(Status, u64)>) -> GameOutcome {
        let (mdp, s) = (self.mdp, self.s);
        let diverged = matches!(end, Some((Status::Diverged, _)));
        let success = if diverged {
            self.curve
                .iter()
                .rev()
                .copied()
                .find(|x| x.is_finite())
                .unwrap_or(f64::NAN)
        } else {
            let f = pass(mdp, &self.probs, None, s.gamma);
            self.w_l = normalise(f.visits);
            self.curve.push(f.success);
            f.success
        };
        let curve = self.curve;
        let status = end.map_or_else(|| budget_status(&curve, s.budget), |(st, _)| st);
        let settled_at = curve
            .iter()
            .rposition(|x| (x - success).abs() > SETTLED_WITHIN)
            .map_or(0, |i| i as u64 + 1);
        let mut w_l = self.w_l;
        if w_l.is_empty() {
            w_l = vec![0.0; self.w_e.len()];
        }
        let (de, d_off) = mean_d(&self.logits, &self.w_e, &w_l);
        GameOutcome {
            success,
            curve,
            steps: self.steps,
            converged: matches!(status, Status::FixedPoint | Status::Settled),
            status,
            stopped_at: end.map(|(_, k)| k),
            settled_at,
            d_expert: de,
            disc_loss: self.disc.loss(mdp, &self.w_e, &w_l),
            d_off,
            logits: self.logits,
            policy: self.probs,
        }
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
