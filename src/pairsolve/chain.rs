//! A stochastic stationary policy evaluated exactly on a task's MDP: the probability of
//! success, failure and timeout within the step limit, from the exact initial distribution
//! (an absorbing Markov chain unrolled backward over T steps, not sampling).
//!
//! With `m_t(s)` the probability of being in `s` after `t` steps (`m_0` the initial
//! distribution), `m_{t+1}(s') = Σ_{(s,a) -> s'} m_t(s) π(a|s)`; success within `T` steps is
//! `Σ_{t<T} Σ_s m_t(s) π(success actions | s)` (failure alike), timeout `Σ_s m_T(s)`
//! ([`ChainModel`]).
//!
//! **Why `f64`, and what it guarantees.** The policy's probabilities are doubles (softmax
//! outputs), i.e. dyadic rationals, so the exact chain values are dyadic too, but their
//! numerators grow by about 53 bits per step: after T = 180 to 720 steps every state holds a
//! number of 10^4 bits or more, and one step costs a big multiply per pair (measured in
//! `benches/table_bench.rs`: see the README). In `f64` the recursion costs one multiply-add per
//! pair and step, and because every term is non-negative its rounding error has a rigorous
//! a-priori bound ([`ChainOutcome::error_bound`], derived at [`error_bound`]): the chain's
//! exact probabilities under the given doubles lie within that distance of the reported ones
//! ([`crate::solve::Guarantee::Enclosed`]). [`evaluate_exact`] does the same in `BigRational` for tiny
//! chains and tests.
//!
//! # Complexity
//! [`evaluate`]: O(T · n_states · n_actions) time (one multiply-add per pair and step),
//! O(n_states · n_actions) space for the predecessor lists of [`ChainModel`]. Independent
//! blocks of states run all steps in parallel; each state's sum and each chunk's total has a
//! fixed order, so the result does not depend on the blocking or the thread count.
//! [`ChainModel::evaluate_many`] runs several policies side by side in one pass (the same
//! doubles per policy as alone), sharing the structure's loads among them.

use num_rational::BigRational;
use num_traits::Zero;
use rayon::prelude::*;

use crate::envs::Action;
use crate::mdp::pairs::Pairs;
use crate::mdp::Transition;

mod model;
pub use model::{ChainModel, LANES};

/// States summed per chunk, then chunks in order: the sums are deterministic for any
/// thread count, and their rounding grows with `CHUNK + n / CHUNK`, not with `n`.
const CHUNK: usize = 1024;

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

/// The a-priori error bound of [`ChainModel::evaluate`].
///
/// Let `S >= max_s Σ_a π(a|s)` exactly (the computed maximum times `1 + gamma_A` for `A`
/// actions), `d` the largest number of predecessor entries of a state, `G = min(n, CHUNK) +
/// ceil(n / CHUNK) + A + 1` (a chunked sum of products of `A`-term sums), and `E_t = Σ_s |m̂_t(s) - m_t(s)|`
/// the error of the computed mass. Rounding `p0` gives `E_0 <= u`. A pull step is a `d`-term
/// dot product of non-negative terms, so `E_{t+1} <= S E_t + gamma_d S M̂_t`, where the
/// computed mass `M̂_t = Σ_s m̂_t(s) <= B_t := (1 + u) (S (1 + gamma_d))^t`; hence `E_t <=
/// B_t (u + t gamma_d)`. Each step's success (failure) increment is off by at most `S E_t`
/// (propagated) plus `gamma_G S B_t` (its own rounding), and summing the `T` increments adds
/// `gamma_T` of their total; the timeout, a chunked sum of `m̂_T`, is off by `E_T + gamma_G
/// B_T`. With `B_t <= B_T` every output is within
/// `B_T [S (T + 1)(u + T gamma_d) + (gamma_G + 2 gamma_T)(S T + 1)]`, evaluated with a 1 % margin
/// (far more than the rounding of the bound itself).
pub fn error_bound(
    steps: u32,
    n_actions: usize,
    max_in: usize,
    max_row_sum: f64,
    n_states: usize,
) -> f64 {
    let s = max_row_sum.max(1.0) * (1.0 + gamma_n(n_actions));
    let gd = gamma_n(max_in.max(1));
    let gg = gamma_n(n_states.min(CHUNK) + n_states.div_ceil(CHUNK) + n_actions + 1);
    let gt = gamma_n(steps.max(1) as usize);
    let t = steps as f64;
    let b = (1.0 + U) * (s * (1.0 + gd)).powf(t);
    b * (s * (t + 1.0) * (U + t * gd) + (gg + 2.0 * gt) * (s * t + 1.0)) * 1.01
}

/// `next` holds one transition per (state, action) of `n` states.
fn check_next(next: &[Transition], n_actions: usize, n: usize) -> Result<(), ChainError> {
    if next.len() != n * n_actions {
        return Err(ChainError::BadLength {
            what: "next",
            got: next.len(),
            expected: n * n_actions,
        });
    }
    Ok(())
}

fn check(
    next: &[Transition],
    n_actions: usize,
    initial: &[BigRational],
    policy: &[f64],
) -> Result<f64, ChainError> {
    let n = initial.len();
    check_next(next, n_actions, n)?;
    check_policy(n, n_actions, policy)
}

/// Checks that `policy` holds a probability distribution per state; returns the largest row
/// sum as computed.
fn check_policy(n: usize, n_actions: usize, policy: &[f64]) -> Result<f64, ChainError> {
    if policy.len() != n * n_actions {
        return Err(ChainError::BadLength {
            what: "policy",
            got: policy.len(),
            expected: n * n_actions,
        });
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
/// within 1e-9; the doubles are taken as given, not renormalised). For many policies on one
/// chain, build the [`ChainModel`] once.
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
    ChainModel::new(next, n_actions, initial)?.evaluate(policy, steps)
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
