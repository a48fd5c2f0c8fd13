//! Dense Adam and global gradient-norm clipping, in PyTorch's formulation.
//!
//! Dense on purpose: a lazy/sparse Adam would skip the moment decay of untouched
//! parameters and so change the algorithm. With a few thousand features x 8 outputs,
//! a dense pass per minibatch costs a few percent of the sparse gradient work.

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
    /// [`Adam::step`] with the gradient `grad * coef` when `coef < 1` (the clip of
    /// [`clip_grad_norm`], fused), then zeroes `grad` for the next accumulation.
    #[inline(always)]
    pub fn step_scaled_clear(&mut self, params: &mut [f64], grad: &mut [f64], coef: f64) {
        assert_eq!(params.len(), self.m.len());
        assert_eq!(grad.len(), self.m.len());
        self.t += 1;
        let (b1, b2) = (self.beta1, self.beta2);
        let bc1 = 1.0 - b1.powi(self.t as i32);
        let bc2_sqrt = (1.0 - b2.powi(self.t as i32)).sqrt();
        let step_size = self.lr / bc1;
        let eps = self.eps;
        let n = params.len();
        let (m, v, grad) = (&mut self.m[..n], &mut self.v[..n], &mut grad[..n]);
        // Once b2^t is below half an ulp of 1 the bias correction is exactly 1, and x / 1 = x
        // bit for bit: the loop then skips one of its three divider operations per element.
        match (coef < 1.0, bc2_sqrt == 1.0) {
            (true, true) => adam_loop(
                params,
                grad,
                m,
                v,
                (b1, b2, step_size, eps),
                |g| g * coef,
                |x| x,
            ),
            (true, false) => adam_loop(
                params,
                grad,
                m,
                v,
                (b1, b2, step_size, eps),
                |g| g * coef,
                |x| x / bc2_sqrt,
            ),
            (false, true) => adam_loop(params, grad, m, v, (b1, b2, step_size, eps), |g| g, |x| x),
            (false, false) => adam_loop(
                params,
                grad,
                m,
                v,
                (b1, b2, step_size, eps),
                |g| g,
                |x| x / bc2_sqrt,
            ),
        }
    }
}

/// The element loop of [`Adam::step_scaled_clear`], with the gradient scaling and the bias
/// correction of the root as closures so that each combination compiles branch-free.
#[inline(always)]
fn adam_loop(
    params: &mut [f64],
    grad: &mut [f64],
    m: &mut [f64],
    v: &mut [f64],
    (b1, b2, step_size, eps): (f64, f64, f64, f64),
    scale: impl Fn(f64) -> f64,
    unbias: impl Fn(f64) -> f64,
) {
    let n = params.len();
    let (grad, m, v) = (&mut grad[..n], &mut m[..n], &mut v[..n]);
    for i in 0..n {
        let g = scale(grad[i]);
        grad[i] = 0.0;
        m[i] = b1 * m[i] + (1.0 - b1) * g;
        v[i] = b2 * v[i] + (1.0 - b2) * g * g;
        let denom = unbias(v[i].sqrt()) + eps;
        params[i] -= step_size * m[i] / denom;
    }
}

/// The coefficient [`clip_grad_norm`] would scale `grad` by (`max_norm / (norm + 1e-6)`;
/// applied only when below 1), without scaling.
#[inline(always)]
pub fn clip_coef(grad: &[f64], max_norm: f64) -> f64 {
    max_norm / (grad_norm(grad) + 1e-6)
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
