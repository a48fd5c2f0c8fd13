//! The command line: the subcommands, and for each the translation of its raw arguments
//! into validated library options, once, then one library call; output formats are the
//! library's. Where the library has a command's flags as a type (`verify`, `diagnose`,
//! `reproduce`, `train`'s hyperparameters), clap parses into that type and its doc comments
//! are the `--help`.
//!
//! - [`analysis`]: `claims`, `export` (the exact analysis; `verify`'s flags are
//!   [`verify::flags::Flags`]).
//! - [`envs`]: `conform`, `states`, `render`, `bench`, `demos` (the environments).
//! - [`learn`]: `train`, `reproduce`, `report` (the learner and the experiment grid;
//!   `diagnose`'s flags are [`experiments::diagnose::DiagnoseOptions`]).

mod analysis;
mod common;
mod envs;
mod learn;

use std::ffi::OsString;

use clap::{Parser, Subcommand};

use crate::error::Result;
use crate::experiments::{self, diagnose::DiagnoseOptions};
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
    Verify(verify::flags::Flags),
    /// The reward-bias phase diagram: success of the optimum over gamma x the direction of a
    /// two-valued reward (p on the support, q elsewhere), exact along grid lines.
    Phase(crate::phase::command::Args),
    /// Check the paper's theoretical claims on the real MDPs (confirmed / refuted with a witness).
    Claims(analysis::ClaimsArgs),
    /// Export a task's MDP with exact rewards for an independent model checker (Storm DRN).
    Export(analysis::ExportArgs),
    /// Replay conformance traces (reference package or the authors' fork) and compare every field.
    Conform(envs::ConformArgs),
    /// List the exact initial-state distribution of an env (one state a line).
    States(envs::StatesArgs),
    /// Draw an env's layout after reset(seed): the reference's ASCII letters, or a PNG
    /// (minigrid's frame, pixel for pixel) or SVG picture.
    Render(envs::RenderArgs),
    /// Draw each witness of a `verify --format json` report as SVG: the start, the path, the
    /// loop's cycle highlighted, the expert's path beside it.
    Witness(envs::WitnessArgs),
    /// Measure single-threaded env throughput (steps/s, resets/s).
    Bench(envs::BenchArgs),
    /// Write expert demonstrations (the exact shortest-path planner) as JSON Lines.
    Demos(envs::DemosArgs),
    /// Train one run (linear PPO on a GAIL reward or on the env reward) and evaluate it.
    Train(learn::TrainArgs),
    /// Run every training run of a scenario (reward rows x envs x seeds): parallel, atomic
    /// per run, resumable, shardable.
    Reproduce(learn::ReproduceArgs),
    /// Solve each task exactly under the discriminator each run learned, checkpoint by
    /// checkpoint (infinite horizon and within the episode's step limit), and attribute the
    /// run's outcome (biased, optimisation, not-converged, ok).
    Diagnose(DiagnoseOptions),
    /// A learned run's greedy path from each witness's start of a `verify --format json`
    /// report, as a report `witness` draws.
    LearnedWitness(experiments::diagnose::pictures::Args),
    /// Regenerate RESULTS.md's generated section and the SVG learning curves from a
    /// reproduce directory's files.
    Report(learn::ReportArgs),
    /// The GAIL game played exactly on each task's MDP: predicted success before training.
    Predict(crate::predict::PredictOptions),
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
        Command::Verify(a) => a.print(),
        Command::Phase(a) => crate::phase::command::run(a),
        Command::Claims(a) => analysis::claims(a),
        Command::Export(a) => analysis::export(a),
        Command::Conform(a) => envs::conform(a),
        Command::States(a) => envs::states(a),
        Command::Render(a) => envs::render(a),
        Command::Witness(a) => envs::witness(a),
        Command::Bench(a) => envs::bench(a),
        Command::Demos(a) => envs::demos(a),
        Command::Train(a) => learn::train(a),
        Command::Reproduce(a) => learn::reproduce(a),
        Command::Report(a) => learn::report(a),
        Command::Diagnose(a) => experiments::diagnose::run(&a),
        Command::LearnedWitness(a) => experiments::diagnose::pictures::run(a),
        Command::Predict(a) => crate::predict::run(&a),
    }
}
