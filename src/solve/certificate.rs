//! The exact optimality certificate, and exact policy improvement until it holds.
//!
//! Values `V` are optimal iff they satisfy the Bellman optimality equation
//! `V(s) = max_a r(s, a) + gamma V(next(s, a))` for every state. When `V` is the exact value
//! of a policy `pi`, equality already holds for `a = pi(s)`, so the certificate is the check
//! that **no action improves any state**: `r(s, a) + gamma V(next) <= V(s)` for all `(s, a)`.
//!
//! Most comparisons are decided in `f64` with a rigorous error bound (a filter, as in exact
//! geometric predicates); only near-ties fall through to exact `BigRational` comparison, and
//! those are memoised per `(value class of s, reward, value class of next)`. Where an action
//! improves a state, the policy switches to it (exact Howard improvement) and is re-evaluated,
//! which terminates because each switch strictly increases the policy's value.
//!
//! # Complexity
//! Per round: O(n_states * n_actions) `f64` and hash operations, plus one exact comparison per
//! distinct near-tie key. Rounds: 1 when the float candidate is optimal, otherwise at most the
//! number of policies (finite), in practice a handful.

use std::cmp::Ordering;
use std::collections::HashMap;

use num_rational::BigRational;
use num_traits::Zero;

use super::exact_eval::{evaluate_scaled, ExactValues, FxBuild};
use super::{DetMdp, Next, SolveStats, TerminalValues};
use crate::rational::to_f64;

/// Evidence that a value vector is not the optimal value function.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum CertificateViolation {
    /// Action `action` in state `state` beats the claimed value by `gap > 0`:
    /// `r(s, a) + gamma V(next) - V(s) = gap`.
    #[error("state {state}: action {action} improves the claimed value by {gap}")]
    Improvable {
        /// The state.
        state: usize,
        /// The improving action.
        action: u8,
        /// `r(s, a) + gamma V(next) - V(s)`, positive.
        gap: BigRational,
    },
    /// No action attains the claimed value of `state`: `V(s) - max_a Q(s, a) = gap > 0`.
    #[error("state {state}: no action attains the claimed value (it exceeds the best by {gap})")]
    Unattained {
        /// The state.
        state: usize,
        /// `V(s) - max_a Q(s, a)`, positive.
        gap: BigRational,
    },
    /// The value vector has the wrong length.
    #[error("expected {expected} values, got {got}")]
    WrongLength {
        /// `n_states`.
        expected: usize,
        /// `values.len()`.
        got: usize,
    },
}

/// Checks exactly that `values` is the optimal value function of `mdp` at `gamma`.
///
/// # Returns
/// `Ok(())` iff for every state, every action's `r + gamma V(next) <= V(s)` and some action
/// attains equality (the Bellman optimality equation, whose unique solution for `gamma < 1` is
/// the optimal value function).
///
/// # Errors
/// The first violation found (lowest state, then lowest action), with its exact gap.
///
/// # Complexity
/// O(n_states * n_actions) exact rational operations, O(1) auxiliary space: meant for tests
/// and independent re-checks; [`super::solve`] uses the filtered check of this module.
pub fn check_certificate(
    mdp: &DetMdp,
    gamma: &BigRational,
    terminal: &TerminalValues,
    values: &[BigRational],
) -> Result<(), CertificateViolation> {
    if values.len() != mdp.n_states {
        return Err(CertificateViolation::WrongLength {
            expected: mdp.n_states,
            got: values.len(),
        });
    }
    for (s, vs) in values.iter().enumerate() {
        let mut best: Option<BigRational> = None;
        for a in 0..mdp.n_actions {
            let next_v = match mdp.next(s, a) {
                Next::State(t) => &values[t as usize],
                Next::Terminal(k) => terminal.get(k),
            };
            let q = mdp.reward_value(s, a) + gamma * next_v;
            if &q > vs {
                return Err(CertificateViolation::Improvable {
                    state: s,
                    action: a as u8,
                    gap: q - vs,
                });
            }
            if !matches!(&best, Some(b) if &q <= b) {
                best = Some(q);
            }
        }
        let best = best.unwrap_or_else(BigRational::zero);
        if &best < vs {
            return Err(CertificateViolation::Unattained {
                state: s,
                gap: vs - best,
            });
        }
    }
    Ok(())
}

