//! Dense Adam and global gradient-norm clipping, in PyTorch's formulation.
//!
//! Dense on purpose: a lazy/sparse Adam would skip the moment decay of untouched
//! parameters and so change the algorithm. The learner's step ([`Adam::step_scaled_clear`])
//! folds the bias corrections into the step size and epsilon (numerics 2); [`Adam::step`]
//! keeps PyTorch's ordering. With a few thousand features x 8 outputs,
//! a dense pass per minibatch costs a few percent of the sparse gradient work.

#[cfg(target_arch = "x86_64")]
mod avx2;

/// Adam optimiser state for one flat parameter vector (`torch.optim.Adam` semantics:
/// bias-corrected moments, `eps` added to the bias-corrected root of the second moment).
#[derive(Clone, Debug)]
pub struct Adam {
    /// Step size; may be changed between steps (learning-rate annealing).
    pub lr: f64,
    /// Exponential decay of the first moment (0.9, as in PyTorch and TensorFlow).
    pub beta1: f64,
    /// Exponential decay of the second moment (0.999).
    pub beta2: f64,
    /// Denominator fuzz term.
    pub eps: f64,
    m: Vec<f64>,
    v: Vec<f64>,
    t: u64,
}

impl Adam {
    /// A fresh optimiser for `n` parameters, moments zero.
    pub fn new(n: usize, lr: f64, eps: f64) -> Self {
        Self {
            lr,
            beta1: 0.9,
            beta2: 0.999,
            eps,
            m: vec![0.0; n],
            v: vec![0.0; n],
            t: 0,
        }
    }

    /// Number of steps taken so far.
    pub fn steps(&self) -> u64 {
        self.t
    }

    /// One descent step `params -= lr * m_hat / (sqrt(v_hat) + eps)`.
    pub fn step(&mut self, params: &mut [f64], grad: &[f64]) {
        assert_eq!(params.len(), self.m.len());
        assert_eq!(grad.len(), self.m.len());
        self.t += 1;
        let (b1, b2) = (self.beta1, self.beta2);
        let bc1 = 1.0 - b1.powi(self.t as i32);
        let bc2_sqrt = (1.0 - b2.powi(self.t as i32)).sqrt();
        let step_size = self.lr / bc1;
        let n = params.len();
        let (m, v, grad) = (&mut self.m[..n], &mut self.v[..n], &grad[..n]);
        // Indexed loop over equal-length slices so the compiler vectorises it.
        for i in 0..n {
            let g = grad[i];
            m[i] = b1 * m[i] + (1.0 - b1) * g;
            v[i] = b2 * v[i] + (1.0 - b2) * g * g;
            let denom = v[i].sqrt() / bc2_sqrt + self.eps;
            params[i] -= step_size * m[i] / denom;
        }
    }
}

impl Adam {
    /// One step of the learner's Adam (numerics 2, docs/performance.md "Issue 27: the
    /// numerics change") with the gradient `grad * coef` when `coef < 1` (the clip of
    /// [`clip_grad_norm`], fused), then zeroes `grad` for the next accumulation.
    ///
    /// Kingma and Ba's own ordering (Algorithm 1, the paragraph after it): the bias
    /// corrections folded into the step size and epsilon once per step,
    /// `p -= (lr * sqrt(bc2) / bc1) * m / (sqrt(v) + eps * sqrt(bc2))`. The same real function
    /// as [`Adam::step`]'s PyTorch ordering with one division per element fewer (five
    /// roundings per element instead of six; its measured error is no larger, see the test
    /// `adam_numerics`). [`Adam::step`] keeps PyTorch's ordering for `predict`.
    #[inline(always)]
    pub fn step_scaled_clear(&mut self, params: &mut [f64], grad: &mut [f64], coef: f64) {
        assert_eq!(params.len(), self.m.len());
        assert_eq!(grad.len(), self.m.len());
        self.t += 1;
        let (b1, b2) = (self.beta1, self.beta2);
        let (step_size, eps) = self.folded();
        let n = params.len();
        let (m, v, grad) = (&mut self.m[..n], &mut self.v[..n], &mut grad[..n]);
        let consts = (b1, b2, step_size, eps);
        #[cfg(target_arch = "x86_64")]
        if avx2::available() {
            // SAFETY: AVX2 was detected.
            unsafe {
                if coef < 1.0 {
                    avx2::adam_loop::<true>(params, grad, m, v, consts, coef);
                } else {
                    avx2::adam_loop::<false>(params, grad, m, v, consts, coef);
                }
            }
            return;
        }
        if coef < 1.0 {
            adam_loop(params, grad, m, v, consts, |g| g * coef);
        } else {
            adam_loop(params, grad, m, v, consts, |g| g);
        }
    }

