//! A stochastic stationary policy evaluated exactly on a task's MDP: the probability of
//! success, failure and timeout within the step limit, from the exact initial distribution
//! (an absorbing Markov chain unrolled backward over T steps, not sampling).
//!
//! With `x_t(s)` the probability of each outcome within `t` more steps from `s`,
//! `x_t(s) = Σ_a π(a|s) · [next is that terminal ? 1 : x_{t-1}(next)]`, `x_0 = 0` for success
//! and failure, and `timeout_0 = 1`; the answer is `Σ_s p0(s) x_T(s)`.
//!
//! **Why `f64`, and what it guarantees.** The policy's probabilities are doubles (softmax
//! outputs), i.e. dyadic rationals, so the exact chain values are dyadic too, but their
//! numerators grow by about 53 bits per step: after T = 180 to 720 steps every state holds a
//! number of 10^4 bits or more, and one step costs a big multiply per pair (measured in
//! `benches/table_bench.rs`: see the README). In `f64` the recursion costs one multiply-add per
//! pair and step, and because every term is non-negative its rounding error has a rigorous
//! a-priori bound ([`ChainOutcome::error_bound`], derived at [`error_bound`]): the chain's
//! exact probabilities under the given doubles lie within that distance of the reported ones
//! ([`super::Guarantee::Enclosed`]). [`evaluate_exact`] does the same in `BigRational` for tiny
//! chains and tests.
//!
//! # Complexity
//! [`evaluate`]: O(T · n_states · n_actions) time, O(n_states) space; the states of one step
//! are computed in parallel, each by a fixed sequential sum, so the result does not depend on
//! the thread count.

use num_rational::BigRational;
use num_traits::{ToPrimitive, Zero};
use rayon::prelude::*;

use crate::envs::Action;
use crate::mdp::pairs::Pairs;
use crate::mdp::Transition;

/// Outcome probabilities of a policy within `steps` steps.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ChainOutcome {
    /// Probability of success.
    pub success: f64,
    /// Probability of failure.
    pub failure: f64,
    /// Probability that the episode is still running after `steps` steps (truncated).
    pub timeout: f64,
    /// Each exact probability lies within this of the reported one.
    pub error_bound: f64,
    /// The step limit.
    pub steps: u32,
}

/// Why a policy cannot be evaluated.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ChainError {
    /// Table lengths disagree.
    #[error("{what} has length {got}, expected {expected}")]
    BadLength {
        /// Which input.
        what: &'static str,
        /// Its length.
        got: usize,
        /// The length it should have.
        expected: usize,
    },
    /// A probability is negative or not finite.
    #[error("state {state} action {action}: probability {p} is not a finite number >= 0")]
    BadProbability {
        /// State.
        state: usize,
        /// Action.
        action: usize,
        /// The value.
        p: f64,
    },
    /// A state's probabilities do not sum to 1 (within 1e-9).
    #[error("state {state}: action probabilities sum to {sum}, not 1")]
    NotNormalised {
        /// State.
        state: usize,
        /// Their sum.
        sum: f64,
    },
}

/// Unit roundoff of `f64`.
const U: f64 = f64::EPSILON / 2.0;

/// `gamma_n = n u / (1 - n u)`, Higham's bound on the relative error of an n-term sum.
fn gamma_n(n: usize) -> f64 {
    let nu = n as f64 * U;
    nu / (1.0 - nu)
}

/// The a-priori error bound of [`evaluate`].
///
/// Let `S >= max_s Σ_a π(a|s)` (exactly; the computed maximum times `1 + gamma_{A}`), `A` the
/// number of actions and `m = gamma_A` (each state's value is an A-term dot product of
/// non-negative terms, whose computed value is within `m` times the exact sum of the computed
/// terms). Computed values satisfy `|x̂_t| <= M_t := (S (1 + m))^t` (timeout starts at 1), and
/// the error `E_t = max_s |x̂_t(s) - x_t(s)|` obeys `E_t <= S E_{t-1} + m S M_{t-1}`, so
/// `E_T <= T m S^T (1 + m)^T`. The initial-distribution sum over `n0` initial states adds the
/// rounding of each `p0` to a double (`u`) and an `n0`-term sum (`gamma_{n0}`), each relative
/// to `M_T`. The bound is evaluated with a 1 % margin, far more than its own rounding.
pub fn error_bound(steps: u32, n_actions: usize, max_row_sum: f64, n_initial: usize) -> f64 {
    let m = gamma_n(n_actions);
    let s = max_row_sum.max(1.0) * (1.0 + gamma_n(n_actions));
    let t = steps as f64;
    let growth = (s * (1.0 + m)).powf(t);
    let chain = t * m * growth;
    let init = (U + gamma_n(n_initial.max(1)) * (1.0 + U)) * growth;
    (chain + init) * 1.01
}

