//! The flat row types of every file `reproduce` writes (one type per file; no maps, no
//! vectors in the CSV rows, so `csv::Writer::serialize` works straight from the derive).

use serde::{Deserialize, Serialize};

use crate::gail::GailConfig;

/// One row of a run's `eval.csv`: one evaluation of the final policy.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EvalRow {
    /// `protocol` (the paper's: `eval_episodes[0]` trajectories per seed) or `large`
    /// (`eval_episodes[1]` per seed, for the Wilson interval).
    pub eval: String,
    /// Episodes played.
    pub episodes: u64,
    /// Episodes in which the env paid a positive reward.
    pub successes: u64,
    /// successes / episodes.
    pub success_rate: f64,
    /// Mean env return.
    pub mean_return: f64,
    /// Population standard deviation of the env return.
    pub std_return: f64,
}

/// The one row of a run's `timing.csv`: the machine-dependent numbers, kept apart so that
/// every other file is a deterministic function of the scenario and seed.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TimingRow {
    /// PPO updates made.
    pub updates: u64,
    /// Frames consumed by training.
    pub frames: u64,
    /// Training frames per second (the learner's last `fps`: env + PPO + discriminator).
    pub train_fps: f64,
    /// Training seconds (frames / train_fps).
    pub train_seconds: f64,
    /// Wall seconds of the whole run: demonstrations, training and evaluations.
    pub wall_seconds: f64,
    /// Rayon threads the run had.
    pub threads: usize,
}

/// One row of `summary.csv`: one run of the grid, in grid order. Pending runs have only
/// `env`, `reward`, `seed` and `status`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SummaryRow {
    /// The env's short name.
    pub env: String,
    /// The row's name (a reward name or `env-reward`).
    pub reward: String,
    /// The seed.
    pub seed: u64,
    /// `done` or `pending`.
    pub status: String,
    /// Frames consumed by training.
    pub frames: Option<u64>,
    /// PPO updates made.
    pub updates: Option<u64>,
    /// Episodes of the protocol evaluation (the paper's 20 per seed).
    pub protocol_episodes: Option<u64>,
    /// Successes among them.
    pub protocol_successes: Option<u64>,
    /// Their success rate.
    pub protocol_rate: Option<f64>,
    /// Episodes of the large evaluation (1000 per seed).
    pub large_episodes: Option<u64>,
    /// Successes among them.
    pub large_successes: Option<u64>,
    /// Their success rate.
    pub large_rate: Option<f64>,
    /// 95% Wilson interval of `large_rate`, lower end.
    pub large_wilson_lo: Option<f64>,
    /// 95% Wilson interval of `large_rate`, upper end.
    pub large_wilson_hi: Option<f64>,
    /// Mean env return of the large evaluation.
    pub large_mean_return: Option<f64>,
    /// The last update's training success rate (episodes ended in its rollout).
    pub final_train_success_rate: Option<f64>,
    /// The last update's mean D on expert pairs.
    pub final_d_expert: Option<f64>,
    /// The last update's mean D on learner pairs.
    pub final_d_learner: Option<f64>,
}

impl SummaryRow {
    /// A run not finished yet.
    pub fn pending(env: &str, reward: &str, seed: u64) -> SummaryRow {
        SummaryRow {
            env: env.to_string(),
            reward: reward.to_string(),
            seed,
            status: "pending".into(),
            frames: None,
            updates: None,
            protocol_episodes: None,
            protocol_successes: None,
            protocol_rate: None,
            large_episodes: None,
            large_successes: None,
            large_rate: None,
            large_wilson_lo: None,
            large_wilson_hi: None,
            large_mean_return: None,
            final_train_success_rate: None,
            final_d_expert: None,
            final_d_learner: None,
        }
    }

    /// Whether the run finished.
    pub fn is_done(&self) -> bool {
        self.status == "done"
    }
}

/// A run's completion marker `done.json`, written last: everything that decides the run's
/// results. `--resume` trusts a run directory only if its marker equals the run's record.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunRecord {
    /// Which learner produced the files: `gail` (the real one) or `fake` (tests only).
    pub runner: String,
    /// The env's short name.
    pub env: String,
    /// Env rules.
    pub variant: String,
    /// The row's name.
    pub reward: String,
    /// The seed.
    pub seed: u64,
    /// Expert episodes.
    pub demo_episodes: usize,
    /// Evaluation sizes.
    pub eval_episodes: Vec<usize>,
    /// The full run config.
    pub config: GailConfig,
}
