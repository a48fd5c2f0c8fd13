//! Logistic-regression discriminator over (state, action) features.
//!
//! phi(s, a) = phi(s) (x) onehot(a) plus a bias per action, so
//! `h(s, a) = b_a + sum_{f active in s} W[f][a]` and `D(s, a) = sigmoid(h)` is the probability
//! that the pair is the expert's. Rewards are functions of the logit h (protocol §3).

use super::simd::{ExpImpl, ScalarExp};
use super::N_ACTIONS;

/// Discriminator parameters, row-major `(n_inputs + 1) x 7`, the last row being the
/// per-action biases. Zero-initialised, so D = sigmoid(0) = 0.5 exactly until trained.
#[derive(Clone, Debug, PartialEq)]
pub struct Discriminator {
    n_inputs: usize,
    /// Flat parameters, row `f` is `params[f * 7 .. f * 7 + 7]`.
    pub params: Vec<f64>,
}

/// Summary of a discriminator over a data set (all fields are means over the pairs).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct DiscEval {
    /// Mean of D = sigmoid(h).
    pub mean_d: f64,
    /// Fraction classified correctly: h > 0 for expert pairs, h < 0 for learner pairs;
    /// a tie (h = 0) counts one half, so the frozen D = 0.5 discriminator scores exactly 0.5.
    pub accuracy: f64,
}

impl Discriminator {
    /// A zero discriminator over `n_inputs` binary state features.
    pub fn new(n_inputs: usize) -> Self {
        Self {
            n_inputs,
            params: vec![0.0; (n_inputs + 1) * N_ACTIONS],
        }
    }

    /// Number of binary state features (bias excluded).
    pub fn n_inputs(&self) -> usize {
        self.n_inputs
    }

    /// The logit h(s, a) = log D - log(1 - D).
    #[inline]
    pub fn logit(&self, features: &[u32], action: u8) -> f64 {
        logit(&self.params, features, action)
    }

    /// The logits of every action at a state, each summed in the same order as [`Self::logit`]
    /// (so bit for bit the same), the state's feature list read once.
    #[inline]
    pub fn logits(&self, features: &[u32]) -> [f64; N_ACTIONS] {
        let bias = self.params.len() - N_ACTIONS;
        let mut h: [f64; N_ACTIONS] = self.params[bias..].try_into().expect("7 biases");
        for &f in features {
            let row = &self.params[f as usize * N_ACTIONS..][..N_ACTIONS];
            for (h, w) in h.iter_mut().zip(row) {
                *h += w;
            }
        }
        h
    }

    /// Mean D and accuracy over `n` pairs given by `pair(j)`, treating them as expert data
    /// when `expert` (accumulated in index order, so the result is deterministic).
    pub fn evaluate<'a>(
        &self,
        n: usize,
        expert: bool,
        pair: impl Fn(usize) -> (&'a [u32], u8),
    ) -> DiscEval {
        DiscEval::of_logits(
            (0..n).map(|j| {
                let (f, a) = pair(j);
                self.logit(f, a)
            }),
            expert,
        )
    }
}

impl DiscEval {
    /// [`Discriminator::evaluate`] of pairs whose logits are `logits` (the same sums in the
    /// same order, so the same bits), for a caller that needs the logits again.
    #[inline]
    pub fn of_logits(logits: impl Iterator<Item = f64>, expert: bool) -> DiscEval {
        let (mut sd, mut sc, mut n) = (0.0, 0.0, 0usize);
        for h in logits {
            sd += sigmoid(h);
            sc += correct(h, expert);
            n += 1;
        }
        let n = n.max(1) as f64;
        DiscEval {
            mean_d: sd / n,
            accuracy: sc / n,
        }
    }
}

/// 1, 0 or 1/2: whether logit `h` classifies a pair from the given source correctly.
#[inline]
pub fn correct(h: f64, expert: bool) -> f64 {
    if h == 0.0 {
        0.5
    } else if (h > 0.0) == expert {
        1.0
    } else {
        0.0
    }
}

/// h(s, a) from flat parameters (see [`Discriminator`]).
#[inline]
pub fn logit(params: &[f64], features: &[u32], action: u8) -> f64 {
    let a = action as usize;
    let bias = params.len() - N_ACTIONS;
    let mut h = params[bias + a];
    for &f in features {
        h += params[f as usize * N_ACTIONS + a];
    }
    h
}

