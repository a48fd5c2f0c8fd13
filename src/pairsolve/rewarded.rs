//! One component's transitions solved under given reward values: the solve and the outcome
//! analysis that `verify`'s rows, its equilibrium probes and [`super::per_pair`]'s exact path
//! all run, in one place.
//!
//! A [`DetMdp`] stores its rewards as indices into `reward_values`; a row (or a direction of
//! the equilibrium sweep) only changes those values, so the callers keep one shape per
//! component and solve a copy with the values replaced ([`solve_rewarded`]), or build the
//! problem themselves ([`solve_det`]).
//!
//! # Complexity
//! One O(n_states · n_actions) copy of the transitions for [`solve_rewarded`], then
//! [`crate::solve::solve`] and [`crate::solve::outcomes::analyse`].

use num_rational::BigRational;

use crate::rational::Gamma;
use crate::solve::{self, outcomes, DetMdp, Method, Solution, SolveError, TerminalValues};

/// A problem, its solution and what its optimal policies do.
pub struct Solved {
    /// The problem solved.
    pub det: DetMdp,
    /// The solver's answer.
    pub sol: Solution,
    /// The outcomes over all optimal policies.
    pub out: outcomes::Outcomes,
}

/// `det` solved at `gamma` with `method`, and its outcomes analysed.
///
/// # Errors
/// The solver's (an invalid MDP or gamma).
pub fn solve_det(
    det: DetMdp,
    gamma: &Gamma,
    terminal: &TerminalValues,
    method: Method,
) -> Result<Solved, SolveError> {
    let sol = solve::solve(&det, gamma, terminal, method)?;
    let out = outcomes::analyse(&det, &sol);
    Ok(Solved { det, sol, out })
}

/// `shape`'s transitions with `reward_values` in place of its own, solved as [`solve_det`].
///
/// # Errors
/// As [`solve_det`].
pub fn solve_rewarded(
    shape: &DetMdp,
    reward_values: Vec<BigRational>,
    gamma: &Gamma,
    terminal: &TerminalValues,
    method: Method,
) -> Result<Solved, SolveError> {
    let mut det = shape.clone();
    det.reward_values = reward_values;
    solve_det(det, gamma, terminal, method)
}
