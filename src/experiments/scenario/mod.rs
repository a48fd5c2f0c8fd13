//! Scenario files: one TOML file per experiment family (`scenarios/*.toml`), the grid of runs
//! it defines, and errors that name the file, line and field.
//!
//! # Schema
//! ```toml
//! name = "table1"                  # id, cited in RESULTS.md (required)
//! description = "..."              # free text (optional, ignored when comparing scenarios)
//! variant = "paper"                # env rules: paper (default) or reference
//! seeds = [1, 2, 4]                # seeds of every env without its own `seeds`
//! # reward rows, in table order; `env-reward` is the PPO env-reward baseline row
//! rewards = ["positive", "const-positive", "negative", "const-negative", "dac", "neutral", "env-reward"]
//! demo_episodes = 1000             # expert episodes (default 1000)
//! eval_episodes = [20, 1000]       # [the paper's protocol, the large evaluation] per seed
//!
//! [envs.empty]                     # one table per env: empty, doorkey, distshift1, gotodoor, redbluedoors
//! frames = 200000                  # frame budget (required)
//! seeds = [1, 2, 3]                # optional: this env's seeds
//! [envs.redbluedoors]
//! frames = 10000000
//! num_steps = 4096                 # optional: protocol §4's one per-env override (32768 samples/update)
//!
//! [train]                          # gail::GailConfig, one set for every row and env;
//! num_envs = 8                     # missing keys take protocol §4's defaults; `frames` is per env
//! ```
//!
//! Unknown keys anywhere are errors. The grid is rows x envs x seeds in that nesting order
//! (rows as listed, envs in [`EnvKind::ALL`] order, seeds as listed): [`Scenario::runs`].

mod located;

use std::collections::BTreeMap;
use std::fmt;
use std::path::{Path, PathBuf};
use std::str::FromStr;

use serde::{Deserialize, Serialize};

use located::{located, toml_error};

use crate::envs::{EnvKind, Variant};
use crate::error::{Error, Result};
use crate::gail::minigrid::RunSpec;
use crate::gail::GailConfig;
use crate::rewards::RewardFn;

/// The scenario format and the output directory in brief: `rewardbias reproduce --help`.
pub const HELP: &str = "\
Scenario file (TOML; unknown keys are errors; full example: scenarios/table1.toml):
  name = \"table1\"                   id, cited in RESULTS.md
  variant = \"paper\"                 env rules: paper (default) or reference
  seeds = [1, 2, 4]                 seeds of every env without its own
  rewards = [\"positive\", ..., \"env-reward\"]   rows in table order; env-reward = PPO baseline
  demo_episodes = 1000              expert episodes
  eval_episodes = [20, 1000]        per seed: [the paper's protocol, the large evaluation]
  [envs.<env>]                      empty, doorkey, distshift1, gotodoor, redbluedoors
  frames = 200000                   frame budget (required); seeds = [..] optional;
                                    num_steps = N optional (protocol: RedBlueDoors 4096)
  [train]                           the learner's hyperparameters, one set for all runs:
                                    the fields of gail::GailConfig except frames; missing
                                    keys take protocol section 4's defaults
Output directory: DIR/scenario.toml (copy), DIR/summary.csv (one row per run),
DIR/runs/<env>/<reward>/seed<S>/{curve.csv, eval.csv, timing.csv, done.json}.
Split the grid over machines with --shard 1/3, 2/3, 3/3 (or --shard slurm in a Slurm array,
scripts/slurm/): shards may write into one shared DIR at the same time (pass --resume);
otherwise gather the runs/ trees into one DIR and run `reproduce --resume` there once.";

/// The schema of a scenario file, exactly as written (see the module docs).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScenarioFile {
    /// Short id of the scenario, cited in RESULTS.md.
    pub name: String,
    /// What the scenario is for (free text).
    #[serde(default)]
    pub description: String,
    /// The env rules.
    #[serde(default)]
    pub variant: Variant,
    /// Seeds of every env that does not list its own.
    #[serde(default)]
    pub seeds: Vec<u64>,
    /// Reward rows in table order: reward names (`positive`, `const-positive`, `negative`,
    /// `const-negative`, `dac`, `neutral`, ...) or `env-reward` (the PPO baseline).
    pub rewards: Vec<String>,
    /// Expert episodes given to GAIL.
    #[serde(default = "default_demo_episodes")]
    pub demo_episodes: usize,
    /// Evaluation episodes per seed: `[protocol, large]`. The first is the paper's protocol
    /// (mean ± std over all trajectories), the second the large one (95% Wilson interval).
    #[serde(default = "default_eval_episodes")]
    pub eval_episodes: Vec<usize>,
    /// Per-env settings, keyed by the env's short name.
    pub envs: BTreeMap<EnvKind, EnvEntry>,
    /// Hyperparameters shared by every run (`frames` comes from `envs`).
    #[serde(default)]
    pub train: GailConfig,
}

fn default_demo_episodes() -> usize {
    1000
}

fn default_eval_episodes() -> Vec<usize> {
    vec![20, 1000]
}

/// One `[envs.<name>]` table.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EnvEntry {
    /// Frame budget of each run on this env.
    pub frames: u64,
    /// This env's seeds (default: the top-level `seeds`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub seeds: Option<Vec<u64>>,
    /// Steps per env per rollout, overriding `train.num_steps`: the protocol's one per-env
    /// setting (RedBlueDoors: 4096, i.e. 32768 samples per update with 8 envs).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub num_steps: Option<usize>,
}

