//! The policy of the game and its improvement step.
//!
//! Classes as the discriminator's ([`Class`]): tabular, one logit per pair, and linear,
//! `z_a(s) = b_a + Σ_{f active in s} W[f][a]` (the learner's policy head); `π = softmax(z)`.
//! Both start at zero (uniform), as the learner.
//!
//! **The step** (one game step = one PPO update). The learner's PPO maximises the clipped
//! surrogate `E[min(r Â, clip(r, 1 - ε, 1 + ε) Â)]` of its advantages, normalised per
//! minibatch, over the pairs of one rollout (`r` the probability ratio new/old, `ε =
//! clip_coef`). The game takes the exact version of that signal: advantages `A(s, a) = Q̄(s,
//! a) - Σ_b π(b|s) Q̄(s, b)` from the exact time-averaged action values
//! ([`super::occupancy`]), normalised to `Â` of unit standard deviation over the learner's
//! pair distribution `d_L` (PPO's `(A - mean) / (std + 1e-8)`), and in every visited state
//! the ratios of a **clipped proximal step**: `r` maximises `Σ_a π(a) r_a Â_a - Σ_a π(a) (r_a -
//! 1)² / (2η)` subject to `r_a ∈ [1 - ε, 1 + ε]` and `Σ_a π(a) r_a = 1` ([`clipped_ratios`]):
//! PPO's surrogate inside its trust region, with a χ² proximal term of step size `η` (`η = ε`:
//! a one-standard-deviation advantage just reaches the clip; larger ones are clipped, as PPO's
//! gradient vanishes there). Then:
//! - tabular: `π' = π r` exactly (logits `z += ln r`);
//! - linear: the step is projected on the class: the direction is the gradient at the current
//!   weights of `Σ_s d_L(s) Σ_a π(a|s) r_a log π_w(a|s)` (the first step of fitting `π r`
//!   in KL), `g = Σ_s d_L(s) Σ_a π(a|s) (r_a - 1) ∇z_a(s)`, scaled so that the step's
//!   second-order KL `½ Σ_s d_L(s) Var_π(Δz(s, ·))` equals the tabular step's exact KL
//!   `Σ_s d_L(s) KL(π r || π)`: the same trust region, in the learner's class.
//!
//! # Complexity
//! Tabular O(|pairs|); linear O(Σ_s |features(s)| · |A|) (one gradient, one pass of scores).

use super::disc::Class;
use super::linear::Features;
use super::mdp::GameMdp;

/// A policy of the game (module docs).
#[derive(Clone, Debug)]
pub struct Actor {
    class: Class,
    /// Tabular: one logit per pair; linear: `(n_inputs + 1) x A` weights, bias row last.
    pub params: Vec<f64>,
    /// The linear class's flattened features (`None` for the tabular class).
    feats: Option<Features>,
    /// Per-pair buffers of [`Actor::step`], kept across game steps (fresh vectors of
    /// |pairs| doubles are fresh pages every step).
    scratch: Scratch,
}

#[derive(Clone, Debug, Default)]
struct Scratch {
    adv: Vec<f64>,
    ratio: Vec<f64>,
    dz: Vec<f64>,
    delta: Vec<f64>,
}

/// Softmax of each state's scores, per pair.
pub fn softmax_rows(z: &[f64], n_actions: usize) -> Vec<f64> {
    let mut z = z.to_vec();
    softmax_rows_in_place(&mut z, n_actions);
    z
}

/// [`softmax_rows`] on its own buffer (the same doubles: each score is read before its
/// slot is written).
fn softmax_rows_in_place(z: &mut [f64], n_actions: usize) {
    for ps in z.chunks_mut(n_actions) {
        let m = ps.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let mut sum = 0.0;
        for y in ps.iter_mut() {
            *y = (*y - m).exp();
            sum += *y;
        }
        for y in ps.iter_mut() {
            *y /= sum;
        }
    }
}

impl Actor {
    /// The uniform policy of `class` on `mdp`.
    pub fn new(mdp: &GameMdp, class: Class) -> Actor {
        let n = match class {
            Class::Tabular => mdp.n_pairs(),
            Class::Linear => (mdp.n_inputs + 1) * mdp.n_actions,
        };
        Actor {
            class,
            params: vec![0.0; n],
            feats: (class == Class::Linear).then(|| Features::new(mdp)),
            scratch: Scratch::default(),
        }
    }

    /// Scores `z(s, a)` per pair.
    pub fn scores(&self, mdp: &GameMdp) -> Vec<f64> {
        let mut out = Vec::new();
        self.scores_into(mdp, &mut out);
        out
    }

    /// [`Actor::scores`] into `out` (a buffer kept across game steps).
    fn scores_into(&self, mdp: &GameMdp, out: &mut Vec<f64>) {
        debug_assert!(self
            .feats
            .as_ref()
            .is_none_or(|f| f.n_states() == mdp.n_states()));
        match self.class {
            Class::Tabular => {
                out.clear();
                out.extend_from_slice(&self.params);
            }
            Class::Linear => self.linear().scores_into(&self.params, out),
        }
    }

