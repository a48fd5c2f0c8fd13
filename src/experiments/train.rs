//! `rewardbias train`: one run from the command line's typed flags. The paper's per-task budget
//! is applied here, once, to the flags the user did not type; then the run is trained with a
//! progress bar and its files are written by [`run_files`](super::run_files).

use std::path::Path;

use clap::{Args, FromArgMatches};

use crate::envs::{EnvKind, Variant};
use crate::error::{Error, Result};
use crate::gail::minigrid::{self, RunSpec};
use crate::gail::GailConfig;
use crate::rewards::RewardFn;

/// `train`'s flags as parsed, before the paper defaults and the checks.
#[derive(Clone, Debug)]
pub struct TrainFlags {
    /// The task.
    pub env: EnvKind,
    /// Its rules.
    pub variant: Variant,
    /// The GAIL row; `None` trains on the env's own reward.
    pub reward: Option<RewardFn>,
    /// The run seed.
    pub seed: u64,
    /// Expert episodes used as demonstrations.
    pub demo_episodes: usize,
    /// Evaluation sizes.
    pub eval_episodes: Vec<usize>,
    /// Hyperparameters as typed.
    pub config: ConfigFlags,
}

impl TrainFlags {
    /// The validated run: the paper's budget where not given, then every check.
    pub fn resolve(self) -> Result<RunSpec> {
        let ConfigFlags {
            mut config,
            frames,
            num_steps,
        } = self.config;
        minigrid::apply_paper_budget(&mut config, self.env, frames.is_some(), num_steps.is_some());
        config.validate().map_err(|e| Error::Usage(e.to_string()))?;
        if self.eval_episodes.contains(&0) {
            return Err(Error::Usage(
                "--eval-episodes: every size must be positive, e.g. 20,1000".into(),
            ));
        }
        Ok(RunSpec {
            env: self.env,
            variant: self.variant,
            reward: self.reward,
            seed: self.seed,
            config,
            demo_episodes: self.demo_episodes,
            eval_episodes: self.eval_episodes,
        })
    }
}

/// [`GailConfig`]'s flags as typed. `--frames` and `--num-steps` have no clap default here:
/// one not typed stays `None`, and [`TrainFlags::resolve`] puts the paper's per-task value
/// there (their `--help` says so instead of the generic default); `config` holds the rest.
#[derive(Clone, Debug)]
pub struct ConfigFlags {
    /// Every hyperparameter (`frames` and `num_steps` the generic defaults, or as typed).
    pub config: GailConfig,
    /// `--frames`, if typed.
    pub frames: Option<u64>,
    /// `--num-steps`, if typed.
    pub num_steps: Option<usize>,
}

impl Args for ConfigFlags {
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

impl FromArgMatches for ConfigFlags {
    fn from_arg_matches(m: &clap::ArgMatches) -> std::result::Result<Self, clap::Error> {
        let mut config = GailConfig::default();
        config.update_from_arg_matches(m)?;
        let frames = m.get_one::<u64>("frames").copied();
        let num_steps = m.get_one::<usize>("num_steps").copied();
        Ok(ConfigFlags {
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

/// Trains `spec` into the directory `output` (created if missing) and returns one line per
/// evaluation for the person watching.
pub fn train(spec: &RunSpec, output: &Path) -> Result<Vec<String>> {
    std::fs::create_dir_all(output).map_err(|e| {
        Error::Other(format!(
            "{}: cannot create the output directory ({e}): choose another -o DIR",
            output.display()
        ))
    })?;
    crate::fsutil::check_writable(&output.join(super::run_files::files::CURVE))?;
    let total = spec.config.num_updates(spec.config.frames) * spec.config.batch_size() as u64;
    let bar = crate::progress::bar(
        total,
        "{prefix} [{bar:30}] {human_pos}/{human_len} frames, {per_sec}, ETA {eta} {msg}",
    );
    bar.set_prefix(format!(
        "{} {} seed {}",
        spec.env,
        spec.reward.map_or("env-reward", |r| r.name()),
        spec.seed
    ));
    let out = minigrid::run(spec, |s| {
        bar.set_position(s.frames);
        if let Some(sr) = s.success_rate {
            bar.set_message(format!("success {sr:.3}"));
        }
    })?;
    bar.finish_and_clear();
    super::run_files::write_train_run(output, spec, &out)?;
    Ok(out
        .evals
        .iter()
        .map(|e| {
            format!(
                "eval {} episodes: success rate {:.3}, mean return {:.4}",
                e.episodes, e.success_rate, e.mean_return
            )
        })
        .collect())
}