/// A row of the results table: a GAIL reward function, or the PPO env-reward baseline.
///
/// The one owner of a row's names. [`Row::name`] (`positive`, ..., `env-reward`) is the
/// spelling of scenario files, run directories, `done.json`, the checkpoint index, the CSVs
/// and `diagnose.json` (serde writes and reads it); [`Row::config_name`] is `config.toml`'s,
/// which has spelled the baseline `env` since `train -o` first wrote it: kept, so that the
/// committed runs' files regenerate byte for byte. [`Row::of`] is a `RunSpec`'s
/// `Option<RewardFn>` (`None`: the baseline) as a row.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Row {
    /// GAIL with this reward.
    Gail(RewardFn),
    /// PPO on the environment's own reward (the sanity baseline).
    EnvReward,
}

impl Row {
    /// The row of a run's objective: GAIL with `reward`, or the baseline for `None`.
    pub fn of(reward: Option<RewardFn>) -> Row {
        reward.map_or(Row::EnvReward, Row::Gail)
    }

    /// The name used in scenario files, directory names and CSVs (`positive`, `env-reward`).
    pub fn name(self) -> &'static str {
        match self {
            Row::Gail(r) => r.name(),
            Row::EnvReward => "env-reward",
        }
    }

    /// The name in a `train -o` run's `config.toml`: [`Row::name`], but `env` for the
    /// baseline (the type's docs say why).
    pub fn config_name(self) -> &'static str {
        match self {
            Row::Gail(r) => r.name(),
            Row::EnvReward => "env",
        }
    }

    /// Reads a [`Row::config_name`].
    ///
    /// # Errors
    /// Neither `env` nor a reward row's name.
    pub fn from_config_name(s: &str) -> std::result::Result<Row, String> {
        if s == "env" {
            return Ok(Row::EnvReward);
        }
        s.parse::<RewardFn>()
            .map(Row::Gail)
            .map_err(|e| format!("{e}, or env (the PPO env-reward baseline)"))
    }
    /// The label of the results table (`-log(1-D)`, `env reward (PPO)`).
    pub fn label(self) -> &'static str {
        match self {
            Row::Gail(r) => r.label(),
            Row::EnvReward => "env reward (PPO)",
        }
    }
    /// The GAIL reward, `None` for the baseline.
    pub fn reward(self) -> Option<RewardFn> {
        match self {
            Row::Gail(r) => Some(r),
            Row::EnvReward => None,
        }
    }
}

impl fmt::Display for Row {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl serde::Serialize for Row {
    fn serialize<S: serde::Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        s.serialize_str(self.name())
    }
}

impl<'de> serde::Deserialize<'de> for Row {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> std::result::Result<Row, D::Error> {
        let name = String::deserialize(d)?;
        name.parse().map_err(serde::de::Error::custom)
    }
}

impl FromStr for Row {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<Row, String> {
        if s == "env-reward" {
            return Ok(Row::EnvReward);
        }
        s.parse::<RewardFn>()
            .map(Row::Gail)
            .map_err(|e| format!("{e}, or env-reward (the PPO env-reward baseline)"))
    }
}

/// Everything one env contributes to the grid.
#[derive(Clone, Debug, PartialEq)]
pub struct EnvPlan {
    /// The task.
    pub env: EnvKind,
    /// Its seeds, in order.
    pub seeds: Vec<u64>,
    /// The run config: `[train]` with this env's frames (and num_steps override).
    pub config: GailConfig,
}

/// One cell of the grid: which row, env and seed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct RunKey {
    /// The results row.
    pub row: Row,
    /// The task.
    pub env: EnvKind,
    /// The seed.
    pub seed: u64,
}

impl RunKey {
    /// `runs/<env>/<row>/seed<S>` relative to the output directory.
    pub fn rel_dir(&self) -> PathBuf {
        PathBuf::from("runs")
            .join(self.env.short_name())
            .join(self.row.name())
            .join(format!("seed{}", self.seed))
    }
}

impl fmt::Display for RunKey {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}/{}/seed{}", self.env, self.row, self.seed)
    }
}

