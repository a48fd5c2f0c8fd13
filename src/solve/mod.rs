//! Certified optimal values of deterministic tabular MDP components.
//!
//! # Brief overview
//! The analysis builder turns each initial layout of a MiniGrid task into a [`DetMdp`]:
//! `n_states x n_actions` deterministic transitions ([`Next`]), each carrying one of a few exact
//! rational rewards, and leading either to another state or to a classified terminal
//! ([`TerminalKind`]). [`solve`] finds the optimal discounted values of every state:
//!
//! 1. [`float_pi`]: `f64` policy iteration proposes a candidate policy;
//! 2. [`exact_eval`]: exact `BigRational` evaluation of that policy (a path plus a cycle sum,
//!    since transitions are deterministic), with equal-valued states shared;
//! 3. [`certificate`]: an exact check that no action improves any state, with exact policy
//!    improvement and re-evaluation wherever one does, until the check passes.
//!
//! The result is a [`Solution`] whose [`Guarantee`] says what was proved. Where only the
//! optimal action sets are needed, [`bounded_cert`] proves them for a float candidate without
//! exact values when every state has one clearly optimal action (per-pair rewards). [`outcomes`] then
//! says what optimal agents do (terminate how, or loop forever), over *all* optimal policies,
//! and [`thresholds`] finds the discount factors where that changes on a grid.
//!
//! Exact parametric analyses, complete by construction: [`parametric`] finds every discount
//! factor in `(0, 1)` where the optimal policy set changes, as roots of integer polynomials
//! ([`poly`]), with the Blackwell-optimal set above the last one; [`step_fn`] turns them into
//! success as a step function of gamma and sums it over components; [`absorbing_window`]
//! does the same in DAC's absorbing reward at a fixed gamma (rational breakpoints); and
//! [`finite_exact`] is exact finite-horizon backward induction. [`drn`] writes the model
//! in Storm's DRN format so an independent checker can confirm the values. The solves of a
//! task's real pairs under per-pair rewards, and the chain evaluation of a fixed policy, are
//! [`crate::pairsolve`]'s: this module imports only [`crate::rational`] and itself.
//!
//! Vocabulary follows Storm: a *method* ([`Method`]) produces values with a *guarantee*
//! ([`Guarantee`]); a failed check is a small error carrying its counterexample
//! ([`CertificateViolation`]).

pub mod absorbing_window;
pub mod bounded_cert;
pub mod certificate;
pub mod drn;
pub mod exact_eval;
pub mod finite_exact;
pub mod float_pi;
mod germ_pi;
pub mod outcomes;
pub mod parametric;
pub mod policy_graph;
pub mod poly;
pub mod sparse_exact;
pub mod sparse_modular;
pub mod step_fn;
pub mod stochastic;
pub mod thresholds;

use num_rational::BigRational;

use crate::rational::to_f64;
pub use crate::rational::Gamma;
use num_traits::{One, Zero};
use rayon::prelude::*;

pub use certificate::{check_certificate, CertificateViolation};
pub use exact_eval::ExactValues;
pub use outcomes::{analyse, trajectory, trajectory_return, End, Outcome, Outcomes, Trajectory};
pub use thresholds::{
    find_changes, find_thresholds, golden_threshold, ChangePoint, ThresholdConfig,
};

pub use crate::rational::Guarantee;

/// How [`solve`] computes the values.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Method {
    /// `f64` policy iteration for a candidate, then exact evaluation, exact certificate and
    /// exact policy improvement until certified. Result: [`Guarantee::Exact`].
    ExactPolicyCertificate,
    /// `f64` policy iteration only, for speed comparisons. Result: [`Guarantee::Float`].
    FloatPolicyIteration,
}

/// Where a transition leads.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Next {
    /// Another non-terminal state of the same component.
    State(u32),
    /// The episode ends; the transition's reward is collected, then the terminal value.
    Terminal(TerminalKind),
}

/// How an episode ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum TerminalKind {
    /// The environment paid a positive reward.
    Success,
    /// Any other real termination (lava, wrong door, wrong `done`).
    Failure,
    /// Truncation at `max_steps` (only in finite-horizon encodings).
    Timeout,
}