    /// The step size and epsilon of step `t` with the bias corrections folded in:
    /// `(lr * sqrt(1 - b2^t) / (1 - b1^t), eps * sqrt(1 - b2^t))`.
    #[inline(always)]
    pub fn folded(&self) -> (f64, f64) {
        let bc1 = 1.0 - self.beta1.powi(self.t as i32);
        let bc2_sqrt = (1.0 - self.beta2.powi(self.t as i32)).sqrt();
        (self.lr * bc2_sqrt / bc1, self.eps * bc2_sqrt)
    }
}

/// The element loop of [`Adam::step_scaled_clear`], with the gradient scaling as a closure
/// so that each case compiles branch-free.
///
/// Rows that stop receiving gradient decay their first moment by `b1` per step until it is
/// subnormal (after about 6,700 steps at `b1` = 0.9; half the DoorKey rows do), and every
/// float operation on a subnormal costs a microcode assist of ~100 cycles. Those elements
/// take [`decayed_element`] instead, which gives the same bits with integer arithmetic.
#[inline(always)]
fn adam_loop(
    params: &mut [f64],
    grad: &mut [f64],
    m: &mut [f64],
    v: &mut [f64],
    (b1, b2, step_size, eps): (f64, f64, f64, f64),
    scale: impl Fn(f64) -> f64,
) {
    let n = params.len();
    let (grad, m, v) = (&mut grad[..n], &mut m[..n], &mut v[..n]);
    let consts = (b1, b2, step_size, eps);
    let shortcut = Decay::new(b1, step_size, eps);
    // Runs of 4-element chunks without a subnormal moment go through the plain (vectorised)
    // loop; a chunk with one goes element by element.
    let mut start = 0;
    let mut i = 0;
    while i < n {
        let end = (i + 4).min(n);
        // Branch-free test (`|`, not `||`) so it compiles to vector compares.
        let dirty = m[i..end]
            .iter()
            .fold(false, |acc, x| acc | is_subnormal_bits(*x));
        if dirty {
            let r = start..i;
            adam_plain(
                &mut params[r.clone()],
                &mut grad[r.clone()],
                &mut m[r.clone()],
                &mut v[r],
                consts,
                &scale,
            );
            for k in i..end {
                if !decayed_element(
                    &shortcut,
                    &mut params[k],
                    &mut grad[k],
                    &mut m[k],
                    &mut v[k],
                    b2,
                ) {
                    let r = k..k + 1;
                    adam_plain(
                        &mut params[r.clone()],
                        &mut grad[r.clone()],
                        &mut m[r.clone()],
                        &mut v[r],
                        consts,
                        &scale,
                    );
                }
            }
            start = end;
        }
        i = end;
    }
    let r = start..n;
    adam_plain(
        &mut params[r.clone()],
        &mut grad[r.clone()],
        &mut m[r.clone()],
        &mut v[r],
        consts,
        &scale,
    );
}

/// One element of [`adam_loop`]'s element-by-element case: by [`decayed_element`] when it
/// applies, else by the formula.
#[inline(always)]
fn adam_element(
    shortcut: &Decay,
    (p, g, m, v): (&mut f64, &mut f64, &mut f64, &mut f64),
    consts: (f64, f64, f64, f64),
    scale: &impl Fn(f64) -> f64,
) {
    if !decayed_element(shortcut, p, g, m, v, consts.1) {
        adam_plain(
            std::slice::from_mut(p),
            std::slice::from_mut(g),
            std::slice::from_mut(m),
            std::slice::from_mut(v),
            consts,
            scale,
        );
    }
}

