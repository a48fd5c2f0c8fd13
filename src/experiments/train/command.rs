//! `rewardbias train`: its flags as typed ([`Args`], clap; the doc comments are its `--help`),
//! checked once into the validated [`Options`] ([`Args::options`]: the paper's per-task budget
//! applied to the flags the user did not type, then every check), and the command ([`run`]).

use std::path::PathBuf;

use clap::FromArgMatches;

use super::Options;
use crate::envs::args::Task;
use crate::error::{Error, Result};
use crate::gail::minigrid::{self, RunSpec};
use crate::gail::GailConfig;
use crate::rewards::RewardFn;

/// `train`'s flags as typed.
#[derive(clap::Args, Debug)]
#[command(group(clap::ArgGroup::new("objective").required(true).args(["reward", "env_reward"])))]
pub struct Args {
    /// `--env` and `--variant`.
    #[command(flatten)]
    pub task: Task,
    /// GAIL reward row: positive, negative, neutral, const-positive, const-negative, dac (the
    /// paper's -log(1-D) + absorbing), dac-logit (published DAC: the logit + absorbing),
    /// bounded-neutral, fairl.
    #[arg(long)]
    pub reward: Option<RewardFn>,
    /// Train PPO on the env's own reward instead (the sanity baseline).
    #[arg(long)]
    pub env_reward: bool,
    /// The run seed.
    #[arg(long)]
    pub seed: u64,
    /// Expert episodes used as demonstrations (GAIL rows).
    #[arg(long, default_value_t = 1000)]
    pub demo_episodes: usize,
    /// Evaluation sizes, comma separated (one evaluation each, from separate seeds).
    #[arg(long, value_delimiter = ',', default_value = "20,1000")]
    pub eval_episodes: Vec<usize>,
    /// The hyperparameter flags.
    #[command(flatten)]
    pub config: ConfigArgs,
    /// The output directory: curve.csv, timing.csv, eval.csv, checkpoints/, config.toml,
    /// done.json.
    #[arg(short, long)]
    pub output: PathBuf,
}

impl Args {
    /// The validated run: the paper's budget where not given, then every check.
    ///
    /// # Errors
    /// A hyperparameter out of range; an evaluation size of 0.
    pub fn options(self) -> Result<Options> {
        let ConfigArgs {
            mut config,
            frames,
            num_steps,
        } = self.config;
        let env = self.task.env;
        minigrid::apply_paper_budget(&mut config, env, frames.is_some(), num_steps.is_some());
        config.validate().map_err(|e| Error::Usage(e.to_string()))?;
        if self.eval_episodes.contains(&0) {
            return Err(Error::Usage(
                "--eval-episodes: every size must be positive, e.g. 20,1000".into(),
            ));
        }
        Ok(Options {
            spec: RunSpec {
                env,
                variant: self.task.variant,
                reward: if self.env_reward { None } else { self.reward },
                seed: self.seed,
                config,
                demo_episodes: self.demo_episodes,
                eval_episodes: self.eval_episodes,
            },
            output: self.output,
        })
    }
}

/// `rewardbias train`: the run trained into `-o DIR`, one line per evaluation on stderr.
///
/// # Errors
/// As [`Args::options`] and [`super::train`].
pub fn run(args: Args) -> Result<()> {
    let opts = args.options()?;
    for line in super::train(&opts.spec, &opts.output)? {
        eprintln!("{line}");
    }
    Ok(())
}

/// [`GailConfig`]'s flags as typed. `--frames` and `--num-steps` have no clap default here:
/// one not typed stays `None`, and [`Args::options`] puts the paper's per-task value there
/// (their `--help` says so instead of the generic default); `config` holds the rest.
#[derive(Clone, Debug)]
pub struct ConfigArgs {
    /// Every hyperparameter (`frames` and `num_steps` the generic defaults, or as typed).
    pub config: GailConfig,
    /// `--frames`, if typed.
    pub frames: Option<u64>,
    /// `--num-steps`, if typed.
    pub num_steps: Option<usize>,
}

impl clap::Args for ConfigArgs {
    fn augment_args(cmd: clap::Command) -> clap::Command {
        // The paper's per-task default where clap would print the generic one (inline in -h,
        // its own paragraph in --help, as clap lays defaults out).
        let per_task = |what: &'static str| {
            move |a: clap::Arg| {
                let help = a.get_help().map(ToString::to_string).unwrap_or_default();
                let default =
                    format!("[default: the paper's {what} for the task, docs/protocol.md §4]");
                a.default_value(None::<&str>)
                    .help(format!("{help} {default}"))
                    .long_help(format!("{help}\n\n{default}"))
            }
        };
        GailConfig::augment_args(cmd)
            .mut_arg("frames", per_task("budget"))
            .mut_arg("num_steps", per_task("value"))
    }

    fn augment_args_for_update(cmd: clap::Command) -> clap::Command {
        Self::augment_args(cmd)
    }
}

impl FromArgMatches for ConfigArgs {
    fn from_arg_matches(m: &clap::ArgMatches) -> std::result::Result<Self, clap::Error> {
        let mut config = GailConfig::default();
        config.update_from_arg_matches(m)?;
        let frames = m.get_one::<u64>("frames").copied();
        let num_steps = m.get_one::<usize>("num_steps").copied();
        Ok(ConfigArgs {
            config,
            frames,
            num_steps,
        })
    }

    fn update_from_arg_matches(
        &mut self,
        m: &clap::ArgMatches,
    ) -> std::result::Result<(), clap::Error> {
        *self = Self::from_arg_matches(m)?;
        Ok(())
    }
}
