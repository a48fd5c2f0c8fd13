//! The optimality certificate decided in `f64` alone, with a rigorous a-posteriori error
//! bound, for the usual case of a learned reward: one optimal action per state, every other
//! action clearly worse.
//!
//! [`super::certificate`] evaluates the candidate policy `pi` exactly and then compares in
//! `f64` with a filter. Here the exact values are never formed. With `v` any finite vector
//! (the float policy iteration's values of `pi`) and `V` the exact values of `pi`, the error
//! `e = v - V` satisfies `e = rho + gamma P e`, where `P` follows `pi` (terminals contribute
//! no error: their values are exact constants) and `rho(s) = v(s) - r(s, pi(s)) - gamma
//! v(next)` is the exact residual of `v`. So `|e|_inf <= |rho|_inf / (1 - gamma) = E`, however
//! `v` was computed (no reliance on the accuracy of `exp_m1`, `ln_1p` or the evaluation order).
//! `rho` is computed in `f64` and bounded by the computed residual plus its rounding.
//!
//! Then for every `(s, a)` with `a != pi(s)`:
//! `r(s, a) + gamma V(t) - V(s) <= [r + gamma v(t) - v(s)] + 2E`, and the bracket is within
//! the filter's rounding bound of the computed gap. When every such upper bound is negative,
//! every non-policy action is strictly worse than `pi`'s under `pi`'s exact values: those
//! values satisfy the Bellman optimality equation, so they are the optimal values and
//! `{pi(s)}` is exactly the set of optimal actions of each state. That is the same answer, bit
//! for bit, that the exact certificate gives (which would find no switch and no tie).
//!
//! Where any comparison is too close to call (an exact tie such as two actions with equal
//! rewards into one state, a near-tie, a candidate not yet optimal, a non-finite float), it
//! proves nothing and the caller runs the exact path.
//!
//! # Rounding bounds
//! Rewards, terminal values and `gamma` are the nearest doubles to the exact rationals
//! (relative error `u = 2^-53`, or exact; `BigRational::to_f64` rounds to nearest), and each
//! residual or gap takes three more roundings, so the computed residual or gap is within
//! `8 u (|v(s)| + |r| + |v(t)|)` of the one with exact rewards, `gamma` and terminal values
//! (plus underflow, at most `2^-1074` per operation). The bounds used are `2^-40` relative and
//! `1e-290` absolute (the exact certificate's filter), over a factor of 1000 to spare, and the
//! sums of bounds are widened by `2^-20` for their own rounding.
//!
//! # Complexity
//! O(n_states * n_actions) `f64` operations, no allocation.

use std::cmp::Ordering;

use super::{DetMdp, Next, TerminalValues};
use crate::rational::{to_f64, Gamma};

/// Relative bound of one residual or gap's rounding (see the module docs).
const REL: f64 = 1.0 / (1u64 << 40) as f64;
/// Absolute bound (underflow).
const ABS: f64 = 1e-290;
/// Widening of a computed bound for its own rounding.
const WIDEN: f64 = 1.0 + 1.0 / (1u64 << 20) as f64;

/// The doubles of one discount factor and terminal values, with a lower bound on `1 - gamma`.
#[derive(Clone, Copy, Debug)]
pub struct Floats {
    /// `gamma`, nearest.
    pub gamma: f64,
    /// The terminal values, nearest.
    pub term: [f64; 3],
    /// A lower bound on `1 - gamma` (0 when the double cannot give one).
    one_minus_low: f64,
}

impl Floats {
    /// The doubles of `gamma` and `terminal`.
    pub fn new(gamma: &Gamma, terminal: &TerminalValues) -> Floats {
        let om = to_f64(&(num_rational::BigRational::from_integer(1.into()) - &**gamma));
        Floats {
            gamma: to_f64(gamma),
            term: std::array::from_fn(|i| to_f64(&terminal.values[i])),
            // Nearest rounding is within 2^-53 relative while the double is normal.
            one_minus_low: if om >= f64::MIN_POSITIVE {
                om / WIDEN
            } else {
                0.0
            },
        }
    }
}

/// `true` when every non-policy action is proved strictly worse than `policy`'s under
/// `policy`'s exact values (see the module docs): then `policy` is the unique optimal policy.
/// `rf[i]` is the double of the reward index `i`, `v` any values of `policy`.
pub fn unique_optimal(mdp: &DetMdp, rf: &[f64], f: &Floats, policy: &[u8], v: &[f64]) -> bool {
    let (g, na) = (f.gamma, mdp.n_actions);
    let succ = |s: usize, a: usize| match mdp.next(s, a) {
        Next::State(t) => v[t as usize],
        Next::Terminal(k) => f.term[k.index()],
    };
    let mut resid: f64 = 0.0;
    for s in 0..mdp.n_states {
        let a = policy[s] as usize;
        let (r, x) = (rf[mdp.reward_index(s, a) as usize], succ(s, a));
        let rho = v[s] - (r + g * x);
        let bound = rho.abs() + REL * (v[s].abs() + r.abs() + x.abs()) + ABS;
        // An incomparable (NaN) bound is kept, and refused below.
        if !matches!(
            bound.partial_cmp(&resid),
            Some(Ordering::Less | Ordering::Equal)
        ) {
            resid = bound;
        }
    }
    if !(resid.is_finite() && f.one_minus_low > 0.0) {
        return false;
    }
    let two_e = 2.0 * (resid * WIDEN / f.one_minus_low) * WIDEN;
    for s in 0..mdp.n_states {
        let p = policy[s] as usize;
        let vs = v[s];
        for a in (0..na).filter(|&a| a != p) {
            let (r, x) = (rf[mdp.reward_index(s, a) as usize], succ(s, a));
            let gap = (r + g * x) - vs;
            let tol = (two_e + REL * (vs.abs() + r.abs() + x.abs()) + ABS) * WIDEN;
            // Only a strict, comparable `gap < -tol` proves; NaN refuses.
            if gap.partial_cmp(&-tol) != Some(Ordering::Less) {
                return false;
            }
        }
    }
    true
}
