//! The exact solves of a task's pair MDP under a per-pair reward table, and the chain
//! evaluation of a fixed policy.
//!
//! Both work on [`crate::mdp::pairs::Pairs`], a task's real (un-merged, recoloured)
//! state-action pairs, rather than on the abstract components that [`crate::solve`] takes:
//! [`per_pair`] solves each raw layout under its own rewards from a
//! [`crate::rewards::table::PairRewards`] (a user's table, a learned `D`) at a fixed discount,
//! [`per_pair::evaluate_finite`] within the step limit, and [`per_pair_gamma`] over every
//! discount in `(0, 1)`; [`chain`] evaluates a stochastic policy (the learner's own) within the
//! step limit from the exact initial distribution; [`rewarded`] is the one solve of a component
//! under given reward values that they and `verify` share. They sit above [`crate::mdp`],
//! [`crate::rewards`] and [`crate::solve`] (whose generic solvers they call) and below
//! [`crate::verify`] and [`crate::experiments`], so that `solve/` stays generic: it imports
//! only [`crate::rational`] and itself.
//!
//! Why "pairsolve", not "analysis": every entry point takes a task's `Pairs` and a reward per
//! pair; "analysis" would also describe `verify` and is already the name of the Python
//! bindings of `verify` and `claims` (`pyext::analysis`).

pub mod chain;
pub mod per_pair;
pub mod per_pair_gamma;
pub mod rewarded;
