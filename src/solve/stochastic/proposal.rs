//! The sweep's proposal at a sample: `f64` policy iteration from a warm start (the previous
//! sample's policy), each policy evaluated by dense Gaussian elimination. A guess only: the
//! exact policy iteration of [`super::gamma`] proves it optimal or corrects it, so nothing
//! here decides a result; a good guess saves exact rounds, each of which costs a policy's
//! symbolic advantages.
//!
//! Near-ties (Q-values within a relative `TIE` of the best) go to the lowest action, so that
//! the guess is the canonical optimal policy whenever the float values are accurate enough.
//!
//! # Complexity
//! Per round O(|S|^3) flops for the evaluation and O(outcomes) for the improvement; at most
//! [`MAX_ROUNDS`] rounds.

use super::StochMdp;
use crate::rational::to_f64;
use crate::solve::Next;

/// Rounds of float policy iteration at most (exact rounds finish whatever is left).
const MAX_ROUNDS: usize = 100;

/// Relative tolerance under which two Q-values count as tied.
const TIE: f64 = 1e-11;

/// The float data of `m` that every proposal reuses.
pub(super) struct FloatMdp {
    probs: Vec<f64>,
    rewards: Vec<f64>,
}

impl FloatMdp {
    pub(super) fn new(m: &StochMdp) -> FloatMdp {
        FloatMdp {
            probs: m.outcomes.iter().map(|(_, p)| to_f64(p)).collect(),
            rewards: m.reward_values.iter().map(to_f64).collect(),
        }
    }
}

/// An optimal policy of `m` at `gamma` (terminals worth `term`), probably the canonical one,
/// by `f64` policy iteration from `start`.
pub(super) fn propose(
    m: &StochMdp,
    f: &FloatMdp,
    gamma: f64,
    term: &[f64; 3],
    start: Vec<usize>,
) -> Vec<usize> {
    let n = m.n_states();
    let q = |v: &[f64], k: usize| -> f64 {
        let mut acc = 0.0;
        for o in m.out[k] as usize..m.out[k + 1] as usize {
            acc += f.probs[o]
                * match m.outcomes[o].0 {
                    Next::State(j) => v[j as usize],
                    Next::Terminal(t) => term[t.index()],
                };
        }
        f.rewards[m.reward[k] as usize] + gamma * acc
    };
    let mut policy = start;
    let mut v = vec![0.0; n];
    for _ in 0..MAX_ROUNDS {
        let Some(x) = evaluate(m, f, gamma, term, &policy) else {
            break;
        };
        v = x;
        let tol = TIE * (1.0 + v.iter().fold(0.0f64, |a, b| a.max(b.abs())));
        let mut changed = false;
        for (s, action) in policy.iter_mut().enumerate() {
            let ks = m.pairs(s);
            let first = ks.start;
            let current = q(&v, first + *action);
            let best = ks
                .clone()
                .map(|k| q(&v, k))
                .fold(f64::NEG_INFINITY, f64::max);
            if best > current + tol {
                *action = ks
                    .clone()
                    .position(|k| q(&v, k) >= best - tol)
                    .expect("the best is an action");
                changed = true;
            }
        }
        if !changed {
            break;
        }
    }
    // The lowest action tied with the best, at the last values.
    let tol = TIE * (1.0 + v.iter().fold(0.0f64, |a, b| a.max(b.abs())));
    for (s, action) in policy.iter_mut().enumerate() {
        let ks = m.pairs(s);
        let best = ks
            .clone()
            .map(|k| q(&v, k))
            .fold(f64::NEG_INFINITY, f64::max);
        if let Some(a) = ks.clone().position(|k| q(&v, k) >= best - tol) {
            *action = a;
        }
    }
    policy
}

/// The values of `policy`: `(I - gamma P_pi) v = r_pi + gamma P_T term` by Gaussian
/// elimination with partial pivoting (`None` if a pivot vanishes, which `gamma < 1` rules out
/// in exact arithmetic).
fn evaluate(
    m: &StochMdp,
    f: &FloatMdp,
    gamma: f64,
    term: &[f64; 3],
    policy: &[usize],
) -> Option<Vec<f64>> {
    let n = m.n_states();
    let mut a = vec![0.0f64; n * n];
    let mut b = vec![0.0f64; n];
    for s in 0..n {
        let k = m.start[s] as usize + policy[s];
        a[s * n + s] += 1.0;
        b[s] = f.rewards[m.reward[k] as usize];
        for o in m.out[k] as usize..m.out[k + 1] as usize {
            match m.outcomes[o].0 {
                Next::State(j) => a[s * n + j as usize] -= gamma * f.probs[o],
                Next::Terminal(t) => b[s] += gamma * f.probs[o] * term[t.index()],
            }
        }
    }
    for c in 0..n {
        let piv = (c..n).max_by(|&x, &y| a[x * n + c].abs().total_cmp(&a[y * n + c].abs()))?;
        if a[piv * n + c] == 0.0 || !a[piv * n + c].is_finite() {
            return None;
        }
        if piv != c {
            for j in 0..n {
                a.swap(piv * n + j, c * n + j);
            }
            b.swap(piv, c);
        }
        let d = a[c * n + c];
        for r in c + 1..n {
            let f = a[r * n + c] / d;
            if f == 0.0 {
                continue;
            }
            for j in c..n {
                a[r * n + j] -= f * a[c * n + j];
            }
            b[r] -= f * b[c];
        }
    }
    let mut x = vec![0.0f64; n];
    for c in (0..n).rev() {
        let mut acc = b[c];
        for j in c + 1..n {
            acc -= a[c * n + j] * x[j];
        }
        x[c] = acc / a[c * n + c];
    }
    x.iter().all(|v| v.is_finite()).then_some(x)
}
