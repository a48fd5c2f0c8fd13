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

/// States per chunk of the linear sums.
pub(crate) const CHUNK: usize = 2048;

/// Linear scores `b_a + Σ_f W[f][a]` of every pair, from `(n_inputs + 1) x A` row-major
/// parameters (bias row last).
pub(crate) fn linear_scores(mdp: &GameMdp, w: &[f64]) -> Vec<f64> {
    let a = mdp.n_actions;
    let bias = mdp.n_inputs * a;
    let chunks: Vec<Vec<f64>> = mdp
        .features
        .par_chunks(CHUNK)
        .map(|fs| {
            let mut out = Vec::with_capacity(fs.len() * a);
            for f in fs {
                let base = out.len();
                out.extend_from_slice(&w[bias..bias + a]);
                let row = &mut out[base..base + a];
                for &i in f {
                    for (h, x) in row.iter_mut().zip(&w[i as usize * a..(i as usize + 1) * a]) {
                        *h += x;
                    }
                }
            }
            out
        })
        .collect();
    chunks.concat()
}

/// The gradient `Σ_{s,a} d(s, a) ∂score(s, a)/∂w` of linear scores, for per-pair
/// derivatives `d`.
pub(crate) fn linear_grad(mdp: &GameMdp, d: &[f64]) -> Vec<f64> {
    let a = mdp.n_actions;
    let np = (mdp.n_inputs + 1) * a;
    let bias = mdp.n_inputs * a;
    let parts: Vec<Vec<f64>> = mdp
        .features
        .par_chunks(CHUNK)
        .enumerate()
        .map(|(c, fs)| {
            let mut g = vec![0.0; np];
            for (j, f) in fs.iter().enumerate() {
                let s = c * CHUNK + j;
                let ds = &d[s * a..(s + 1) * a];
                if ds.iter().all(|&x| x == 0.0) {
                    continue;
                }
                for (x, y) in g[bias..bias + a].iter_mut().zip(ds) {
                    *x += y;
                }
                for &i in f {
                    for (x, y) in g[i as usize * a..(i as usize + 1) * a].iter_mut().zip(ds) {
                        *x += y;
                    }
                }
            }
            g
        })
        .collect();
    let mut g = vec![0.0; np];
    for p in parts {
        for (x, y) in g.iter_mut().zip(p) {
            *x += y;
        }
    }
    g
}

/// A discriminator of the game (module docs).
#[derive(Clone, Debug)]
pub struct Disc {
    class: Class,
    /// Tabular: one logit per pair; linear: `(n_inputs + 1) x A` weights, bias row last.
    pub params: Vec<f64>,
    adam: Adam,
    /// Never trained (the constant rows): `h = 0`, `D = 1/2`.
    pub frozen: bool,
}

impl Disc {
    /// A zero discriminator (`D = 1/2` everywhere, as the learner's zero initialisation).
    pub fn new(mdp: &GameMdp, class: Class, lr: f64, eps: f64, frozen: bool) -> Disc {
        let n = match class {
            Class::Tabular => mdp.n_pairs(),
            Class::Linear => (mdp.n_inputs + 1) * mdp.n_actions,
        };
        Disc {
            class,
            params: vec![0.0; n],
            adam: Adam::new(n, lr, eps),
            frozen,
        }
    }

    /// The logit of every pair.
    pub fn logits(&self, mdp: &GameMdp) -> Vec<f64> {
        match self.class {
            Class::Tabular => self.params.clone(),
            Class::Linear => linear_scores(mdp, &self.params),
        }
    }

    /// `steps` Adam steps of the logistic loss on the expert distribution `w_e` and the
    /// learner's `w_l` (per pair, each summing to 1). Returns false when frozen (no step).
    pub fn train(&mut self, mdp: &GameMdp, w_e: &[f64], w_l: &[f64], steps: usize) -> bool {
        if self.frozen || self.adam.lr == 0.0 {
            return false;
        }
        let a = mdp.n_actions;
        let mut dh = vec![0.0; w_e.len()];
        for _ in 0..steps {
            let h = match self.class {
                Class::Tabular => None,
                Class::Linear => Some(linear_scores(mdp, &self.params)),
            };
            let h = h.as_deref().unwrap_or(&self.params);
            // d/dh [e softplus(-h) + l softplus(h)] = e (sigmoid(h) - 1) + l sigmoid(h).
            for k in 0..h.len() {
                let (e, l) = (w_e[k], w_l[k]);
                dh[k] = if e == 0.0 && l == 0.0 {
                    0.0
                } else {
                    (e + l) * sigmoid(h[k]) - e
                };
            }
            match self.class {
                Class::Tabular => {
                    for (k, g) in dh.iter_mut().enumerate() {
                        *g /= mdp.multiplicity[k / a];
                    }
                    self.adam.step(&mut self.params, &dh);
                }
                Class::Linear => {
                    let grad = linear_grad(mdp, &dh);
                    self.adam.step(&mut self.params, &grad);
                }
            }
        }
        true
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
