//! `train`, `reproduce` and `report`: the learner and the experiment grid.

use std::path::PathBuf;

use crate::envs::args::Task;
use crate::error::Result;
use crate::experiments::train::{ConfigFlags, TrainFlags};
use crate::experiments::{self, ReproduceFlags};
use crate::rewards::RewardFn;

#[derive(clap::Args, Debug)]
#[command(group(clap::ArgGroup::new("objective").required(true).args(["reward", "env_reward"])))]
pub(super) struct TrainArgs {
    #[command(flatten)]
    task: Task,
    /// GAIL reward row: positive, negative, neutral, const-positive, const-negative, dac (the
    /// paper's -log(1-D) + absorbing), dac-logit (published DAC: the logit + absorbing),
    /// bounded-neutral, fairl.
    #[arg(long)]
    reward: Option<RewardFn>,
    /// Train PPO on the env's own reward instead (the sanity baseline).
    #[arg(long)]
    env_reward: bool,
    /// The run seed.
    #[arg(long)]
    seed: u64,
    /// Expert episodes used as demonstrations (GAIL rows).
    #[arg(long, default_value_t = 1000)]
    demo_episodes: usize,
    /// Evaluation sizes, comma separated (one evaluation each, from separate seeds).
    #[arg(long, value_delimiter = ',', default_value = "20,1000")]
    eval_episodes: Vec<usize>,
    #[command(flatten)]
    config: ConfigFlags,
    /// The output directory: curve.csv, timing.csv, eval.csv, checkpoints/, config.toml,
    /// done.json.
    #[arg(short, long)]
    output: PathBuf,
}

pub(super) fn train(a: TrainArgs) -> Result<()> {
    let spec = TrainFlags {
        env: a.task.env,
        variant: a.task.variant,
        reward: if a.env_reward { None } else { a.reward },
        seed: a.seed,
        demo_episodes: a.demo_episodes,
        eval_episodes: a.eval_episodes,
        config: a.config,
    }
    .resolve()?;
    for line in experiments::train::train(&spec, &a.output)? {
        eprintln!("{line}");
    }
    Ok(())
}

#[derive(clap::Args, Debug)]
#[command(after_help = experiments::scenario::HELP)]
pub(super) struct ReproduceArgs {
    #[command(flatten)]
    flags: ReproduceFlags,
    /// For tests of the plumbing only: a deterministic stand-in learner (learns nothing).
    #[arg(long, hide = true)]
    fake_runner: bool,
    /// With --fake-runner: sleep this many milliseconds before every update (tests kill a
    /// reproduce in the middle with it).
    #[arg(long, hide = true, requires = "fake_runner")]
    fake_delay_ms: Option<u64>,
}

pub(super) fn reproduce(a: ReproduceArgs) -> Result<()> {
    let opts = a.flags.resolve()?;
    let delay = a.fake_delay_ms.map(std::time::Duration::from_millis);
    let outcome = if a.fake_runner {
        crate::testing::fake_runner::reproduce(&opts, delay)?
    } else {
        experiments::reproduce(&opts)?
    };
    eprintln!("{}", outcome.describe(&opts));
    Ok(())
}

#[derive(clap::Args, Debug)]
pub(super) struct ReportArgs {
    /// The output directory of `rewardbias reproduce`.
    dir: PathBuf,
    /// The Markdown file: its generated section (between the markers) is replaced, the rest
    /// kept; created if missing.
    #[arg(short, long, default_value = "RESULTS.md")]
    output: PathBuf,
    /// The paper's Table 1 (a data file citing its source).
    #[arg(long, default_value = "scenarios/paper_table1.csv")]
    paper: PathBuf,
    /// Write committed results even from a binary built from a modified tree (for
    /// experiments: the section then names a `-dirty` commit).
    #[arg(long)]
    allow_dirty: bool,
}

pub(super) fn report(a: ReportArgs) -> Result<()> {
    let (dir, output, paper, allow_dirty) = (a.dir, a.output, a.paper, a.allow_dirty);
    let out = experiments::report(&experiments::ReportOptions {
        dir,
        output,
        paper,
        allow_dirty,
    })?;
    eprintln!("{}", out.describe());
    Ok(())
}