/// When a parameter provably keeps its bits through the step: its new first moment is +0,
/// its new second moment is neither negative nor NaN, and the step's constants are such that
/// the update is +0.
///
/// With `step_size` finite and of positive sign, `step_size * (+0)` is +0; with `eps > 0`
/// and `v >= 0`, `denom = sqrt(v) + eps` is positive (or +inf), so `(+0) / denom` is +0; and
/// `p - (+0)` is `p` for every `p`, -0 and NaN included.
#[derive(Clone, Copy)]
struct Skip {
    enabled: bool,
}

impl Skip {
    #[inline(always)]
    fn new(step_size: f64, eps: f64) -> Self {
        Self {
            enabled: step_size.is_sign_positive() && step_size.is_finite() && eps > 0.0,
        }
    }
}

#[inline(always)]
fn is_subnormal_bits(x: f64) -> bool {
    let b = x.to_bits();
    (b & 0x7ff0_0000_0000_0000 == 0) & (b << 1 != 0)
}

/// The Adam formula over equal-length slices (indexed loop so the compiler vectorises it).
#[inline(always)]
fn adam_plain(
    params: &mut [f64],
    grad: &mut [f64],
    m: &mut [f64],
    v: &mut [f64],
    (b1, b2, step_size, eps): (f64, f64, f64, f64),
    scale: &impl Fn(f64) -> f64,
) {
    let n = params.len();
    let (grad, m, v) = (&mut grad[..n], &mut m[..n], &mut v[..n]);
    for i in 0..n {
        let g = scale(grad[i]);
        grad[i] = 0.0;
        m[i] = b1 * m[i] + (1.0 - b1) * g;
        v[i] = b2 * v[i] + (1.0 - b2) * g * g;
        let denom = v[i].sqrt() + eps;
        params[i] -= step_size * m[i] / denom;
    }
}

/// What [`decayed_element`] needs of one step: `b1` as `mant * 2^-shift`, and whether the
/// parameter update of a subnormal moment is provably below half an ulp of any parameter of
/// magnitude at least 2^-900.
#[derive(Clone, Copy)]
struct Decay {
    mant: u128,
    shift: u32,
    enabled: bool,
}

impl Decay {
    #[inline(always)]
    fn new(b1: f64, step_size: f64, eps: f64) -> Self {
        let bits = b1.to_bits();
        let exp = ((bits >> 52) & 0x7ff) as u32;
        // |update| <= step_size * |m| / eps * (1 + 2^-52)^2 < (step_size / eps) * 2^-1021 for
        // a subnormal m, since the denominator sqrt(v) + eps is at least eps (the folded
        // step size and epsilon of [`Adam::folded`]; their ratio is lr / (1 - b1^t)).
        let ratio_ok = eps > 0.0 && step_size.is_finite() && step_size.abs() / eps < 2f64.powi(60);
        Self {
            mant: u128::from((bits & ((1 << 52) - 1)) | (1 << 52)),
            shift: 1075u32.saturating_sub(exp),
            enabled: b1 > 0.0 && b1 < 1.0 && exp >= 1 && 1075 - exp < 100 && ratio_ok,
        }
    }

    /// `round_half_even(b1 * n)` for a subnormal moment of mantissa `n` (see
    /// [`decayed_element`]).
    #[inline(always)]
    fn decay(&self, n: u128) -> u128 {
        let prod = self.mant * n;
        let mut q = prod >> self.shift;
        let rem = prod & ((1u128 << self.shift) - 1);
        let half = 1u128 << (self.shift - 1);
        if rem > half || (rem == half && q & 1 == 1) {
            q += 1;
        }
        q
    }

    /// The largest `k` (at most 64) such that every subnormal moment of mantissa 1 to `k` is a
    /// fixed point of the decay (`round_half_even(b1 * n) = n`: 1 to 4 at `b1` = 0.9, where
    /// 0.9 n is within 1/2 of n); 0 when the shortcut is off. A row that gets no gradient
    /// any more ends at such a moment and stays there.
    #[inline(always)]
    fn fixed_points(&self) -> u64 {
        if !self.enabled {
            return 0;
        }
        (1..=64u64)
            .take_while(|&n| self.decay(u128::from(n)) == u128::from(n))
            .last()
            .unwrap_or(0)
    }
}

