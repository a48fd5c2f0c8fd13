//! `rewardbias predict` as one call: its flags ([`Args`], clap; the doc comments are its
//! `--help`), their validation into [`Options`] (a [`Plan`]: budgets from a scenario's
//! `[envs]` frames and `[train]` batch size, one PPO update = one game step; step sizes from
//! its `[train]`), and [`run`], the rendering written atomically or printed.

use std::path::PathBuf;

use clap::builder::PossibleValue;

use super::game::Settings;
use super::{predict, render, Class, Format, Plan};
use crate::envs::{EnvKind, Variant};
use crate::error::{Error, Result};
use crate::experiments::scenario::{Row, Scenario};
use crate::rational::Gamma;
use crate::rewards::RewardFn;

/// The scenario whose budgets `predict` uses without `--scenario`.
pub const DEFAULT_SCENARIO: &str = include_str!("../../scenarios/table1.toml");

/// `--class`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ClassChoice {
    /// Tabular only.
    Tabular,
    /// Linear only.
    Linear,
    /// Both (tabular first).
    Both,
}

impl clap::ValueEnum for ClassChoice {
    fn value_variants<'a>() -> &'a [Self] {
        &[ClassChoice::Tabular, ClassChoice::Linear, ClassChoice::Both]
    }
    fn to_possible_value(&self) -> Option<PossibleValue> {
        Some(PossibleValue::new(match self {
            ClassChoice::Tabular => "tabular",
            ClassChoice::Linear => "linear",
            ClassChoice::Both => "both",
        }))
    }
}

/// `predict`'s flags.
#[derive(clap::Args, Clone, Debug)]
pub struct Args {
    /// A task (short name or gymnasium id); repeat for several. Default: the scenario's envs.
    #[arg(long = "env")]
    pub envs: Vec<String>,
    /// A GAIL reward row (`positive`, `dac-logit`, ...); repeat for several. Default: the
    /// scenario's GAIL rows (its `env-reward` baseline has no game and is left out).
    #[arg(long = "reward")]
    pub rewards: Vec<String>,
    /// Discount, strictly between 0 and 1 (a decimal or a fraction). Default: the scenario's.
    #[arg(long)]
    pub gamma: Option<String>,
    /// `paper` or `reference`. Default: the scenario's.
    #[arg(long)]
    pub variant: Option<Variant>,
    /// Function class of policy and discriminator.
    #[arg(long = "class", value_enum, default_value = "both")]
    pub class: ClassChoice,
    /// Output format.
    #[arg(long, value_enum, default_value = "table")]
    pub format: Format,
    /// Game steps for every env, instead of the scenario's budgets.
    #[arg(long)]
    pub steps: Option<u64>,
    /// The scenario whose budgets (`[envs.*] frames` / `[train]` batch size: one PPO update
    /// is one game step) and `[train]` settings the game uses. Default: the built-in
    /// scenarios/table1.toml.
    #[arg(long)]
    pub scenario: Option<PathBuf>,
    /// Write to this file (atomically) instead of standard output.
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    /// Play the game on your own deterministic MDP file (docs/mdp-format.md) instead of the
    /// tasks; needs --steps. The linear class's features come from the file's
    /// `observations` (docs/predict.md).
    #[arg(long)]
    pub mdp: Option<PathBuf>,
}

/// `predict`'s validated options: what to play, how to render it, where to write it.
#[derive(Clone, Debug)]
pub struct Options {
    /// The cells to play and their settings.
    pub plan: Plan,
    /// Output format.
    pub format: Format,
    /// The output file (`None`: standard output).
    pub output: Option<PathBuf>,
}

impl Args {
    /// The flags with every default: all of table1, as JSON.
    pub fn table1() -> Args {
        Args {
            envs: Vec::new(),
            rewards: Vec::new(),
            gamma: None,
            variant: None,
            class: ClassChoice::Both,
            format: Format::Json,
            steps: None,
            scenario: None,
            output: None,
            mdp: None,
        }
    }

    /// Validates the flags into [`Options`].
    ///
    /// # Errors
    /// [`Error::Usage`] (one line, naming the fix) for an unknown env or row, a row without a
    /// discriminator (`env-reward`), a budget of 0, a gamma outside (0, 1), an env the
    /// scenario has no budget for; the scenario file's own errors.
    pub fn options(self) -> Result<Options> {
        let plan = self.plan()?;
        Ok(Options {
            plan,
            format: self.format,
            output: self.output,
        })
    }

    /// Resolves the flags into a plan (errors as [`Args::options`]).
    fn plan(&self) -> Result<Plan> {
        let scenario = match &self.scenario {
            Some(p) => Scenario::load(p)?,
            None => Scenario::parse(
                DEFAULT_SCENARIO,
                std::path::Path::new("scenarios/table1.toml"),
            )?,
        };
        let train = &scenario.file.train;
        let (gamma, gamma_exact) = self.gamma_of(&scenario)?;
        if self.steps == Some(0) {
            return Err(Error::Usage(
                "--steps 0: the budget must be at least 1 game step; pass --steps N with N >= 1"
                    .into(),
            ));
        }
        let rows = self.rows_of(&scenario)?;
        let (envs, mdp) = match &self.mdp {
            None => (self.envs_of(&scenario)?, None),
            Some(p) => (Vec::new(), Some(self.file_of(p)?)),
        };
        let classes = match self.class {
            ClassChoice::Tabular => vec![Class::Tabular],
            ClassChoice::Linear => vec![Class::Linear],
            ClassChoice::Both => vec![Class::Tabular, Class::Linear],
        };
        Ok(Plan {
            gamma,
            gamma_exact,
            variant: self.variant.unwrap_or(scenario.file.variant),
            envs,
            rows,
            classes,
            settings: Settings {
                gamma,
                eta: train.clip_coef,
                clip: train.clip_coef,
                disc_learning_rate: train.disc_learning_rate,
                disc_adam_eps: train.disc_adam_eps,
                disc_steps: train.disc_steps,
                budget: 0,
            },
            mdp,
            budgets: match self.steps {
                Some(n) => format!("--steps {n}"),
                None => format!("scenario {}", scenario.name()),
            },
        })
    }