impl TerminalKind {
    /// All kinds, in the order of their class ids in [`ExactValues`].
    pub const ALL: [TerminalKind; 3] = [
        TerminalKind::Success,
        TerminalKind::Failure,
        TerminalKind::Timeout,
    ];

    /// Index 0, 1, 2 in [`TerminalKind::ALL`].
    pub fn index(self) -> usize {
        self as usize
    }

    /// Lower-case name (`success`, `failure`, `timeout`).
    pub fn name(self) -> &'static str {
        match self {
            TerminalKind::Success => "success",
            TerminalKind::Failure => "failure",
            TerminalKind::Timeout => "timeout",
        }
    }
}

/// The value of being in a terminal, per kind (0 normally).
///
/// The solver discounts it like any successor: a transition into terminal `k` is worth
/// `r + gamma * values[k]`. For DAC, whose learned absorbing state pays `r_abs` at every step
/// after the terminal transition, the terminal's value is `r_abs / (1 - gamma)`
/// ([`TerminalValues::absorbing`]); the transition then collects `gamma * r_abs / (1 - gamma)`,
/// the discounted value of staying in the absorbing state forever.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct TerminalValues {
    /// Indexed by [`TerminalKind::index`].
    pub values: [BigRational; 3],
}

impl TerminalValues {
    /// Every terminal worth 0.
    pub fn zero() -> Self {
        Self::uniform(BigRational::zero())
    }

    /// Every terminal worth `v`.
    pub fn uniform(v: BigRational) -> Self {
        TerminalValues {
            values: [v.clone(), v.clone(), v],
        }
    }

    /// The value `r / (1 - gamma)` of an absorbing state paying `r` per step, for every kind
    /// (DAC's learned absorbing state cannot tell terminals apart). Matches the DRN export,
    /// where each terminal's self-loop pays `r`.
    pub fn absorbing(gamma: &BigRational, r: &BigRational) -> Self {
        Self::uniform(r / (BigRational::one() - gamma))
    }

    /// The value of terminal `kind`.
    pub fn get(&self, kind: TerminalKind) -> &BigRational {
        &self.values[kind.index()]
    }
}

/// A deterministic tabular MDP component.
///
/// States are `0..n_states`; `(s, a)` pairs are stored row-major at `s * n_actions + a`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct DetMdp {
    /// Number of non-terminal states.
    pub n_states: usize,
    /// Actions per state (7 for MiniGrid), at most 8 so action sets fit a `u8` bitmask.
    pub n_actions: usize,
    /// Successor of each `(s, a)`, length `n_states * n_actions`.
    pub next: Vec<Next>,
    /// Reward of each `(s, a)` as an index into `reward_values`.
    pub reward: Vec<u16>,
    /// The distinct rewards, exact.
    pub reward_values: Vec<BigRational>,
    /// Bitmask of expert actions per state (for reporting and as the starting policy).
    pub expert: Vec<u8>,
}

/// A malformed [`DetMdp`], naming the offending entry.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum MdpError {
    /// `n_actions` is 0 or above 8.
    #[error("n_actions = {0} must be between 1 and 8 (actions are a u8 bitmask)")]
    BadActionCount(usize),
    /// A table has the wrong length.
    #[error("table `{table}` has length {len}, expected {expected}")]
    BadLength {
        /// Which field.
        table: &'static str,
        /// Its length.
        len: usize,
        /// The length it should have.
        expected: usize,
    },
    /// A transition leads outside `0..n_states`.
    #[error("state {state} action {action} leads to state {target}, but there are only {n_states} states")]
    BadSuccessor {
        /// Source state.
        state: usize,
        /// Action.
        action: usize,
        /// The out-of-range successor.
        target: u32,
        /// Number of states.
        n_states: usize,
    },
    /// A reward index outside `reward_values`.
    #[error(
        "state {state} action {action} has reward index {index}, but only {n_values} reward values"
    )]
    BadReward {
        /// Source state.
        state: usize,
        /// Action.
        action: usize,
        /// The out-of-range index.
        index: u16,
        /// Number of reward values.
        n_values: usize,
    },
}

