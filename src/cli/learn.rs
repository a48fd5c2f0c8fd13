//! `train`, `reproduce`, `diagnose` and `report`: the learner and the experiment grid.

use std::path::PathBuf;

use clap::parser::ValueSource;
use clap::ArgMatches;

use super::common::{parse_reward, MaybeOutput, Task};
use crate::error::Result;
use crate::experiments::{self, train::TrainFlags, ReproduceOptions};
use crate::rewards::RewardFn;

#[derive(clap::Args, Debug)]
#[command(group(clap::ArgGroup::new("objective").required(true).args(["reward", "env_reward"])))]
pub(super) struct TrainArgs {
    #[command(flatten)]
    task: Task,
    /// GAIL reward row: positive, negative, neutral, const-positive, const-negative, dac (the
    /// paper's -log(1-D) + absorbing), dac-logit (published DAC: the logit + absorbing),
    /// bounded-neutral, fairl.
    #[arg(long, value_parser = parse_reward)]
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
    config: crate::gail::GailConfig,
    /// The output directory: curve.csv, timing.csv, eval.csv, checkpoints/, config.toml,
    /// done.json.
    #[arg(short, long)]
    output: PathBuf,
}

/// Runs `train`; `m` are its matches, the same parse that produced `a`, which say whether
/// `--frames` and `--num-steps` were typed (the paper's per-task budget applies otherwise).
pub(super) fn train(a: TrainArgs, m: Option<&ArgMatches>) -> Result<()> {
    let typed = |id: &str| {
        m.and_then(|m| m.value_source(id))
            .is_some_and(|s| s != ValueSource::DefaultValue)
    };
    let spec = TrainFlags {
        env: a.task.env,
        variant: a.task.variant.into(),
        reward: if a.env_reward { None } else { a.reward },
        seed: a.seed,
        demo_episodes: a.demo_episodes,
        eval_episodes: a.eval_episodes,
        config: a.config,
        frames_given: typed("frames"),
        num_steps_given: typed("num_steps"),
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
    /// The scenario file (TOML).
    scenario: PathBuf,
    /// The output directory.
    #[arg(short, long)]
    output: PathBuf,
    /// Runs trained at the same time (default: the number of cores); results do not depend on it.
    #[arg(short, long)]
    jobs: Option<usize>,
    /// Threads inside each run (default: cores / jobs, at least 1); results do not depend on it.
    #[arg(long)]
    threads_per_run: Option<usize>,
    /// Take only the i-th of n interleaved parts of the grid (run k belongs to part k mod n + 1);
    /// `slurm`: i and n from the Slurm array task's SLURM_ARRAY_TASK_* variables.
    #[arg(long, default_value = "1/1")]
    shard: String,
    /// Keep the finished runs in the output directory, redo interrupted ones, run the rest.
    #[arg(long)]
    resume: bool,
    /// Use an output directory that holds a different scenario: adopt the new one there,
    /// keeping the runs whose settings did not change (implies --resume).
    #[arg(long)]
    force: bool,
    /// For tests of the plumbing only: a deterministic stand-in learner (learns nothing).
    #[arg(long, hide = true)]
    fake_runner: bool,
    /// With --fake-runner: sleep this many milliseconds before every update (tests kill a
    /// reproduce in the middle with it).
    #[arg(long, hide = true, requires = "fake_runner")]
    fake_delay_ms: Option<u64>,
}

pub(super) fn reproduce(a: ReproduceArgs) -> Result<()> {
    let opts = ReproduceOptions::from_flags(
        a.scenario,
        a.output,
        (a.jobs, a.threads_per_run),
        &a.shard,
        a.resume,
        a.force,
    )?;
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
}

pub(super) fn report(a: ReportArgs) -> Result<()> {
    let (dir, output, paper) = (a.dir, a.output, a.paper);
    let out = experiments::report(&experiments::ReportOptions { dir, output, paper })?;
    eprintln!("{}", out.describe());
    Ok(())
}

#[derive(clap::ValueEnum, Clone, Copy, Debug)]
enum DiagnoseFormat {
    Table,
    Csv,
    Json,
}

#[derive(clap::Args, Debug)]
pub(super) struct DiagnoseArgs {
    /// Run directories (`train -o DIR`, `runs/<env>/<row>/seed<S>` of a reproduce output) or
    /// whole reproduce output directories.
    #[arg(required = true)]
    dirs: Vec<PathBuf>,
    /// Output format.
    #[arg(long, value_enum, default_value = "table")]
    format: DiagnoseFormat,
    #[command(flatten)]
    out: MaybeOutput,
    /// No-op, kept for compatibility: `optimum_episode` is always computed.
    #[arg(long, hide = true)]
    episode: bool,
}

pub(super) fn diagnose(a: DiagnoseArgs) -> Result<()> {
    use experiments::diagnose;
    if let Some(o) = &a.out.output {
        crate::fsutil::check_writable(o)?;
    }
    let bar = crate::progress::bar(
        diagnose::count_checkpoints(&a.dirs),
        "diagnose [{bar:30}] {pos}/{len} checkpoints, ETA {eta}",
    );
    let _ = a.episode;
    let d = diagnose::diagnose(&a.dirs, &|n| bar.inc(n));
    bar.finish_and_clear();
    let format = match a.format {
        DiagnoseFormat::Table => diagnose::Format::Table,
        DiagnoseFormat::Csv => diagnose::Format::Csv,
        DiagnoseFormat::Json => diagnose::Format::Json,
    };
    let text = diagnose::render(&d?, format);
    crate::fsutil::write_or_print(a.out.output.as_deref(), text.as_bytes())
}
