//! A run's settings ([`RunSettings`]: everything that decides its results) and its completion
//! record ([`RunRecord`]: the settings plus where the code came from), the one type of each
//! that `config.toml` and `done.json` are written from and read into.
//!
//! The two files spell the same settings differently, and the committed runs fix both
//! spellings byte for byte: `done.json` names the hyperparameters `config` and the baseline row
//! `env-reward` ([`Row::name`]); `config.toml` (`train -o` only) names them `train` and the
//! baseline `env` ([`Row::config_name`]). [`RunSettings`] derives the first; the second is
//! written through a private view ([`RunSettings::to_toml`]) and read back by
//! [`RunSettings::from_toml`].

use std::path::Path;

use serde::{Deserialize, Serialize};

use super::super::scenario::Row;
use super::{files, COMMIT, NUMERICS_BEFORE_FIELD, UNKNOWN, VERSION};
use crate::error::{Error, Result};
use crate::gail::minigrid::RunSpec;
use crate::gail::GailConfig;
use crate::rational::Gamma;

/// One run's settings as its files record them: a [`RunSpec`] in the files' spelling.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunSettings {
    /// The env's short name.
    pub env: String,
    /// Env rules (`paper` or `reference`).
    pub variant: String,
    /// The row (`positive`, ..., `env-reward`).
    pub reward: Row,
    /// The run seed.
    pub seed: u64,
    /// Expert episodes (seeds 1,000,000 + i).
    pub demo_episodes: usize,
    /// Evaluation sizes.
    pub eval_episodes: Vec<usize>,
    /// Every hyperparameter.
    pub config: GailConfig,
}

impl RunSettings {
    /// The settings of `spec`.
    pub fn of(spec: &RunSpec) -> RunSettings {
        RunSettings {
            env: spec.env.short_name().to_string(),
            variant: spec.variant.name().to_string(),
            reward: Row::of(spec.reward),
            seed: spec.seed,
            demo_episodes: spec.demo_episodes,
            eval_episodes: spec.eval_episodes.clone(),
            config: spec.config.clone(),
        }
    }

    /// The learner's discount factor as the exact decimal it was configured with (0.99 is
    /// 99/100), for the exact analyses of the run.
    ///
    /// # Errors
    /// A gamma outside (0, 1) (a learner may train with 0 or 1), naming `done.json` in `dir`.
    pub fn gamma(&self, dir: &Path) -> Result<Gamma> {
        Gamma::of_double(self.config.gamma).map_err(|e| Error::Malformed {
            path: dir.join(files::DONE),
            line: 1,
            field: "config.gamma".into(),
            message: format!("{e}: re-run with a gamma in (0, 1)"),
        })
    }

    /// The text of `config.toml` (module docs: its own spelling).
    pub fn to_toml(&self) -> String {
        toml::to_string(&ConfigToml::from(self.clone())).expect("a run config serialises to TOML")
    }

    /// Reads the text of a `config.toml`.
    ///
    /// # Errors
    /// A malformed file or an unknown row, as TOML's message.
    pub fn from_toml(text: &str) -> std::result::Result<RunSettings, toml::de::Error> {
        toml::from_str::<ConfigToml>(text).map(RunSettings::from)
    }
}

/// `config.toml`'s spelling of [`RunSettings`] (module docs), field for field in its order.
#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct ConfigToml {
    env: String,
    variant: String,
    #[serde(with = "config_row")]
    reward: Row,
    seed: u64,
    demo_episodes: usize,
    eval_episodes: Vec<usize>,
    train: GailConfig,
}

impl From<RunSettings> for ConfigToml {
    fn from(s: RunSettings) -> Self {
        ConfigToml {
            env: s.env,
            variant: s.variant,
            reward: s.reward,
            seed: s.seed,
            demo_episodes: s.demo_episodes,
            eval_episodes: s.eval_episodes,
            train: s.config,
        }
    }
}

impl From<ConfigToml> for RunSettings {
    fn from(c: ConfigToml) -> Self {
        RunSettings {
            env: c.env,
            variant: c.variant,
            reward: c.reward,
            seed: c.seed,
            demo_episodes: c.demo_episodes,
            eval_episodes: c.eval_episodes,
            config: c.train,
        }
    }
}

/// A row in `config.toml`'s spelling ([`Row::config_name`], [`Row::from_config_name`]).
mod config_row {
    use serde::{Deserialize, Deserializer, Serializer};

    use super::Row;

    pub fn serialize<S: Serializer>(row: &Row, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(row.config_name())
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Row, D::Error> {
        let name = String::deserialize(d)?;
        Row::from_config_name(&name).map_err(serde::de::Error::custom)
    }
}

/// A run's completion marker `done.json`, written last by both `train -o` and `reproduce`:
/// its settings (everything that decides the run's results), plus where the code came from.
/// `--resume` trusts a run directory only if its marker equals the run's record except for
/// `version` and `commit` (a run finished by an older build is kept; `report` warns when the
/// runs of a directory come from different commits).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunRecord {
    /// The crate version of the binary that wrote the run ("unknown" in older runs).
    #[serde(default = "unknown")]
    pub version: String,
    /// The git commit of the binary that wrote the run ("unknown" in older runs or when built
    /// outside a git checkout).
    #[serde(default = "unknown")]
    pub commit: String,
    /// Which learner produced the files: `gail` (the real one) or `fake` (tests only).
    pub runner: String,
    /// The learner's numerics version ([`crate::gail::NUMERICS`]); runs from before the
    /// field read as 1. `report` and `diagnose` never mix versions ([`super::check_numerics`]).
    #[serde(default = "numerics_before_field")]
    pub numerics: u32,
    /// The run's settings, their fields at the top level of the file after the ones above.
    #[serde(flatten)]
    pub run: RunSettings,
}

fn unknown() -> String {
    UNKNOWN.to_string()
}

fn numerics_before_field() -> u32 {
    NUMERICS_BEFORE_FIELD
}

impl RunRecord {
    /// The record of the resolved run `spec`, played by `runner`.
    pub fn new(runner: &str, spec: &RunSpec) -> RunRecord {
        RunRecord {
            version: VERSION.to_string(),
            commit: COMMIT.to_string(),
            runner: runner.to_string(),
            numerics: crate::gail::NUMERICS,
            run: RunSettings::of(spec),
        }
    }

    /// Whether `self` and `other` describe the same run, whichever build wrote them.
    pub fn same_run(&self, other: &RunRecord) -> bool {
        let strip = |r: &RunRecord| RunRecord {
            version: String::new(),
            commit: String::new(),
            ..r.clone()
        };
        strip(self) == strip(other)
    }

    /// The text of `done.json`.
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).expect("a record serialises") + "\n"
    }
}