/// Why [`solve`] refused to run.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum SolveError {
    /// The MDP is malformed.
    #[error(transparent)]
    Mdp(#[from] MdpError),
}

impl DetMdp {
    /// Successor of `(s, a)`.
    #[inline]
    pub fn next(&self, s: usize, a: usize) -> Next {
        self.next[s * self.n_actions + a]
    }

    /// Reward index of `(s, a)`.
    #[inline]
    pub fn reward_index(&self, s: usize, a: usize) -> u16 {
        self.reward[s * self.n_actions + a]
    }

    /// Exact reward of `(s, a)`.
    pub fn reward_value(&self, s: usize, a: usize) -> &BigRational {
        &self.reward_values[self.reward_index(s, a) as usize]
    }

    /// Checks every length and index, so the solvers can index without further checks.
    ///
    /// # Complexity
    /// O(n_states * n_actions) time, O(1) space.
    pub fn validate(&self) -> Result<(), MdpError> {
        if self.n_actions == 0 || self.n_actions > 8 {
            return Err(MdpError::BadActionCount(self.n_actions));
        }
        let pairs = self.n_states * self.n_actions;
        for (table, len, expected) in [
            ("next", self.next.len(), pairs),
            ("reward", self.reward.len(), pairs),
            ("expert", self.expert.len(), self.n_states),
        ] {
            if len != expected {
                return Err(MdpError::BadLength {
                    table,
                    len,
                    expected,
                });
            }
        }
        for (i, (n, &r)) in self.next.iter().zip(&self.reward).enumerate() {
            let (state, action) = (i / self.n_actions, i % self.n_actions);
            if let Next::State(t) = *n {
                if t as usize >= self.n_states {
                    return Err(MdpError::BadSuccessor {
                        state,
                        action,
                        target: t,
                        n_states: self.n_states,
                    });
                }
            }
            if r as usize >= self.reward_values.len() {
                return Err(MdpError::BadReward {
                    state,
                    action,
                    index: r,
                    n_values: self.reward_values.len(),
                });
            }
        }
        Ok(())
    }

    /// The starting policy of the solvers: the lowest expert action, or action 0.
    pub(crate) fn expert_policy(&self) -> Vec<u8> {
        self.expert
            .iter()
            .map(|&m| if m == 0 { 0 } else { m.trailing_zeros() as u8 })
            .collect()
    }
}

/// Counters of one [`solve`] run.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct SolveStats {
    /// Rounds of `f64` policy iteration (each: one path+cycle evaluation, one greedy sweep).
    pub float_rounds: usize,
    /// Rounds of exact evaluation + certificate check (1 if the float candidate was optimal).
    pub exact_rounds: usize,
    /// State-action switches made by exact policy improvement.
    pub improvements: usize,
    /// Distinct exact values computed in the last exact round (states share equal values).
    pub value_classes: usize,
    /// `(s, a)` pairs whose comparison needed exact arithmetic (near-ties), last round.
    pub exact_comparisons: usize,
}

/// The optimal values and optimal actions of one component.
#[derive(Clone, Debug, PartialEq)]
pub struct Solution {
    /// What the values and action sets are known to be.
    pub guarantee: Guarantee,
    /// Exact optimal values (present when `guarantee` is [`Guarantee::Exact`]).
    pub exact: Option<ExactValues>,
    /// `f64` values (for [`Guarantee::Exact`], the exact values rounded to nearest).
    pub values_f64: Vec<f64>,
    /// Bitmask of every optimal action per state: exactly optimal for [`Guarantee::Exact`];
    /// within a small float tolerance of the best for [`Guarantee::Float`].
    pub optimal: Vec<u8>,
    /// The canonical optimal policy: the lowest-index action of `optimal`.
    pub policy: Vec<u8>,
    /// Counters.
    pub stats: SolveStats,
}

impl Solution {
    /// The exact value of state `s`, if certified.
    pub fn value(&self, s: usize) -> Option<BigRational> {
        self.exact.as_ref().map(|e| e.get(s))
    }
}

