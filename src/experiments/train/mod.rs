//! `rewardbias train`: one run from the command line's typed flags ([`command`]: the paper's
//! per-task budget applied once to the flags the user did not type, then the checks); the run
//! is trained with a progress bar and its files are written by [`run_files`](super::run_files).

use std::path::{Path, PathBuf};

use crate::error::{Error, Result};
use crate::gail::minigrid::{self, RunSpec};

pub mod command;

/// A validated `train` run: what [`command::Args::options`] makes of the flags.
#[derive(Clone, Debug)]
pub struct Options {
    /// The run, the paper's budget applied.
    pub spec: RunSpec,
    /// The output directory.
    pub output: PathBuf,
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
        super::scenario::Row::of(spec.reward),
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
