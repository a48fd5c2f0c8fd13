//! rewardbias: exact and empirical checks of how GAIL's reward function biases imitation
//! learning on MiniGrid.
//!
//! * [`rewards`]: the table of GAIL reward functions, each defined once from the
//!   discriminator logit, with oracle and imperfect-discriminator rewards.
//! * [`solve`]: certified optimal values of deterministic tabular MDP components
//!   (`f64` policy iteration, exact evaluation, exact certificate), outcomes over all optimal
//!   policies, discount thresholds, and Storm DRN export.
#![warn(missing_docs)]

pub mod rewards;
pub mod solve;