/// Optimal discounted values of `mdp` at discount `gamma`.
///
/// # Arguments
/// * `gamma`: the discount factor, checked to lie in `(0, 1)` when the [`Gamma`] was made.
/// * `terminal`: the value of each terminal kind (see [`TerminalValues`]).
/// * `method`: [`Method::ExactPolicyCertificate`] for certified values,
///   [`Method::FloatPolicyIteration`] for a fast float answer.
///
/// # Returns
/// `Ok(Solution)`; for the exact method its values satisfy the Bellman optimality equation
/// exactly (checked), so they are *the* optimal values and `optimal` is exactly the set of
/// optimal actions.
///
/// # Errors
/// [`SolveError::Mdp`] for a malformed MDP.
///
/// # Complexity
/// Each float round and each exact round costs O(n_states * n_actions) hash and `f64`
/// operations; exact `BigRational` arithmetic is spent only once per distinct value class and
/// once per distinct near-tie comparison. Auxiliary space O(n_states * n_actions).
///
/// # Example
/// A corridor `0 -> 1 -> goal` where action 0 moves on (reward 1) and action 1 stays (reward 0):
/// ```
/// use rewardbias::rational::{q, Gamma};
/// use rewardbias::solve::*;
/// let mdp = DetMdp {
///     n_states: 2,
///     n_actions: 2,
///     next: vec![Next::State(1), Next::State(0), Next::Terminal(TerminalKind::Success), Next::State(1)],
///     reward: vec![1, 0, 1, 0],
///     reward_values: vec![q(0, 1), q(1, 1)],
///     expert: vec![1, 1],
/// };
/// let half = Gamma::new(q(1, 2)).unwrap();
/// let sol = solve(&mdp, &half, &TerminalValues::zero(), Method::ExactPolicyCertificate).unwrap();
/// assert_eq!(sol.value(0), Some(q(3, 2))); // 1 + 1/2 * 1
/// assert_eq!(sol.policy, vec![0, 0]);
/// ```
pub fn solve(
    mdp: &DetMdp,
    gamma: &Gamma,
    terminal: &TerminalValues,
    method: Method,
) -> Result<Solution, SolveError> {
    mdp.validate()?;
    let gamma_f = to_f64(gamma);
    let term_f: [f64; 3] = std::array::from_fn(|i| to_f64(&terminal.values[i]));
    let rf = float_pi::reward_f64(mdp);
    let fp = float_pi::policy_iteration_with(mdp, &rf, gamma_f, &term_f, mdp.expert_policy());
    let mut stats = SolveStats {
        float_rounds: fp.rounds,
        ..SolveStats::default()
    };
    match method {
        Method::FloatPolicyIteration => {
            let optimal = float_pi::near_optimal_actions(mdp, gamma_f, &term_f, &fp.values);
            Ok(Solution {
                guarantee: Guarantee::Float,
                exact: None,
                values_f64: fp.values,
                policy: lowest_actions(&optimal),
                optimal,
                stats,
            })
        }
        Method::ExactPolicyCertificate => {
            let cert = certificate::certify(mdp, &rf, gamma, terminal, fp.policy, &mut stats);
            let values_f64 = (0..mdp.n_states).map(|s| cert.values.get_f64(s)).collect();
            Ok(Solution {
                guarantee: Guarantee::Exact,
                exact: Some(cert.values),
                values_f64,
                policy: lowest_actions(&cert.optimal),
                optimal: cert.optimal,
                stats,
            })
        }
    }
}

/// [`solve`] over many components in parallel (rayon); results in input order.
///
/// The result does not depend on the number of threads: components are independent and each
/// is solved sequentially and deterministically.
pub fn solve_many(
    mdps: &[DetMdp],
    gamma: &Gamma,
    terminal: &TerminalValues,
    method: Method,
) -> Vec<Result<Solution, SolveError>> {
    mdps.par_iter()
        .map(|m| solve(m, gamma, terminal, method))
        .collect()
}

fn lowest_actions(optimal: &[u8]) -> Vec<u8> {
    optimal
        .iter()
        .map(|&m| {
            debug_assert!(m != 0, "every state has an optimal action");
            m.trailing_zeros() as u8
        })
        .collect()
}