    fn linear(&self) -> &Features {
        self.feats
            .as_ref()
            .expect("a linear policy has its features")
    }

    fn linear_mut(&mut self) -> &mut Features {
        self.feats
            .as_mut()
            .expect("a linear policy has its features")
    }

    /// `π(a|s)` per pair.
    pub fn probs(&self, mdp: &GameMdp) -> Vec<f64> {
        let mut out = Vec::new();
        self.probs_into(mdp, &mut out);
        out
    }

    /// [`Actor::probs`] into `out` (a buffer kept across game steps).
    pub fn probs_into(&self, mdp: &GameMdp, out: &mut Vec<f64>) {
        self.scores_into(mdp, out);
        softmax_rows_in_place(out, mdp.n_actions);
    }

    /// One improvement step (module docs) for the current `probs`, the learner's pair
    /// distribution `d_l` (summing to 1), the time-averaged action values `qbar`, step size
    /// `eta` and clip range `clip`. Returns the step's mean KL under `d_l` (tabular: exact;
    /// linear: the second-order target it was scaled to), 0 when there is nothing to improve.
    pub fn step(
        &mut self,
        mdp: &GameMdp,
        probs: &[f64],
        d_l: &[f64],
        qbar: &[f64],
        eta: f64,
        clip: f64,
    ) -> f64 {
        let mut sc = std::mem::take(&mut self.scratch);
        let kl = self.step_with(mdp, probs, d_l, qbar, eta, clip, &mut sc);
        self.scratch = sc;
        kl
    }

    #[allow(clippy::too_many_arguments)]
    fn step_with(
        &mut self,
        mdp: &GameMdp,
        probs: &[f64],
        d_l: &[f64],
        qbar: &[f64],
        eta: f64,
        clip: f64,
        sc: &mut Scratch,
    ) -> f64 {
        advantages(mdp, probs, qbar, &mut sc.adv);
        let Some(kl) = proximal_ratios(mdp, probs, d_l, &sc.adv, eta, clip, &mut sc.ratio) else {
            return 0.0;
        };
        if kl.is_nan() {
            return f64::NAN;
        }
        match self.class {
            Class::Tabular => {
                self.apply_tabular(mdp, &sc.ratio);
                kl
            }
            Class::Linear => {
                let Scratch {
                    ratio, dz, delta, ..
                } = sc;
                self.apply_linear(mdp, probs, d_l, ratio, kl, (dz, delta))
            }
        }
    }

    /// Tabular: `z += ln r`, each state shifted so its largest logit is 0 (softmax unchanged,
    /// no overflow).
    fn apply_tabular(&mut self, mdp: &GameMdp, ratio: &[f64]) {
        let a = mdp.n_actions;
        for s in 0..mdp.n_states() {
            let r = s * a..(s + 1) * a;
            let z = &mut self.params[r.clone()];
            for (zk, k) in z.iter_mut().zip(r) {
                *zk += ratio[k].ln();
            }
            let m = z.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            for zk in z.iter_mut() {
                *zk -= m;
            }
        }
    }

    /// Linear: the projected step of the module docs, scaled to the tabular step's KL `kl`.
    /// Returns `kl`, 0 when the direction is flat, NaN when it is not finite.
    fn apply_linear(
        &mut self,
        mdp: &GameMdp,
        probs: &[f64],
        d_l: &[f64],
        ratio: &[f64],
        kl: f64,
        (dz, delta): (&mut Vec<f64>, &mut Vec<f64>),
    ) -> f64 {
        let a = mdp.n_actions;
        dz.clear();
        dz.resize(ratio.len(), 0.0);
        for s in 0..mdp.n_states() {
            let r = s * a..(s + 1) * a;
            let ds: f64 = d_l[r.clone()].iter().sum();
            for k in r {
                dz[k] = ds * probs[k] * (ratio[k] - 1.0);
            }
        }
        let g = self.linear_mut().grad(dz);
        self.linear().scores_into(&g, delta);
        let mut q = 0.0;
        for s in 0..mdp.n_states() {
            let r = s * a..(s + 1) * a;
            let ds: f64 = d_l[r.clone()].iter().sum();
            if ds == 0.0 {
                continue;
            }
            let m1: f64 = probs[r.clone()]
                .iter()
                .zip(&delta[r.clone()])
                .map(|(p, x)| p * x)
                .sum();
            let m2: f64 = probs[r.clone()]
                .iter()
                .zip(&delta[r])
                .map(|(p, x)| p * x * x)
                .sum();
            q += ds * (m2 - m1 * m1).max(0.0);
        }
        if q.is_nan() {
            return f64::NAN;
        }
        if q <= 0.0 {
            return 0.0;
        }
        let alpha = (2.0 * kl / q).sqrt();
        for (w, x) in self.params.iter_mut().zip(&g) {
            *w += alpha * x;
        }
        kl
    }
}

