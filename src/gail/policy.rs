//! Linear softmax actor and linear critic over sparse binary state features.
//!
//! Both heads share one parameter matrix with 8 columns per input row (7 action scores and
//! the value), so one pass over a state's active features yields everything, the row of a
//! feature is one contiguous 64-byte block, and a single Adam/grad-norm covers the
//! "shared optimiser" of CleanRL's `Agent` (actor and critic clipped together).

use super::N_ACTIONS;

/// Columns per parameter row: 7 action scores, then the state value.
pub const COLS: usize = N_ACTIONS + 1;

/// Policy pi(a|s) = softmax_a(z_a(s)) with z_a(s) = b_a + sum_{f active} W[f][a], and value
/// V(s) = c + sum_{f active} W[f][7].
///
/// `params` is row-major `(n_inputs + 1) x 8`; the last row holds the biases (an always-on
/// input). Zero-initialised: a uniform policy and a zero value, the linear analogue of
/// CleanRL's small-std output layers.
#[derive(Clone, Debug, PartialEq)]
pub struct LinearPolicy {
    n_inputs: usize,
    /// Flat parameters, row `f` is `params[f * 8 .. f * 8 + 8]`.
    pub params: Vec<f64>,
}

impl LinearPolicy {
    /// A zero policy over `n_inputs` binary features.
    pub fn new(n_inputs: usize) -> Self {
        Self {
            n_inputs,
            params: vec![0.0; (n_inputs + 1) * COLS],
        }
    }

    /// Number of binary input features (bias excluded).
    pub fn n_inputs(&self) -> usize {
        self.n_inputs
    }

    /// Action scores (entries 0..7) and value (entry 7) of the state with active `features`.
    #[inline]
    pub fn forward(&self, features: &[u32]) -> [f64; COLS] {
        forward(&self.params, features)
    }

    /// Action probabilities of the state with active `features`.
    pub fn probs(&self, features: &[u32]) -> [f64; N_ACTIONS] {
        let out = self.forward(features);
        let logits: [f64; N_ACTIONS] = out[..N_ACTIONS].try_into().unwrap();
        let lse = log_sum_exp(&logits);
        logits.map(|z| (z - lse).exp())
    }
}

/// Scores and value from flat parameters (see [`LinearPolicy`]); the bias row is the last.
#[inline]
pub fn forward(params: &[f64], features: &[u32]) -> [f64; COLS] {
    let (rows, _) = params.as_chunks::<COLS>();
    let mut acc = rows[rows.len() - 1];
    for &f in features {
        let w = &rows[f as usize];
        for k in 0..COLS {
            acc[k] += w[k];
        }
    }
    acc
}

/// Adds `d` to the parameter rows of every active feature and of the bias: the gradient of
/// a loss whose derivative with respect to (scores, value) of this state is `d`.
#[inline]
pub fn accumulate(grad: &mut [f64], features: &[u32], d: &[f64; COLS]) {
    let (rows, _) = grad.as_chunks_mut::<COLS>();
    let last = rows.len() - 1;
    for &f in features.iter() {
        let g = &mut rows[f as usize];
        for k in 0..COLS {
            g[k] += d[k];
        }
    }
    let g = &mut rows[last];
    for k in 0..COLS {
        g[k] += d[k];
    }
}

/// log sum_a exp(z_a), shifted by the maximum for stability.
#[inline]
pub fn log_sum_exp(z: &[f64; N_ACTIONS]) -> f64 {
    let m = z.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    m + z.iter().map(|&x| (x - m).exp()).sum::<f64>().ln()
}

/// Draws an action from softmax(`logits`) by inverting the CDF at `u` in [0, 1); returns
/// the action and its log-probability.
#[inline]
pub fn sample(logits: &[f64; N_ACTIONS], u: f64) -> (u8, f64) {
    let lse = log_sum_exp(logits);
    let mut cum = 0.0;
    for (a, &z) in logits.iter().enumerate() {
        cum += (z - lse).exp();
        if u < cum {
            return (a as u8, z - lse);
        }
    }
    // Rounding left the total just below 1 and u above it: take the last positive-probability action.
    let a = (0..N_ACTIONS)
        .rev()
        .find(|&a| (logits[a] - lse).exp() > 0.0)
        .unwrap_or(N_ACTIONS - 1);
    (a as u8, logits[a] - lse)
}
