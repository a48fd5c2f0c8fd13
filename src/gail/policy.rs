//! Linear softmax actor and linear critic over sparse binary state features.
//!
//! Both heads share one parameter matrix with 8 columns per input row (7 action scores and
//! the value), so one pass over a state's active features yields everything, the row of a
//! feature is one contiguous 64-byte block, and a single Adam/grad-norm covers the
//! "shared optimiser" of CleanRL's `Agent` (actor and critic clipped together).

use super::simd::{ExpImpl, ScalarExp};
use super::N_ACTIONS;

/// Columns per parameter row: 7 action scores, then the state value.
pub const COLS: usize = N_ACTIONS + 1;

/// Policy `pi(a|s) = softmax_a(z_a(s))` with `z_a(s) = b_a + sum_{f active} W[f][a]`, and value
/// `V(s) = c + sum_{f active} W[f][7]`.
///
/// The parameters are row-major `(n_inputs + 1) x 8`; the last row holds the biases (an
/// always-on input). Zero-initialised: a uniform policy and a zero value, the linear
/// analogue of CleanRL's small-std output layers.
#[derive(Clone, Debug, PartialEq)]
pub struct LinearPolicy {
    n_inputs: usize,
    rows: Vec<Row>,
}

/// One cache-line-aligned parameter row (8 f64 = 64 bytes). The sparse passes touch whole
/// rows at random; with the allocator's 16-byte alignment most rows would straddle two
/// cache lines, which measurably slows the memory-bound PPO update.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[repr(C, align(64))]
pub struct Row(pub [f64; COLS]);

/// The rows as one flat slice.
pub fn flat(rows: &[Row]) -> &[f64] {
    // SAFETY: `Row` is `repr(C)` around `[f64; 8]` with size 64 = 8 * 8 and no padding, so
    // `rows` is `rows.len() * 8` contiguous, initialised, properly aligned f64s.
    unsafe { std::slice::from_raw_parts(rows.as_ptr().cast::<f64>(), rows.len() * COLS) }
}

/// The rows as one flat mutable slice.
pub fn flat_mut(rows: &mut [Row]) -> &mut [f64] {
    // SAFETY: as in `flat`; the borrow is unique.
    unsafe { std::slice::from_raw_parts_mut(rows.as_mut_ptr().cast::<f64>(), rows.len() * COLS) }
}

impl LinearPolicy {
    /// A zero policy over `n_inputs` binary features.
    pub fn new(n_inputs: usize) -> Self {
        Self {
            n_inputs,
            rows: vec![Row::default(); n_inputs + 1],
        }
    }

    /// Flat parameters: row `f` (feature `f`, the bias last) is `params[f * 8 .. f * 8 + 8]`,
    /// columns 0..7 the action scores and column 7 the value.
    pub fn params(&self) -> &[f64] {
        flat(&self.rows)
    }

    /// Mutable flat parameters (same layout as [`Self::params`]).
    pub fn params_mut(&mut self) -> &mut [f64] {
        flat_mut(&mut self.rows)
    }

    /// Number of binary input features (bias excluded).
    pub fn n_inputs(&self) -> usize {
        self.n_inputs
    }

    /// Action scores (entries 0..7) and value (entry 7) of the state with active `features`.
    #[inline]
    pub fn forward(&self, features: &[u32]) -> [f64; COLS] {
        forward(self.params(), features)
    }

    /// Action probabilities of the state with active `features`.
    pub fn probs(&self, features: &[u32]) -> [f64; N_ACTIONS] {
        let out = self.forward(features);
        let logits: [f64; N_ACTIONS] = out[..N_ACTIONS].try_into().unwrap();
        log_softmax(&logits).1
    }
}

