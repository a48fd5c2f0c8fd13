//! # rewardbias
//!
//! Exact and empirical checks of how the reward function of adversarial imitation learning
//! (GAIL) biases the learned behaviour: survival bias (looping forever) and termination bias
//! (ending episodes early the wrong way), on five MiniGrid tasks.
//!
//! ## How the main types fit together
//! - [`envs`]: MiniGrid in Rust. An [`envs::EnvSpec`] (task + variant) and an
//!   [`envs::EnvState`] define an episode; [`envs::Env`] adds the reference RNG so that
//!   `reset(seed)` is bit-exact with the Python package. [`envs::support`] enumerates the exact
//!   initial-state distribution.
//! - [`conform`]: replays the reference package's recorded traces and compares every field.

pub mod bench;
pub mod cli;
pub mod conform;
pub mod envs;
pub mod error;
pub mod mdp;
