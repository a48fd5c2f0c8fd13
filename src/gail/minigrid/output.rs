//! The files of one run (`rewardbias train -o DIR`), as text, so every writer produces the
//! same bytes.
//!
//! - `curve.csv`: one row per PPO update, the columns of [`UpdateStats`] in declaration order
//!   except `fps` (each documented there); an undefined value (no finished episode, no
//!   discriminator) is an empty cell. A deterministic function of config and seed.
//! - `timing.csv`: `update,frames,fps`, the only machine-dependent numbers.
//! - `eval.csv`: `episodes,successes,success_rate,mean_return`, one row per evaluation size
//!   (in the order of `RunSpec::eval_episodes`).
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

fn opt(x: Option<f64>) -> String {
    x.map_or(String::new(), |v| v.to_string())
}

/// `curve.csv` (module docs).
pub fn curve_csv(curve: &[UpdateStats]) -> String {
    let mut s = CURVE_COLUMNS[..CURVE_COLUMNS.len() - 1].join(",");
    s.push('\n');
    for r in curve {
        let cells = [
            r.update.to_string(),
            r.frames.to_string(),
            r.episodes.to_string(),
            opt(r.env_return),
            opt(r.success_rate),
            opt(r.episode_length),
            r.reward_mean.to_string(),
            opt(r.d_expert),
            opt(r.d_learner),
            opt(r.disc_accuracy_expert),
            opt(r.disc_accuracy_learner),
            opt(r.disc_loss),
            r.entropy.to_string(),
            r.approx_kl.to_string(),
            r.clipfrac.to_string(),
            r.value_loss.to_string(),
            r.policy_loss.to_string(),
            opt(r.explained_variance),
        ];
        s.push_str(&cells.join(","));
        s.push('\n');
    }
    s
}

/// `timing.csv` (module docs).
pub fn timing_csv(curve: &[UpdateStats]) -> String {
    let mut s = String::from("update,frames,fps\n");
    for r in curve {
        s.push_str(&format!("{},{},{}\n", r.update, r.frames, r.fps));
    }
    s
}

/// `eval.csv` (module docs).
pub fn eval_csv(evals: &[Evaluation]) -> String {
    let mut s = String::from("episodes,successes,success_rate,mean_return\n");
    for e in evals {
        s.push_str(&format!(
            "{},{},{},{}\n",
            e.episodes, e.successes, e.success_rate, e.mean_return
        ));
    }
    s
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
