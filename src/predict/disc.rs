//! The discriminator of the game, trained on exact occupancies with the learner's own loss
//! and optimiser: the logistic loss `L = Σ w_E softplus(-h) + Σ w_L softplus(h)` (expert
//! label 1, learner label 0, each source a distribution over pairs, as the learner averages
//! each source's minibatch separately), `disc_steps` Adam steps per game step (`lr`, `eps`
//! of the scenario's `[train]`; moments kept across game steps as the learner keeps its
//! optimiser). The minibatch gradient of the learner is replaced by its expectation over the
//! data it samples from, which is the full-data gradient written here.
//!
//! Two classes: [`Class::Tabular`], one logit per pair (the ideal discriminator; on a quotient
//! MDP a pair's gradient is divided by its state's multiplicity, which is each real pair's
//! own gradient, so every real pair follows the same Adam path), and [`Class::Linear`],
//! `h(s, a) = b_a + Σ_{f active in s} W[f][a]`, the learner's logistic regression over its
//! feature map.
//!
//! # Complexity
//! Per Adam step: tabular O(|pairs|); linear O(Σ_s |features(s)| · |A|) for the logits and as
//! much for the gradient, states in fixed chunks summed in order (thread-count independent).

use rayon::prelude::*;

use super::linear::Features;
use super::mdp::GameMdp;
use crate::gail::adam::Adam;
use crate::gail::discriminator::{sigmoid, softplus};

/// The two function classes of the game (policy and discriminator alike).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Class {
    /// One parameter per pair (policy: one logit per pair, softmax per state).
    Tabular,
    /// Linear in the learner's binary features with a bias per action.
    Linear,
}

impl Class {
    /// `tabular` or `linear`.
    pub fn name(self) -> &'static str {
        match self {
            Class::Tabular => "tabular",
            Class::Linear => "linear",
        }
    }
}

/// Pairs whose Adam steps the tabular discriminator interleaves.
const GROUP: usize = 32;

/// States per chunk of the linear sums ([`super::linear`]).
pub(crate) const CHUNK: usize = super::linear::CHUNK;

/// The tabular discriminator's Adam moments (module docs of [`Disc::train`]).
#[derive(Clone, Debug)]
struct TabularAdam {
    m: Vec<f64>,
    v: Vec<f64>,
    t: u64,
}

/// A discriminator of the game (module docs).
#[derive(Clone, Debug)]
pub struct Disc {
    class: Class,
    /// Tabular: one logit per pair; linear: `(n_inputs + 1) x A` weights, bias row last.
    pub params: Vec<f64>,
    /// The linear class's optimiser; the tabular class keeps its moments in `tab`.
    adam: Adam,
    tab: TabularAdam,
    /// Never trained (the constant rows): `h = 0`, `D = 1/2`.
    pub frozen: bool,
    /// The linear class's flattened features (`None` for the tabular class).
    feats: Option<Features>,
}

impl Disc {
    /// A zero discriminator (`D = 1/2` everywhere, as the learner's zero initialisation).
    pub fn new(mdp: &GameMdp, class: Class, lr: f64, eps: f64, frozen: bool) -> Disc {
        let n = match class {
            Class::Tabular => mdp.n_pairs(),
            Class::Linear => (mdp.n_inputs + 1) * mdp.n_actions,
        };
        let adam = Adam::new(if class == Class::Linear { n } else { 0 }, lr, eps);
        let tab = TabularAdam {
            m: vec![0.0; if class == Class::Tabular { n } else { 0 }],
            v: vec![0.0; if class == Class::Tabular { n } else { 0 }],
            t: 0,
        };
        Disc {
            class,
            params: vec![0.0; n],
            adam,
            tab,
            frozen,
            feats: (class == Class::Linear).then(|| Features::new(mdp)),
        }
    }

    /// The logit of every pair.
    pub fn logits(&self, mdp: &GameMdp) -> Vec<f64> {
        let mut out = Vec::new();
        self.logits_into(mdp, &mut out);
        out
    }

    /// [`Disc::logits`] into `out` (a buffer kept across game steps).
    pub fn logits_into(&self, mdp: &GameMdp, out: &mut Vec<f64>) {
        debug_assert!(self
            .feats
            .as_ref()
            .is_none_or(|f| f.n_states() == mdp.n_states()));
        out.clear();
        match self.class {
            Class::Tabular => out.extend_from_slice(&self.params),
            // A frozen discriminator's weights stay at +0, and every score sums only them
            // from +0: each logit is +0.
            Class::Linear if self.frozen => out.resize(mdp.n_pairs(), 0.0),
            Class::Linear => self.linear().scores_into(&self.params, out),
        }
    }