fn check(
    next: &[Transition],
    n_actions: usize,
    initial: &[BigRational],
    policy: &[f64],
) -> Result<f64, ChainError> {
    let n = initial.len();
    for (what, got, expected) in [
        ("next", next.len(), n * n_actions),
        ("policy", policy.len(), n * n_actions),
    ] {
        if got != expected {
            return Err(ChainError::BadLength {
                what,
                got,
                expected,
            });
        }
    }
    let mut max_sum = 0.0f64;
    for s in 0..n {
        let row = &policy[s * n_actions..(s + 1) * n_actions];
        let mut sum = 0.0;
        for (a, &p) in row.iter().enumerate() {
            if !(p.is_finite() && p >= 0.0) {
                return Err(ChainError::BadProbability {
                    state: s,
                    action: a,
                    p,
                });
            }
            sum += p;
        }
        if (sum - 1.0).abs() > 1e-9 {
            return Err(ChainError::NotNormalised { state: s, sum });
        }
        max_sum = max_sum.max(sum);
    }
    Ok(max_sum)
}

/// Success, failure and timeout probabilities of `policy` within `steps` steps.
///
/// `next[s * n_actions + a]` is the transition of pair `(s, a)`, `initial[s]` the exact
/// initial probability of `s`, `policy[s * n_actions + a] = π(a|s)` (each row summing to 1
/// within 1e-9; the doubles are taken as given, not renormalised).
///
/// # Errors
/// [`ChainError`] for inconsistent lengths or a row that is not a probability distribution.
pub fn evaluate(
    next: &[Transition],
    n_actions: usize,
    initial: &[BigRational],
    policy: &[f64],
    steps: u32,
) -> Result<ChainOutcome, ChainError> {
    let max_sum = check(next, n_actions, initial, policy)?;
    let n = initial.len();
    // [success, failure, timeout] per state, interleaved.
    let mut cur = vec![[0.0, 0.0, 1.0]; n];
    let mut new = vec![[0.0f64; 3]; n];
    for _ in 0..steps {
        new.par_iter_mut()
            .with_min_len(1024)
            .enumerate()
            .for_each(|(s, out)| {
                let mut acc = [0.0f64; 3];
                for a in 0..n_actions {
                    let k = s * n_actions + a;
                    let p = policy[k];
                    match next[k] {
                        Transition::State(t) => {
                            let v = &cur[t as usize];
                            acc[0] += p * v[0];
                            acc[1] += p * v[1];
                            acc[2] += p * v[2];
                        }
                        Transition::Success => acc[0] += p,
                        Transition::Failure => acc[1] += p,
                    }
                }
                *out = acc;
            });
        std::mem::swap(&mut cur, &mut new);
    }
    let mut total = [0.0f64; 3];
    let mut n_initial = 0;
    for (s, p0) in initial.iter().enumerate() {
        if p0.is_zero() {
            continue;
        }
        n_initial += 1;
        let p = p0.to_f64().unwrap_or(f64::NAN);
        for k in 0..3 {
            total[k] += p * cur[s][k];
        }
    }
    Ok(ChainOutcome {
        success: total[0],
        failure: total[1],
        timeout: total[2],
        error_bound: error_bound(steps, n_actions, max_sum, n_initial),
        steps,
    })
}

/// [`evaluate`] on a task's real states and pairs (`policy` indexed by pair id), within the
/// task's step limit.
///
/// # Errors
/// As [`evaluate`].
pub fn evaluate_pairs(pairs: &Pairs, policy: &[f64]) -> Result<ChainOutcome, ChainError> {
    evaluate(
        &pairs.next,
        Action::COUNT,
        &pairs.initial_p,
        policy,
        pairs.spec().max_steps(),
    )
}

/// [`evaluate`] in exact rational arithmetic (the doubles of `policy` taken exactly):
/// `(success, failure, timeout)`. Cost grows with the numbers' size (about 53 bits per step),
/// so this is for tiny chains and tests.
///
/// # Errors
/// As [`evaluate`].
pub fn evaluate_exact(
    next: &[Transition],
    n_actions: usize,
    initial: &[BigRational],
    policy: &[f64],
    steps: u32,
) -> Result<[BigRational; 3], ChainError> {
    check(next, n_actions, initial, policy)?;
    let n = initial.len();
    let pi: Vec<BigRational> = policy
        .iter()
        .map(|&p| BigRational::from_float(p).unwrap_or_default())
        .collect();
    let zero = BigRational::zero();
    let one = BigRational::from_integer(1.into());
    let mut cur: Vec<[BigRational; 3]> = vec![[zero.clone(), zero.clone(), one]; n];
    for _ in 0..steps {
        let new: Vec<[BigRational; 3]> = (0..n)
            .into_par_iter()
            .map(|s| {
                let mut acc = [zero.clone(), zero.clone(), zero.clone()];
                for a in 0..n_actions {
                    let k = s * n_actions + a;
                    if pi[k].is_zero() {
                        continue;
                    }
                    match next[k] {
                        Transition::State(t) => {
                            for (x, v) in acc.iter_mut().zip(&cur[t as usize]) {
                                *x += &pi[k] * v;
                            }
                        }
                        Transition::Success => acc[0] += &pi[k],
                        Transition::Failure => acc[1] += &pi[k],
                    }
                }
                acc
            })
            .collect();
        cur = new;
    }
    let mut total = [zero.clone(), zero.clone(), zero];
    for (s, p0) in initial.iter().enumerate() {
        if !p0.is_zero() {
            for k in 0..3 {
                total[k] += p0 * &cur[s][k];
            }
        }
    }
    Ok(total)
}
