//! The command line: the subcommands, each dispatched to its module's `command`, where its
//! flags (`Args`, clap; the doc comments are its `--help`), their checks into validated
//! options and `run(args)` live. This module only names the subcommands and dispatches.

use std::ffi::OsString;

use clap::{Parser, Subcommand};

use crate::error::Result;
use crate::experiments;
use crate::verify;

/// Exact and empirical checks of reward bias in adversarial imitation learning (GAIL).
#[derive(Parser, Debug)]
#[command(name = "rewardbias", version, about, long_about = None)]
pub struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Certified exact analysis: what an optimal agent does under each GAIL reward.
    Verify(verify::command::Args),
    /// The reward-bias phase diagram: success of the optimum over gamma x the direction of a
    /// two-valued reward (p on the support, q elsewhere), exact along grid lines.
    Phase(crate::phase::command::Args),
    /// Check the paper's theoretical claims on the real MDPs (confirmed / refuted with a witness).
    Claims(verify::claims::command::Args),
    /// Export a task's MDP with exact rewards for an independent model checker (Storm DRN).
    Export(verify::export::command::Args),
    /// Replay conformance traces (reference package or the authors' fork) and compare every field.
    Conform(crate::conform::command::Args),
    /// List the exact initial-state distribution of an env (one state a line).
    States(crate::mdpfile::command::Args),
    /// Draw an env's layout after reset(seed): the reference's ASCII letters, or a PNG
    /// (minigrid's frame, pixel for pixel) or SVG picture.
    Render(crate::envs::render::command::Args),
    /// Draw each witness of a `verify --format json` report as SVG: the start, the path, the
    /// loop's cycle highlighted, the expert's path beside it.
    Witness(crate::envs::pixels::witness::command::Args),
    /// Measure single-threaded env throughput (steps/s, resets/s).
    Bench(crate::bench::command::Args),
    /// Write expert demonstrations (the exact shortest-path planner) as JSON Lines.
    Demos(crate::gail::minigrid::demos::command::Args),
    /// Train one run (linear PPO on a GAIL reward or on the env reward) and evaluate it.
    Train(experiments::train::command::Args),
    /// Run every training run of a scenario (reward rows x envs x seeds): parallel, atomic
    /// per run, resumable, shardable.
    Reproduce(experiments::reproduce::command::Args),
    /// Solve each task exactly under the discriminator each run learned, checkpoint by
    /// checkpoint (infinite horizon and within the episode's step limit), and attribute the
    /// run's outcome (biased, optimisation, not-converged, ok).
    Diagnose(experiments::diagnose::command::Args),
    /// A learned run's greedy path from each witness's start of a `verify --format json`
    /// report, as a report `witness` draws.
    LearnedWitness(experiments::diagnose::pictures::Args),
    /// Regenerate RESULTS.md's generated section and the SVG learning curves from a
    /// reproduce directory's files.
    Report(experiments::report::command::Args),
    /// The GAIL game played exactly on each task's MDP: predicted success before training.
    Predict(crate::predict::command::Args),
}

/// Parses `args` (the program name first, as in `std::env::args_os()`) and runs the command.
/// `--help`, `--version` and malformed arguments print clap's message and exit, as clap does.
pub fn run<I, T>(args: I) -> Result<()>
where
    I: IntoIterator<Item = T>,
    T: Into<OsString> + Clone,
{
    match Cli::try_parse_from(args)
        .unwrap_or_else(|e| e.exit())
        .command
    {
        Command::Verify(a) => verify::command::run(a),
        Command::Phase(a) => crate::phase::command::run(a),
        Command::Claims(a) => verify::claims::command::run(a),
        Command::Export(a) => verify::export::command::run(a),
        Command::Conform(a) => crate::conform::command::run(a),
        Command::States(a) => crate::mdpfile::command::run(a),
        Command::Render(a) => crate::envs::render::command::run(a),
        Command::Witness(a) => crate::envs::pixels::witness::command::run(a),
        Command::Bench(a) => crate::bench::command::run(a),
        Command::Demos(a) => crate::gail::minigrid::demos::command::run(a),
        Command::Train(a) => experiments::train::command::run(a),
        Command::Reproduce(a) => experiments::reproduce::command::run(a),
        Command::Report(a) => experiments::report::command::run(a),
        Command::Diagnose(a) => experiments::diagnose::command::run(a),
        Command::LearnedWitness(a) => experiments::diagnose::pictures::run(a),
        Command::Predict(a) => crate::predict::command::run(a),
    }
}