/// The advantages `A(s, a) = Q̄(s, a) - Σ_b π(b|s) Q̄(s, b)` per pair.
fn advantages(mdp: &GameMdp, probs: &[f64], qbar: &[f64], adv: &mut Vec<f64>) {
    let a = mdp.n_actions;
    adv.clear();
    adv.resize(qbar.len(), 0.0);
    for s in 0..mdp.n_states() {
        let r = s * a..(s + 1) * a;
        let v: f64 = probs[r.clone()]
            .iter()
            .zip(&qbar[r.clone()])
            .map(|(p, q)| p * q)
            .sum();
        for k in r {
            adv[k] = qbar[k] - v;
        }
    }
}

/// The advantages normalised as PPO's (`(A - mean) / (std + 1e-8)` under `d_l`) and every
/// visited state's [`clipped_ratios`] (1 elsewhere) into `ratio`, and the step's exact
/// mean KL.
/// `None`: nothing to improve (a zero spread, or a KL that is not positive); a NaN spread
/// or KL comes back as `Some` with a NaN KL.
fn proximal_ratios(
    mdp: &GameMdp,
    probs: &[f64],
    d_l: &[f64],
    adv: &[f64],
    eta: f64,
    clip: f64,
    ratio: &mut Vec<f64>,
) -> Option<f64> {
    let a = mdp.n_actions;
    let mean: f64 = d_l.iter().zip(adv).map(|(w, x)| w * x).sum();
    let var: f64 = d_l
        .iter()
        .zip(adv)
        .map(|(w, x)| w * (x - mean) * (x - mean))
        .sum();
    let std = var.sqrt();
    if std.is_nan() {
        return Some(f64::NAN);
    }
    if std == 0.0 {
        return None;
    }
    let inv = 1.0 / (std + 1e-8);
    ratio.clear();
    ratio.resize(adv.len(), 1.0);
    let mut kl = 0.0;
    for s in 0..mdp.n_states() {
        let r = s * a..(s + 1) * a;
        let ds: f64 = d_l[r.clone()].iter().sum();
        if ds == 0.0 {
            continue;
        }
        let norm: Vec<f64> = adv[r.clone()].iter().map(|x| (x - mean) * inv).collect();
        let rs = clipped_ratios(&probs[r.clone()], &norm, eta, clip);
        for (k, &x) in r.clone().zip(&rs) {
            ratio[k] = x;
            if probs[k] > 0.0 && x > 0.0 {
                kl += ds * probs[k] * x * x.ln();
            }
        }
    }
    if kl.is_nan() {
        return Some(f64::NAN);
    }
    // Not NaN here, so not positive is at most 0.
    if kl <= 0.0 {
        return None;
    }
    Some(kl)
}

/// The ratios `r_a = π'(a) / π(a)` of one state's clipped proximal step: the maximiser of
/// `Σ_a π(a) r_a Â_a - Σ_a π(a) (r_a - 1)² / (2 η)` over `r_a ∈ [1 - clip, 1 + clip]` with
/// `Σ_a π(a) r_a = 1`, i.e. `r_a = clamp(1 + η (Â_a - λ))` for the multiplier `λ` at which the
/// constraint holds. `Σ_a π(a) r_a(λ)` is piecewise linear and non-increasing in `λ` with
/// breakpoints `Â_a ± clip / η`, so `λ` is found exactly on the segment that crosses 1.
pub fn clipped_ratios(pi: &[f64], adv: &[f64], eta: f64, clip: f64) -> Vec<f64> {
    let r_of = |lam: f64| -> Vec<f64> {
        adv.iter()
            .map(|&x| (1.0 + eta * (x - lam)).clamp(1.0 - clip, 1.0 + clip))
            .collect()
    };
    let total = |lam: f64| -> f64 { pi.iter().zip(r_of(lam)).map(|(p, r)| p * r).sum() };
    let mut b: Vec<f64> = adv
        .iter()
        .flat_map(|&x| [x - clip / eta, x + clip / eta])
        .collect();
    b.sort_by(f64::total_cmp);
    let mut lam = b[b.len() - 1];
    let mut prev = (b[0], total(b[0]));
    for &x in &b[1..] {
        let t = total(x);
        if t <= 1.0 {
            let (x0, t0) = prev;
            lam = if t0 > t {
                x0 + (t0 - 1.0) / (t0 - t) * (x - x0)
            } else {
                x
            };
            break;
        }
        prev = (x, t);
    }
    let mut r = r_of(lam);
    // Normalise away the rounding of the interpolation.
    let t: f64 = pi.iter().zip(&r).map(|(p, x)| p * x).sum();
    for x in r.iter_mut() {
        *x /= t;
    }
    r
}