/// A validated scenario: the file plus its resolved rows and per-env plans.
#[derive(Clone, Debug, PartialEq)]
pub struct Scenario {
    /// The file as parsed.
    pub file: ScenarioFile,
    /// The rows, in table order.
    pub rows: Vec<Row>,
    /// The envs, in [`EnvKind::ALL`] order.
    pub envs: Vec<EnvPlan>,
    /// `[protocol, large]` evaluation episodes per seed.
    pub eval_episodes: [usize; 2],
}

impl Scenario {
    /// Reads and validates a scenario file.
    ///
    /// # Errors
    /// [`Error::Io`] when the file cannot be read; [`Error::Malformed`] (file, line, field,
    /// what to write instead) when it is not a valid scenario.
    pub fn load(path: &Path) -> Result<Scenario> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        Scenario::parse(&text, path)
    }

    /// Parses and validates scenario text; `path` only names the file in errors.
    pub fn parse(text: &str, path: &Path) -> Result<Scenario> {
        let file: ScenarioFile = toml::from_str(text).map_err(|e| toml_error(path, text, &e))?;
        let at = |field: &str, message: String| located(path, text, field, message);
        let mut rows = Vec::new();
        for (i, r) in file.rewards.iter().enumerate() {
            let row: Row = r
                .parse()
                .map_err(|m: String| at(&format!("rewards[{i}]"), m))?;
            if rows.contains(&row) {
                return Err(at(
                    &format!("rewards[{i}]"),
                    format!("row `{r}` is listed twice: list each reward row once"),
                ));
            }
            rows.push(row);
        }
        if rows.is_empty() {
            return Err(at(
                "rewards",
                "no reward rows: list at least one, e.g. rewards = [\"neutral\", \"env-reward\"]"
                    .into(),
            ));
        }
        if file.envs.is_empty() {
            return Err(at(
                "envs",
                "no envs: add at least one table such as [envs.empty] with frames = 200000".into(),
            ));
        }
        check_seeds(&file.seeds, "seeds", &at)?;
        if has_train_frames(text) {
            return Err(at(
                "train.frames",
                "the frame budget is per env: remove it from [train] and set frames in each [envs.<env>] table"
                    .into(),
            ));
        }
        let eval_episodes = match file.eval_episodes[..] {
            [a, b] if a > 0 && b > 0 => [a, b],
            _ => {
                return Err(at(
                    "eval_episodes",
                    "give two positive episode counts [protocol, large], e.g. [20, 1000]".into(),
                ))
            }
        };
        if file.demo_episodes == 0 && rows.iter().any(|r| r.reward().is_some()) {
            return Err(at(
                "demo_episodes",
                "GAIL rows need expert demonstrations: use a positive count, e.g. 1000".into(),
            ));
        }
        let mut envs = Vec::new();
        for (&env, e) in &file.envs {
            let key = format!("envs.{}", env.short_name());
            let seeds = match &e.seeds {
                Some(s) => {
                    check_seeds(s, &format!("{key}.seeds"), &at)?;
                    s.clone()
                }
                None => file.seeds.clone(),
            };
            if seeds.is_empty() {
                return Err(at(
                    &key,
                    "no seeds: add seeds = [1, 2, 3] to this table or at the top of the file"
                        .into(),
                ));
            }
            if e.frames == 0 {
                return Err(at(
                    &format!("{key}.frames"),
                    "the frame budget must be positive, e.g. frames = 200000".into(),
                ));
            }
            let mut config = file.train.clone();
            config.frames = e.frames;
            if let Some(n) = e.num_steps {
                config.num_steps = n;
            }
            if let Err(err) = config.validate() {
                let field = if e.num_steps.is_some() {
                    format!("{key}.num_steps")
                } else {
                    "train".to_string()
                };
                return Err(at(
                    &field,
                    format!("{err} (for env {}): fix [train] or this override", env),
                ));
            }
            envs.push(EnvPlan { env, seeds, config });
        }
        Ok(Scenario {
            file,
            rows,
            envs,
            eval_episodes,
        })
    }

    /// The scenario's id.
    pub fn name(&self) -> &str {
        &self.file.name
    }

    /// The plan of one env, if the scenario has it.
    pub fn plan(&self, env: EnvKind) -> Option<&EnvPlan> {
        self.envs.iter().find(|p| p.env == env)
    }

    /// Every run, in the fixed grid order: rows (as listed) x envs ([`EnvKind::ALL`] order)
    /// x seeds (as listed).
    pub fn runs(&self) -> Vec<RunKey> {
        let mut v = Vec::new();
        for &row in &self.rows {
            for p in &self.envs {
                for &seed in &p.seeds {
                    v.push(RunKey {
                        row,
                        env: p.env,
                        seed,
                    });
                }
            }
        }
        v
    }

    /// What [`crate::gail::minigrid::run`] gets for one run.
    ///
    /// # Panics
    /// If `key.env` is not in the scenario (keys come from [`Scenario::runs`]).
    pub fn spec(&self, key: &RunKey) -> RunSpec {
        let plan = self
            .plan(key.env)
            .expect("run keys come from Scenario::runs");
        RunSpec {
            env: key.env,
            variant: self.file.variant,
            reward: key.row.reward(),
            seed: key.seed,
            config: plan.config.clone(),
            demo_episodes: self.file.demo_episodes,
            eval_episodes: self.eval_episodes.to_vec(),
        }
    }

    /// Frames a run of `env` really consumes: whole updates of `batch_size` samples.
    pub fn run_frames(&self, env: EnvKind) -> u64 {
        self.plan(env).map_or(0, |p| {
            p.config.num_updates(p.config.frames) * p.config.batch_size() as u64
        })
    }

    /// Everything that decides the results (the description is left out), as JSON: two
    /// scenarios with equal values produce the same runs.
    pub fn identity(&self) -> serde_json::Value {
        let envs: Vec<serde_json::Value> = self
            .envs
            .iter()
            .map(|p| {
                serde_json::json!({
                    "env": p.env.short_name(),
                    "seeds": p.seeds,
                    "config": p.config,
                })
            })
            .collect();
        serde_json::json!({
            "name": self.file.name,
            "variant": self.file.variant.name(),
            "rows": self.rows.iter().map(|r| r.name()).collect::<Vec<_>>(),
            "demo_episodes": self.file.demo_episodes,
            "eval_episodes": self.eval_episodes,
            "envs": envs,
        })
    }
}