/// Scores and value from flat parameters (see [`LinearPolicy`]); the bias row is the last.
#[inline(always)]
pub fn forward(params: &[f64], features: &[u32]) -> [f64; COLS] {
    let (rows, _) = params.as_chunks::<COLS>();
    // Two interleaved accumulators halve the add-latency chain; the summation order is
    // fixed (even-position features, odd-position features, then the bias), so results
    // stay deterministic.
    let mut even = [0.0; COLS];
    let mut odd = [0.0; COLS];
    let mut pairs = features.chunks_exact(2);
    for p in &mut pairs {
        let (w0, w1) = (&rows[p[0] as usize], &rows[p[1] as usize]);
        for k in 0..COLS {
            even[k] += w0[k];
            odd[k] += w1[k];
        }
    }
    if let [f] = pairs.remainder() {
        let w = &rows[*f as usize];
        for k in 0..COLS {
            even[k] += w[k];
        }
    }
    let bias = &rows[rows.len() - 1];
    let mut acc = [0.0; COLS];
    for k in 0..COLS {
        acc[k] = (even[k] + odd[k]) + bias[k];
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

/// Log-probabilities and probabilities of softmax(`z`) with one `exp` per action
/// (the hot loops call this once per sample per epoch).
#[inline]
pub fn log_softmax(z: &[f64; N_ACTIONS]) -> ([f64; N_ACTIONS], [f64; N_ACTIONS]) {
    log_softmax_with(ScalarExp, z)
}

/// [`log_softmax`] with the 7 `exp`s from `x` (the same bits whatever `x`).
#[inline(always)]
pub fn log_softmax_with<X: ExpImpl>(
    x: X,
    z: &[f64; N_ACTIONS],
) -> ([f64; N_ACTIONS], [f64; N_ACTIONS]) {
    let (shifted, probs, s) = softmax_parts_with(x, z);
    let ln_s = s.ln();
    (shifted.map(|v| v - ln_s), probs)
}

/// [`log_softmax_with`] up to its one `ln`: the shifted scores `z - max z`, the
/// probabilities, and the normaliser `s`, with `logp = shifted - ln s`. Lets a caller with
/// many samples take the `ln`s four lanes at a time.
#[inline(always)]
pub fn softmax_parts_with<X: ExpImpl>(
    x: X,
    z: &[f64; N_ACTIONS],
) -> ([f64; N_ACTIONS], [f64; N_ACTIONS], f64) {
    let m = z.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let mut shifted = [0.0; 8];
    for a in 0..N_ACTIONS {
        shifted[a] = z[a] - m;
    }
    let e8 = x.exp8(shifted);
    let e: [f64; N_ACTIONS] = e8[..N_ACTIONS].try_into().unwrap();
    let s: f64 = e.iter().sum();
    let inv_s = 1.0 / s;
    let probs = e.map(|x| x * inv_s);
    (shifted[..N_ACTIONS].try_into().unwrap(), probs, s)
}

/// Draws an action from softmax(`logits`) by inverting the CDF at `u` in [0, 1); returns
/// the action and its log-probability.
#[inline]
pub fn sample(logits: &[f64; N_ACTIONS], u: f64) -> (u8, f64) {
    sample_with(ScalarExp, logits, u)
}

/// [`sample`] with the softmax's `exp`s from `x` (the same bits whatever `x`).
#[inline(always)]
pub fn sample_with<X: ExpImpl>(x: X, logits: &[f64; N_ACTIONS], u: f64) -> (u8, f64) {
    let (a, shifted, s) = sample_parts_with(x, logits, u);
    (a, shifted - s.ln())
}

/// [`sample_with`] up to its one `ln`: the action, its shifted score `z_a - max z` and the
/// softmax's normaliser `s`, with log-probability `shifted - ln s`. Lets a caller with many
/// steps take the `ln`s four lanes at a time.
#[inline(always)]
pub fn sample_parts_with<X: ExpImpl>(x: X, logits: &[f64; N_ACTIONS], u: f64) -> (u8, f64, f64) {
    let (shifted, probs, s) = softmax_parts_with(x, logits);
    let mut cum = 0.0;
    for a in 0..N_ACTIONS {
        cum += probs[a];
        if u < cum {
            return (a as u8, shifted[a], s);
        }
    }
    // Rounding left the total just below 1 and u above it: take the last positive-probability action.
    let a = (0..N_ACTIONS)
        .rev()
        .find(|&a| probs[a] > 0.0)
        .unwrap_or(N_ACTIONS - 1);
    (a as u8, shifted[a], s)
}