    fn linear(&self) -> &Features {
        self.feats
            .as_ref()
            .expect("a linear discriminator has its features")
    }

    /// `steps` Adam steps of the logistic loss on the expert distribution `w_e` and the
    /// learner's `w_l` (per pair, each summing to 1). Returns false when frozen (no step).
    pub fn train(&mut self, mdp: &GameMdp, w_e: &[f64], w_l: &[f64], steps: usize) -> bool {
        if self.frozen || self.adam.lr == 0.0 {
            return false;
        }
        if self.class == Class::Tabular {
            self.train_tabular(mdp, w_e, w_l, steps);
            return true;
        }
        // The scores, the per-pair derivatives and their gradient in one sweep
        // (`Features::disc_grad`, the doubles of the three apart).
        let mut feats = self
            .feats
            .take()
            .expect("a linear discriminator has its features");
        for _ in 0..steps {
            let grad = feats.disc_grad(&self.params, w_e, w_l);
            self.adam.step(&mut self.params, &grad);
        }
        self.feats = Some(feats);
        true
    }

    /// The tabular class's `steps` Adam steps, pair by pair: a pair's gradient depends on
    /// its own logit only, so each pair runs all its steps in registers, pairs in parallel.
    /// Each element computes what [`Adam::step`] computes on it, in the same order (the
    /// test `the_fused_tabular_discriminator_is_adam_step_by_step` checks the bits).
    fn train_tabular(&mut self, mdp: &GameMdp, w_e: &[f64], w_l: &[f64], steps: usize) {
        let a = mdp.n_actions;
        let (b1, b2, lr, eps) = (
            self.adam.beta1,
            self.adam.beta2,
            self.adam.lr,
            self.adam.eps,
        );
        // Per step: (step size, sqrt of the second bias correction), as `Adam::step`.
        let consts: Vec<(f64, f64)> = (1..=steps as u64)
            .map(|i| {
                let t = (self.tab.t + i) as i32;
                (lr / (1.0 - b1.powi(t)), (1.0 - b2.powi(t)).sqrt())
            })
            .collect();
        self.tab.t += steps as u64;
        let tab = &mut self.tab;
        self.params
            .par_chunks_mut(CHUNK)
            .zip(tab.m.par_chunks_mut(CHUNK))
            .zip(tab.v.par_chunks_mut(CHUNK))
            .enumerate()
            .for_each(|(c, ((ps, ms), vs))| {
                // Groups of pairs, steps outside: each step's chain (exp, square root,
                // division) is long, so the processor overlaps the group's pairs.
                for g0 in (0..ps.len()).step_by(GROUP) {
                    let g1 = (g0 + GROUP).min(ps.len());
                    let mut coef = [(0.0, 0.0, 1.0, false); GROUP];
                    for j in g0..g1 {
                        let k = c * CHUNK + j;
                        let (e, l) = (w_e[k], w_l[k]);
                        let idle = e == 0.0 && l == 0.0;
                        coef[j - g0] = (e, l, mdp.multiplicity[k / a], idle);
                    }
                    let n = g1 - g0;
                    let (ps, ms, vs) = (&mut ps[g0..g1], &mut ms[g0..g1], &mut vs[g0..g1]);
                    let mut grad = [0.0; GROUP];
                    for &(step_size, bc2_sqrt) in &consts {
                        for j in 0..n {
                            let (e, l, mult, idle) = coef[j];
                            // d/dh [e softplus(-h) + l softplus(h)] = e (sigmoid(h) - 1) + l sigmoid(h).
                            grad[j] = (if idle {
                                0.0
                            } else {
                                (e + l) * sigmoid(ps[j]) - e
                            }) / mult;
                        }
                        // A pair with a zero gradient on moments of +0 keeps all three bits
                        // through this, so no pair needs a branch.
                        for j in 0..n {
                            let g = grad[j];
                            ms[j] = b1 * ms[j] + (1.0 - b1) * g;
                            vs[j] = b2 * vs[j] + (1.0 - b2) * g * g;
                            let denom = vs[j].sqrt() / bc2_sqrt + eps;
                            ps[j] -= step_size * ms[j] / denom;
                        }
                    }
                }
            });
    }

    /// The logistic loss `Σ w_E softplus(-h) + Σ w_L softplus(h)` at the current logits.
    pub fn loss(&self, mdp: &GameMdp, w_e: &[f64], w_l: &[f64]) -> f64 {
        let h = self.logits(mdp);
        h.iter()
            .zip(w_e.iter().zip(w_l))
            .map(|(&h, (&e, &l))| e * softplus(-h) + l * softplus(h))
            .sum()
    }
}
