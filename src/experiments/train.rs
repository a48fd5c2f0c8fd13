//! `rewardbias train`: one run from the command line's typed flags. The paper's per-task budget
//! is applied here, once, to the flags the user did not type; then the run is trained with a
//! progress bar and its files are written by [`run_files`](super::run_files).

use std::path::Path;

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
    /// Hyperparameters as given (defaults where not typed).
    pub config: GailConfig,
    /// Whether `--frames` was typed (else the paper's budget for the task).
    pub frames_given: bool,
    /// Whether `--num-steps` was typed (else the paper's value for the task).
    pub num_steps_given: bool,
}

impl TrainFlags {
    /// The validated run: the paper's budget where not given, then every check.
    pub fn resolve(mut self) -> Result<RunSpec> {
        minigrid::apply_paper_budget(
            &mut self.config,
            self.env,
            self.frames_given,
            self.num_steps_given,
        );
        self.config
            .validate()
            .map_err(|e| Error::Usage(e.to_string()))?;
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
            config: self.config,
            demo_episodes: self.demo_episodes,
            eval_episodes: self.eval_episodes,
        })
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