    /// `--gamma` (else the scenario's), as a double and exactly.
    fn gamma_of(&self, scenario: &Scenario) -> Result<(f64, Gamma)> {
        let gamma_text = self
            .gamma
            .clone()
            .unwrap_or_else(|| format!("{}", scenario.file.train.gamma));
        let gamma_exact = Gamma::parse(&gamma_text).map_err(|e| {
            Error::Usage(format!(
                "--gamma {gamma_text}: {e}; pass a discount strictly between 0 and 1, e.g. --gamma 0.99"
            ))
        })?;
        let gamma = crate::rational::to_f64(gamma_exact.get());
        if !(gamma > 0.0 && gamma < 1.0) {
            return Err(Error::Usage(format!(
                "--gamma {gamma_text} is outside (0, 1); pass a discount strictly between 0 and 1"
            )));
        }
        Ok((gamma, gamma_exact))
    }

    /// The `--reward` rows (else the scenario's GAIL rows).
    fn rows_of(&self, scenario: &Scenario) -> Result<Vec<RewardFn>> {
        let rows: Vec<RewardFn> = if self.rewards.is_empty() {
            scenario.rows.iter().filter_map(|r| r.reward()).collect()
        } else {
            let mut v = Vec::new();
            for r in &self.rewards {
                match r.parse::<Row>().map_err(|e| Error::Usage(format!("--reward {r}: {e}")))? {
                    Row::EnvReward => {
                        return Err(Error::Usage(
                            "--reward env-reward has no discriminator, so there is no GAIL game to play; pass a GAIL row (positive, const-positive, negative, const-negative, dac, neutral, dac-logit, ...)".into(),
                        ))
                    }
                    Row::Gail(g) => v.push(g),
                }
            }
            v
        };
        if rows.is_empty() {
            return Err(Error::Usage(
                "no GAIL row to play (the scenario lists none); pass --reward ROW".into(),
            ));
        }
        Ok(rows)
    }

    /// `--mdp`'s file with the `--steps` budget.
    fn file_of(&self, p: &std::path::Path) -> Result<(super::file::FileTask, u64)> {
        if !self.envs.is_empty() {
            return Err(Error::Usage(format!(
                "--mdp {}: the file is the env: drop --env",
                p.display()
            )));
        }
        let Some(steps) = self.steps else {
            return Err(Error::Usage(format!(
                "--mdp {}: a file has no scenario budget; pass --steps N (game steps, one per PPO update)",
                p.display()
            )));
        };
        let f = super::file::load(p)?;
        if f.n_features.is_none() && self.class != ClassChoice::Tabular {
            return Err(Error::Usage(format!(
                "--mdp {}: the file has no `observations`, which the linear class's features come from; add per-state `observations` to the file, or pass --class tabular",
                p.display()
            )));
        }
        Ok((f, steps))
    }

    /// The `--env` tasks (else the scenario's) with their budgets in game steps.
    fn envs_of(&self, scenario: &Scenario) -> Result<Vec<(EnvKind, u64)>> {
        let kinds: Vec<EnvKind> = if self.envs.is_empty() {
            scenario.envs.iter().map(|p| p.env).collect()
        } else {
            self.envs
                .iter()
                .map(|e| {
                    e.parse::<EnvKind>()
                        .map_err(|m| Error::Usage(format!("--env {e}: {m}")))
                })
                .collect::<Result<_>>()?
        };
        let mut envs = Vec::new();
        for k in kinds {
            let budget = match self.steps {
                Some(n) => n,
                None => {
                    let p = scenario.plan(k).ok_or_else(|| {
                        Error::Usage(format!(
                            "--env {}: scenario `{}` has no budget for it; add [envs.{}] to the scenario or pass --steps N",
                            k.short_name(),
                            scenario.name(),
                            k.short_name()
                        ))
                    })?;
                    p.config.num_updates(p.config.frames)
                }
            };
            if budget == 0 {
                return Err(Error::Usage(format!(
                    "{}: a budget of 0 game steps; give the env at least one PPO update of frames, or pass --steps N",
                    k.short_name()
                )));
            }
            envs.push((k, budget));
        }
        Ok(envs)
    }
}

/// `rewardbias predict`: every cell of the plan played and rendered.
///
/// # Errors
/// As [`Args::options`] and [`predict`]; an output that cannot be written.
pub fn run(args: Args) -> Result<()> {
    let opts = args.options()?;
    if let Some(o) = &opts.output {
        crate::fsutil::check_writable(o)?;
    }
    let p = predict(&opts.plan)?;
    let text = render(&p, opts.format);
    crate::fsutil::write_or_print(opts.output.as_deref(), text.as_bytes())
}