/// The first place where two JSON values differ, as `path: a vs b`.
pub fn first_difference(a: &serde_json::Value, b: &serde_json::Value) -> Option<String> {
    use serde_json::Value;
    fn go(a: &Value, b: &Value, path: &str) -> Option<String> {
        match (a, b) {
            (Value::Object(x), Value::Object(y)) => {
                for (k, va) in x {
                    let p = if path.is_empty() {
                        k.clone()
                    } else {
                        format!("{path}.{k}")
                    };
                    match y.get(k) {
                        Some(vb) => {
                            if let Some(d) = go(va, vb, &p) {
                                return Some(d);
                            }
                        }
                        None => return Some(format!("`{p}`: {va} vs (none)")),
                    }
                }
                y.keys()
                    .find(|k| !x.contains_key(*k))
                    .map(|k| format!("`{path}.{k}`: (none) vs {}", y[k]))
            }
            (Value::Array(x), Value::Array(y)) if x.len() == y.len() => x
                .iter()
                .zip(y)
                .enumerate()
                .find_map(|(i, (va, vb))| go(va, vb, &format!("{path}[{i}]"))),
            _ if a == b => None,
            _ => Some(format!("`{path}`: {a} vs {b}")),
        }
    }
    go(a, b, "")
}

fn check_seeds(seeds: &[u64], field: &str, at: &dyn Fn(&str, String) -> Error) -> Result<()> {
    for (i, s) in seeds.iter().enumerate() {
        if seeds[..i].contains(s) {
            return Err(at(
                &format!("{field}[{i}]"),
                format!("seed {s} is listed twice: list each seed once"),
            ));
        }
    }
    Ok(())
}

/// Whether the text sets `frames` inside `[train]` (serde's default hides that).
fn has_train_frames(text: &str) -> bool {
    let Ok(doc) = toml::from_str::<toml::Table>(text) else {
        return false;
    };
    doc.get("train")
        .and_then(|t| t.as_table())
        .is_some_and(|t| t.contains_key("frames"))
}

/// `i/n`: the `i`-th of `n` interleaved parts of the grid (1-based): grid index `k` belongs to
/// shard `i` iff `k % n == i - 1`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shard {
    /// 1..=count.
    pub index: usize,
    /// Number of shards.
    pub count: usize,
}

impl Shard {
    /// The whole grid.
    pub const ALL: Shard = Shard { index: 1, count: 1 };

    /// Whether grid index `k` belongs to this shard.
    pub fn contains(self, k: usize) -> bool {
        k % self.count == self.index - 1
    }
}

impl FromStr for Shard {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<Shard, String> {
        let bad = || format!("--shard '{s}': use i/n with 1 <= i <= n, e.g. --shard 1/3");
        let (i, n) = s.split_once('/').ok_or_else(bad)?;
        let index: usize = i.trim().parse().map_err(|_| bad())?;
        let count: usize = n.trim().parse().map_err(|_| bad())?;
        if index == 0 || count == 0 || index > count {
            return Err(bad());
        }
        Ok(Shard { index, count })
    }
}

impl fmt::Display for Shard {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

#[cfg(test)]
mod tests;