/// How many pairs ahead [`loss_and_grad_with`] prefetches feature lists.
const PREFETCH_AHEAD: usize = 8;

/// Hint that `s` (a feature list, at most a few cache lines) is read soon: its first and
/// last line are prefetched. Changes no value.
#[inline(always)]
pub fn prefetch_slice<T>(s: &[T]) {
    #[cfg(target_arch = "x86_64")]
    if let (Some(first), Some(last)) = (s.first(), s.last()) {
        use std::arch::x86_64::{_mm_prefetch, _MM_HINT_T0};
        // SAFETY: a prefetch of a valid address has no effect on program state.
        unsafe {
            _mm_prefetch::<_MM_HINT_T0>((first as *const T).cast::<i8>());
            _mm_prefetch::<_MM_HINT_T0>((last as *const T).cast::<i8>());
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = s;
}

/// Numerically stable log(1 + e^x).
#[inline]
pub fn softplus(x: f64) -> f64 {
    x.max(0.0) + (-x.abs()).exp().ln_1p()
}

/// Numerically stable 1 / (1 + e^-x).
#[inline]
pub fn sigmoid(x: f64) -> f64 {
    if x >= 0.0 {
        1.0 / (1.0 + (-x).exp())
    } else {
        let e = x.exp();
        e / (1.0 + e)
    }
}

/// The logistic (sigmoid cross-entropy) loss with expert label 1 and learner label 0,
/// each source averaged separately as in GAIL implementations:
/// L = mean_expert softplus(-h) + mean_learner softplus(h).
/// Adds dL/dparams to `grad` and returns L.
pub fn loss_and_grad(
    params: &[f64],
    expert: &[(&[u32], u8)],
    learner: &[(&[u32], u8)],
    grad: &mut [f64],
) -> f64 {
    loss_and_grad_with(ScalarExp, params, expert, learner, grad, &mut Vec::new())
}

/// [`loss_and_grad`] with `exp` from `x` and a reusable buffer: the logits of a source first,
/// their `exp(-|h|)` batched, then the losses and gradient in pair order. `softplus(+-h)` and
/// `sigmoid(h)` both take `exp(-|h|)` (for h >= 0 sigmoid's `exp(-h)`, else its `exp(h)`), so
/// one `exp` per pair gives the same bits as [`softplus`] and [`sigmoid`] with two.
#[inline(always)]
pub fn loss_and_grad_with<X: ExpImpl>(
    x: X,
    params: &[f64],
    expert: &[(&[u32], u8)],
    learner: &[(&[u32], u8)],
    grad: &mut [f64],
    buf: &mut Vec<[f64; 2]>,
) -> f64 {
    let bias = params.len() - N_ACTIONS;
    let mut loss = 0.0;
    let mut e = [0.0; 64];
    for (data, is_expert) in [(expert, true), (learner, false)] {
        if data.is_empty() {
            continue;
        }
        buf.clear();
        // The pairs were drawn at random from a few megabytes of feature lists: prefetching
        // each list a few pairs ahead hides the cache miss its first read would wait on.
        for (k, &(f, a)) in data.iter().enumerate() {
            if let Some(&(ahead, _)) = data.get(k + PREFETCH_AHEAD) {
                prefetch_slice(ahead);
            }
            buf.push([logit(params, f, a), 0.0]);
        }
        for chunk in buf.chunks_mut(64) {
            let n = chunk.len();
            for (e, hb) in e.iter_mut().zip(chunk.iter()) {
                *e = -hb[0].abs();
            }
            x.exp_slice(&mut e[..n]);
            for (e, hb) in e.iter().zip(chunk.iter_mut()) {
                hb[1] = *e;
            }
        }
        let inv_n = 1.0 / data.len() as f64;
        for (&(f, a), &[h, e]) in data.iter().zip(buf.iter()) {
            let sig = if h >= 0.0 {
                1.0 / (1.0 + e)
            } else {
                e / (1.0 + e)
            };
            // d softplus(-h)/dh = sigmoid(h) - 1 and d softplus(h)/dh = sigmoid(h).
            let (l, dh) = if is_expert {
                ((-h).max(0.0) + e.ln_1p(), sig - 1.0)
            } else {
                (h.max(0.0) + e.ln_1p(), sig)
            };
            loss += l * inv_n;
            let dh = dh * inv_n;
            let a = a as usize;
            grad[bias + a] += dh;
            for &i in f {
                grad[i as usize * N_ACTIONS + a] += dh;
            }
        }
    }
    loss
}