/// The Adam step of one element whose first moment `m` is subnormal and whose gradient is
/// +0 (a row no sample touched), bit-identical to the float formula; returns false (doing
/// nothing) for any other element.
///
/// - `m <- b1 * m + (1 - b1) * 0`: a subnormal `m` is `n * 2^-1074`, so `b1 * m` rounded is
///   `round_half_even(mant * n / 2^shift) * 2^-1074`, whose bit pattern is that integer
///   (also when it reaches the normal range); adding +0 changes nothing unless it is zero.
/// - `v <- b2 * v + 0` in floats as usual (v is not subnormal in practice; if it is, the
///   hardware still gives the right bits).
/// - `p <- p - step_size * m / denom`: with |p| >= 2^-900 the update (< 2^-961, see
///   [`Decay::new`]) is below half an ulp of p, so p keeps its bits.
#[inline(always)]
fn decayed_element(d: &Decay, p: &mut f64, g: &mut f64, m: &mut f64, v: &mut f64, b2: f64) -> bool {
    let v_ok = *v >= 0.0 && v.is_finite();
    if !(d.enabled && v_ok && m.is_subnormal() && g.to_bits() == 0 && p.abs() >= 2f64.powi(-900)) {
        return false;
    }
    let bits = m.to_bits();
    let sign = bits & (1 << 63);
    let q = d.decay(u128::from(bits & ((1 << 52) - 1)));
    *m = if q == 0 {
        // b1 * m rounded to a signed zero, plus (1 - b1) * (+0) = +0.
        f64::from_bits(sign) + 0.0
    } else {
        f64::from_bits(sign | q as u64)
    };
    *v = b2 * *v + 0.0;
    *g = 0.0;
    true
}

/// The coefficient [`clip_grad_norm`] would scale `grad` by (`max_norm / (norm + 1e-6)`;
/// applied only when below 1), without scaling.
#[inline(always)]
pub fn clip_coef(grad: &[f64], max_norm: f64) -> f64 {
    max_norm / (grad_norm(grad) + 1e-6)
}

/// `total += other` (then `other` zeroed), returning the Euclidean norm of the new `total`
/// with exactly the summation of [`clip_grad_norm`], in one pass.
#[inline(always)]
pub fn add_into_and_norm(total: &mut [f64], other: &mut [f64]) -> f64 {
    assert_eq!(total.len(), other.len());
    let mut acc = [0.0; 4];
    let mut t4 = total.chunks_exact_mut(4);
    let mut o4 = other.chunks_exact_mut(4);
    for (t, o) in (&mut t4).zip(&mut o4) {
        for k in 0..4 {
            t[k] += o[k];
            o[k] = 0.0;
            acc[k] += t[k] * t[k];
        }
    }
    let (tr, or) = (t4.into_remainder(), o4.into_remainder());
    for (t, o) in tr.iter_mut().zip(or.iter_mut()) {
        *t += *o;
        *o = 0.0;
    }
    let tail: f64 = tr.iter().map(|g| g * g).sum();
    (((acc[0] + acc[1]) + (acc[2] + acc[3])) + tail).sqrt()
}

#[inline(always)]
fn grad_norm(grad: &[f64]) -> f64 {
    // Four partial sums in a fixed order: breaks the add-latency chain, stays deterministic.
    let mut acc = [0.0; 4];
    let mut chunks = grad.chunks_exact(4);
    for c in &mut chunks {
        for k in 0..4 {
            acc[k] += c[k] * c[k];
        }
    }
    let tail: f64 = chunks.remainder().iter().map(|g| g * g).sum();
    (((acc[0] + acc[1]) + (acc[2] + acc[3])) + tail).sqrt()
}

/// Scales `grad` in place so that its Euclidean norm is at most `max_norm`
/// (`torch.nn.utils.clip_grad_norm_`: coefficient `max_norm / (norm + 1e-6)`, applied only
/// when below 1). Returns the norm before clipping.
pub fn clip_grad_norm(grad: &mut [f64], max_norm: f64) -> f64 {
    let norm = grad_norm(grad);
    let coef = max_norm / (norm + 1e-6);
    if coef < 1.0 {
        for g in grad.iter_mut() {
            *g *= coef;
        }
    }
    norm
}
