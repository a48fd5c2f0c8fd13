//! The files of one run (`rewardbias train -o DIR`), as text, so every writer produces the
//! same bytes.
//!
//! - `curve.csv`: one row per PPO update, the columns of [`UpdateStats`] in declaration order
//!   except `fps` (each documented there); an undefined value (no finished episode, no
//!   discriminator) is an empty cell. A deterministic function of config and seed.
//! - `timing.csv`: `update,frames,fps`, the only machine-dependent numbers.
//! - `eval.csv`: `eval,episodes,successes,success_rate,mean_return,std_return`, one row per
//!   evaluation size (in the order of `RunSpec::eval_episodes`).
//! - `config.toml`: the resolved run ([`RunConfig`]).
//!
//! Floats are written in Rust's shortest round-trip form, so the CSVs read back bit-exactly.

use serde::{Deserialize, Serialize};

use super::RunSpec;
use crate::gail::{Evaluation, GailConfig, UpdateStats};

/// Columns of `curve.csv`.
pub const CURVE_COLUMNS: [&str; 19] = [
    "update",
    "frames",
    "episodes",
    "env_return",
    "success_rate",
    "episode_length",
    "reward_mean",
    "d_expert",
    "d_learner",
    "disc_accuracy_expert",
    "disc_accuracy_learner",
    "disc_loss",
    "entropy",
    "approx_kl",
    "clipfrac",
    "value_loss",
    "policy_loss",
    "explained_variance",
    "fps",
];

/// `curve.csv`: the same writer as `reproduce`, so `train -o DIR` and a reproduced run give
/// the same bytes.
pub fn curve_csv(curve: &[UpdateStats]) -> String {
    crate::experiments::export::csv::curve(curve)
}

/// `timing.csv` (module docs).
pub fn timing_csv(curve: &[UpdateStats]) -> String {
    let mut s = String::from("update,frames,fps\n");
    for r in curve {
        s.push_str(&format!("{},{},{}\n", r.update, r.frames, r.fps));
    }
    s
}

/// `eval.csv`: the same rows as `reproduce` writes (`protocol` for the first evaluation,
/// `large` for the second, `eval<k>` for any further one).
pub fn eval_csv(evals: &[Evaluation]) -> String {
    let rows: Vec<crate::experiments::rows::EvalRow> = evals
        .iter()
        .enumerate()
        .map(|(k, e)| {
            let name = match k {
                0 => "protocol".to_string(),
                1 => "large".to_string(),
                k => format!("eval{k}"),
            };
            crate::experiments::reproduce::eval_row(&name, e)
        })
        .collect();
    crate::experiments::export::csv::rows(&rows)
}

/// The resolved configuration of one run, as written to `config.toml`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunConfig {
    /// Short env name.
    pub env: String,
    /// `paper` or `reference`.
    pub variant: String,
    /// The reward row's name, or `env` for the env-reward baseline.
    pub reward: String,
    /// The run seed.
    pub seed: u64,
    /// Expert episodes (seeds 1,000,000 + i).
    pub demo_episodes: usize,
    /// Evaluation sizes.
    pub eval_episodes: Vec<usize>,
    /// Every hyperparameter.
    pub train: GailConfig,
}

impl RunConfig {
    /// The configuration of `spec`.
    pub fn of(spec: &RunSpec) -> Self {
        Self {
            env: spec.env.short_name().to_string(),
            variant: spec.variant.name().to_string(),
            reward: spec.reward.map_or("env", |r| r.name()).to_string(),
            seed: spec.seed,
            demo_episodes: spec.demo_episodes,
            eval_episodes: spec.eval_episodes.clone(),
            train: spec.config.clone(),
        }
    }

    /// As TOML text.
    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("a run config serialises to TOML")
    }
}

/// Writes `curve.csv`, `timing.csv`, `eval.csv` and `config.toml` of a finished run into
/// `dir`, each atomically (`config.toml` last, so its presence marks a complete run).
pub fn write_run(
    dir: &std::path::Path,
    spec: &RunSpec,
    out: &super::RunOutput,
) -> crate::error::Result<()> {
    crate::atomic::write(&dir.join("curve.csv"), curve_csv(&out.curve).as_bytes())?;
    crate::atomic::write(&dir.join("timing.csv"), timing_csv(&out.curve).as_bytes())?;
    crate::atomic::write(&dir.join("eval.csv"), eval_csv(&out.evals).as_bytes())?;
    crate::atomic::write(
        &dir.join("config.toml"),
        RunConfig::of(spec).to_toml().as_bytes(),
    )
}
