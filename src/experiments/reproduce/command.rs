//! `rewardbias reproduce`: its flags as typed ([`Args`], clap; the doc comments are its
//! `--help`), checked once into the validated [`Options`] ([`Args::options`]), and the command
//! ([`run`]).

use std::path::PathBuf;

use super::Options;
use crate::error::{Error, Result};

/// `reproduce`'s flags as typed.
#[derive(clap::Args, Clone, Debug)]
#[command(after_help = super::super::scenario::HELP)]
pub struct Args {
    /// The scenario file (TOML).
    pub scenario: PathBuf,
    /// The output directory.
    #[arg(short, long)]
    pub output: PathBuf,
    /// Runs trained at the same time (default: the number of cores); results do not depend on it.
    #[arg(short, long)]
    pub jobs: Option<usize>,
    /// Threads inside each run (default: cores / jobs, at least 1); results do not depend on it.
    #[arg(long)]
    pub threads_per_run: Option<usize>,
    /// Take only the i-th of n interleaved parts of the grid (run k belongs to part k mod n + 1);
    /// `slurm`: i and n from the Slurm array task's SLURM_ARRAY_TASK_* variables.
    #[arg(long, default_value = "1/1")]
    pub shard: String,
    /// Keep the finished runs in the output directory, redo interrupted ones, run the rest.
    #[arg(long)]
    pub resume: bool,
    /// Use an output directory that holds a different scenario: adopt the new one there,
    /// keeping the runs whose settings did not change (implies --resume).
    #[arg(long)]
    pub force: bool,
    /// For tests of the plumbing only: a deterministic stand-in learner (learns nothing).
    #[arg(long, hide = true)]
    pub fake_runner: bool,
    /// With --fake-runner: sleep this many milliseconds before every update (tests kill a
    /// reproduce in the middle with it).
    #[arg(long, hide = true, requires = "fake_runner")]
    pub fake_delay_ms: Option<u64>,
}

impl Args {
    /// The options: `jobs` defaults to the number of cores and `threads_per_run` to
    /// cores / jobs (at least 1); `shard` is `i/n` or `slurm`. The stand-in learner's flags
    /// are read by [`run`], not kept.
    ///
    /// # Errors
    /// A malformed `--shard`; `--jobs` or `--threads-per-run` 0.
    pub fn options(self) -> Result<Options> {
        let shard = super::super::slurm::parse_shard_arg(&self.shard).map_err(Error::Usage)?;
        let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
        if self.jobs == Some(0) || self.threads_per_run == Some(0) {
            return Err(Error::Usage(
                "--jobs and --threads-per-run must be at least 1, e.g. --jobs 2".into(),
            ));
        }
        let jobs = self.jobs.unwrap_or(cores);
        Ok(Options {
            scenario: self.scenario,
            out: self.output,
            jobs,
            threads_per_run: self.threads_per_run.unwrap_or((cores / jobs).max(1)),
            shard,
            resume: self.resume || self.force,
            force: self.force,
            progress: true,
        })
    }
}

/// `rewardbias reproduce`: the scenario's runs (with the real learner, or the stand-in one of
/// `--fake-runner`), then the summary line on stderr.
///
/// # Errors
/// As [`Args::options`] and [`super::reproduce`].
pub fn run(args: Args) -> Result<()> {
    let fake = args.fake_runner;
    let delay = args.fake_delay_ms.map(std::time::Duration::from_millis);
    let opts = args.options()?;
    let outcome = if fake {
        crate::testing::fake_runner::reproduce(&opts, delay)?
    } else {
        super::reproduce(&opts)?
    };
    eprintln!("{}", outcome.describe(&opts));
    Ok(())
}
