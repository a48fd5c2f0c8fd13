//! # rewardbias
//!
//! Exact and empirical checks of how the reward function of adversarial imitation learning
//! (GAIL) biases the learned behaviour: survival bias (looping forever) and termination bias
//! (ending episodes early the wrong way), on five MiniGrid tasks.
//!
//! ## How the main types fit together
//! - [`envs`]: MiniGrid in Rust. An [`envs::EnvSpec`] (task + variant) and an
//!   [`envs::EnvState`] define an episode; [`envs::Env`] adds the reference RNG so that
//!   `reset(seed)` is bit-exact with the Python package. [`envs::initial_states`] enumerates the exact
//!   initial-state distribution.
//! - [`conform`]: replays the reference package's recorded traces and compares every field.
//! - [`mdp`]: every reachable state of a task, one [`mdp::Component`] per initial layout, and
//!   the exact shortest-path expert.
//! - [`rewards`]: the table of GAIL reward functions, each defined once from the
//!   discriminator logit, with oracle and imperfect-discriminator rewards.
//! - [`solve`]: certified optimal values of deterministic tabular MDP components
//!   (`f64` policy iteration, exact evaluation, exact certificate), outcomes over all optimal
//!   policies, discount thresholds, and Storm DRN export.
//! - [`pairsolve`]: a task's real state-action pairs solved under per-pair rewards (a user's
//!   table, a learned `D`), at one discount or over all of them, and a stochastic policy's
//!   exact outcome within the step limit (the chain evaluation).
//! - [`verify`]: the main job: per task and reward row, what an optimal agent does, with
//!   witnesses, bias thresholds and the paper's claims checked on the real MDPs.
//! - [`gail`]: linear PPO and GAIL (all reward rows, on-policy DAC) over sparse binary
//!   features.
//! - [`experiments`]: scenario files, the parallel resumable grid of GAIL runs
//!   (`reproduce`) and RESULTS.md with plots regenerated from its CSVs (`report`).
//!
//! ## Where the commands live
//! Each subcommand is in its owning module's `command` module: a clap `Args` (its doc
//! comments are the `--help`), `Args::options` (the raw flags checked once into the
//! module's validated options) and `run(args)`; e.g. [`verify::command`], whose `Args` the
//! Python package fills too. The flags several commands share are declared once beside
//! their concept: [`rational::GammaArg`], [`envs::args`], [`verify::ExpertArg`],
//! [`fsutil::MaybeOutput`], [`format::Format`]; their defaults without a command line come
//! from [`cliargs::defaults`]. [`cli`] only names the subcommands and dispatches.
#![warn(missing_docs)]

pub mod bench;
pub mod cli;
pub mod cliargs;
pub mod conform;
pub mod envs;
pub mod error;
pub mod experiments;
pub mod format;
pub mod fsutil;
pub mod gail;
pub mod mdp;
pub mod mdpfile;
pub mod pairsolve;
pub mod phase;
pub mod predict;
pub mod progress;
pub mod provenance;
pub mod rational;
pub mod rewards;
pub mod solve;
#[doc(hidden)]
pub mod testing;
pub mod verify;
