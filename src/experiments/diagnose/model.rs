//! What `diagnose` reports: per run, per checkpoint (the JSON document's schema,
//! docs/diagnose.md). The one schema of `diagnose.json`: `diagnose` writes it, `report` reads
//! it back with these same types ([`crate::experiments::report::attribution::parse`]).
//!
//! Reading is as lenient as the report needs and no more: the fields the report uses are
//! required (a file without them is refused, naming the field), every other field takes its
//! default when absent (`#[serde(default)]`), so that a file is refused for what the report
//! cannot do without. Writing is unaffected: every field is always written.

use std::borrow::Cow;
use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

pub use super::stats::{DStats, LoopReward};

/// A label or fixed word of the output (`biased`, `exact-for-learned`, ...): a `'static`
/// word when written, an owned string when read back.
pub type Label = Cow<'static, str>;

/// The outcome mix of an optimum, as probabilities.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct Outcomes {
    /// Ends with the env's reward.
    pub success: f64,
    /// Ends without it.
    pub failure: f64,
    /// Never ends.
    #[serde(rename = "loop")]
    pub looping: f64,
    /// Cut by the step limit.
    pub timeout: f64,
}

/// The optimum under the learned reward.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Optimum {
    /// Success of the worst optimal policy (exact value as a double).
    pub success_min: f64,
    /// ... of the best.
    pub success_max: f64,
    #[serde(default)]
    /// `success_min` exactly, `a/b`.
    pub success_min_exact: String,
    #[serde(default)]
    /// `success_max` exactly.
    pub success_max_exact: String,
    #[serde(default)]
    /// The canonical optimal policy's outcome mix.
    pub outcomes: Outcomes,
    #[serde(default)]
    /// `exact-for-learned`.
    pub guarantee: Label,
}

/// A trajectory of the canonical optimal policy that does not succeed.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct Witness {
    /// `loop` or `failure`.
    pub end: Label,
    /// Initial state (pair-space state id, `states --pairs`).
    pub state: u32,
    /// Its initial probability, `a/b`.
    pub probability: String,
    /// The states visited.
    pub states: Vec<u32>,
    /// The actions taken.
    pub actions: Vec<u8>,
    /// For a loop, where the cycle begins in `actions`.
    pub cycle_start: Option<usize>,
}

/// The learner's own policy, evaluated exactly on the chain.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Learner {
    /// Probability of success within the step limit.
    pub success: f64,
    #[serde(default)]
    /// ... of failure.
    pub failure: f64,
    #[serde(default)]
    /// ... of running out of steps.
    pub timeout: f64,
    #[serde(default)]
    /// Rigorous bound on the rounding error of each.
    pub error_bound: f64,
}

/// One checkpoint's diagnosis.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct CheckpointReport {
    #[serde(default)]
    /// Updates made.
    pub update: u64,
    /// Frames consumed (DAC padding included).
    pub frames: u64,
    #[serde(default)]
    /// Real env frames consumed.
    pub real_frames: u64,
    /// The optimum, infinite horizon.
    pub optimum: Optimum,
    /// The optimum within the episode's step limit, time-aware (not computed: `null`).
    pub optimum_episode: Option<Optimum>,
    /// The canonical infinite-horizon optimal policy (stationary, like the learner) run within
    /// the episode's step limit on the chain, time-outs ending the episode.
    pub optimum_stationary: Learner,
    #[serde(default)]
    /// The optimum's verdict over both horizons (`labels`): `succeeds`, `fails`, `mixed`
    /// or `horizon-dependent`.
    pub optimum_label: Label,
    #[serde(default)]
    /// The learner's label: `succeeds`, `fails` or `mixed`.
    pub learner_label: Label,
    /// The learner's success probability (`learner.success`).
    pub learner_success: f64,
    #[serde(default)]
    /// The learner's outcome probabilities.
    pub learner: Learner,
    /// A witness when the canonical optimum does not succeed.
    pub witness: Option<Witness>,
    /// Mean learned D over the expert's pairs.
    pub d_expert: f64,
    /// Mean learned D over the pairs of the oracle optimum's loop (`null` if it does not loop).
    pub d_oracle_loop: Option<f64>,
    /// Mean learned D on the expert's occupancy support, off it, and on the failure actions.
    pub d: DStats,
    /// The learned reward on the oracle optimum's witness cycle against the expert's path
    /// from the same start (`null` if the oracle does not loop).
    pub loop_reward: Option<LoopReward>,
    /// `biased`, `optimisation`, `not-converged`, `ok`, `horizon-dependent` or `mixed`.
    pub attribution: Label,
}

/// One run's diagnosis.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct RunReport {
    #[serde(default)]
    /// The run directory, as given or found.
    pub dir: String,
    /// The env's short name.
    pub env: String,
    #[serde(default)]
    /// Its rules.
    pub variant: String,
    /// The reward row.
    pub reward: String,
    /// The seed.
    pub seed: u64,
    #[serde(default)]
    /// The discount, exactly (`a/b`).
    pub gamma: String,
    #[serde(default)]
    /// The commit that wrote the run.
    pub commit: String,
    /// The run's attribution: the label of more than half of the second half of its
    /// checkpoints, `mixed` when none has that many.
    pub attribution: Label,
    #[serde(default)]
    /// The share of each attribution over the second half of the checkpoints.
    pub attribution_shares: BTreeMap<Label, f64>,
    #[serde(default)]
    /// The final checkpoint's attribution.
    pub final_attribution: Label,
    /// The checkpoints, in update order.
    pub checkpoints: Vec<CheckpointReport>,
}

/// The whole output.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Diagnosis {
    /// `exact-for-learned`.
    pub guarantee: Label,
    /// The commit of the code that wrote this file (`-dirty`: a modified tree).
    pub commit: Label,
    #[serde(default)]
    /// The success probability around which the labels are drawn (1/2).
    pub success_threshold: f64,
    /// A success counts at `>= success_threshold + success_margin`, a failure at
    /// `<= success_threshold - success_margin`; in between the label is `mixed`.
    pub success_margin: f64,
    #[serde(default)]
    /// Runs skipped (the env-reward baseline has no discriminator), as directories.
    pub skipped: Vec<String>,
    /// The runs.
    pub runs: Vec<RunReport>,
}