/// Certified optimal values and the exact optimal action sets.
pub(crate) struct Certified {
    pub values: ExactValues,
    pub optimal: Vec<u8>,
}

/// Relative error bound of the `f64` filter, with a wide margin.
///
/// Each class value and reward is the nearest double to an exact rational (relative error
/// `2^-53`), `gamma` likewise, and the gap `V(s) - (r + gamma V')` takes three more roundings,
/// so the computed gap is within `6 * 2^-53 * (|V(s)| + |r| + |V'|)` of the exact one (plus
/// underflow, covered by `FILTER_ABS`). `2^-40` leaves a factor of over 1000 to spare.
const FILTER_REL: f64 = 1.0 / (1u64 << 40) as f64;
const FILTER_ABS: f64 = 1e-290;

/// Exact policy iteration from `policy` until the certificate holds.
///
/// `rf` holds the rewards rounded to nearest.
pub(crate) fn certify(
    mdp: &DetMdp,
    rf: &[f64],
    gamma: &BigRational,
    terminal: &TerminalValues,
    mut policy: Vec<u8>,
    stats: &mut SolveStats,
) -> Certified {
    let gf = to_f64(gamma);
    loop {
        let (values, mut ar) = evaluate_scaled(mdp, gamma, terminal, &policy);
        stats.exact_rounds += 1;
        stats.value_classes = values.n_classes();
        let mut memo: HashMap<(u32, u16, u32), Ordering, FxBuild> = HashMap::default();
        let mut optimal = vec![0u8; mdp.n_states];
        let mut switches = 0usize;
        let mut exact_comparisons = 0usize;
        for s in 0..mdp.n_states {
            let p = policy[s] as usize;
            let cs = values.class_of(s);
            let vs = values.class_value_f64(cs);
            let key_p = (mdp.reward_index(s, p), values.class_of_next(mdp.next(s, p)));
            let mut mask = 1u8 << p;
            let mut improve: Option<(f64, usize)> = None;
            for a in 0..mdp.n_actions {
                if a == p {
                    continue;
                }
                let (ra, nca) = (mdp.reward_index(s, a), values.class_of_next(mdp.next(s, a)));
                let (r, vn) = (rf[ra as usize], values.class_value_f64(nca));
                let q = r + gf * vn;
                let ord = if (ra, nca) == key_p {
                    Ordering::Equal
                } else {
                    let gap = q - vs;
                    let tol = FILTER_REL * (vs.abs() + r.abs() + vn.abs()) + FILTER_ABS;
                    if gap > tol {
                        Ordering::Greater
                    } else if gap < -tol {
                        Ordering::Less
                    } else {
                        exact_comparisons += 1;
                        *memo.entry((cs, ra, nca)).or_insert_with(|| {
                            let qx = ar.step(ra, values.scaled(nca));
                            ar.cmp(&qx, values.scaled(cs))
                        })
                    }
                };
                match ord {
                    Ordering::Equal => mask |= 1 << a,
                    Ordering::Greater => {
                        if !matches!(improve, Some((bq, _)) if q <= bq) {
                            improve = Some((q, a));
                        }
                    }
                    Ordering::Less => {}
                }
            }
            optimal[s] = mask;
            if let Some((_, a)) = improve {
                policy[s] = a as u8;
                switches += 1;
            }
        }
        stats.exact_comparisons = exact_comparisons;
        if switches == 0 {
            return Certified { values, optimal };
        }
        stats.improvements += switches;
    }
}
