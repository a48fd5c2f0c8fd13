//! The validated options of one verify run.

use crate::envs::{EnvKind, Variant};
use crate::error::{Error, Result};
use crate::rational::Gamma;
use crate::rewards::RewardFn;
use num_rational::BigRational;

/// How long an episode lasts in the analysis.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Horizon {
    /// Discounted, infinite horizon, time not part of the state (the paper's analysis).
    Infinite,
    /// The task's `max_steps`, with time in the state; truncation ends the episode.
    Episode,
    /// A fixed number of steps, with time in the state.
    Steps(u32),
}

impl Horizon {
    /// Parses `--horizon`: `infinite`, `episode` or a positive number of steps.
    pub fn parse(s: &str) -> Result<Horizon> {
        match s {
            "infinite" => Ok(Horizon::Infinite),
            "episode" => Ok(Horizon::Episode),
            n => match n.parse::<u32>() {
                Ok(n) if n > 0 => Ok(Horizon::Steps(n)),
                _ => Err(Error::Usage(format!(
                    "--horizon '{n}': use infinite, episode, or a positive number of steps"
                ))),
            },
        }
    }

    /// `infinite`, `episode` or the number.
    pub fn name(self) -> String {
        match self {
            Horizon::Infinite => "infinite".into(),
            Horizon::Episode => "episode".into(),
            Horizon::Steps(n) => n.to_string(),
        }
    }
}

/// Which actions the oracle discriminator calls expert.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum ExpertMode {
    /// The lowest-index action among the shortest-path actions (the planner's tie-break).
    #[value(help = "The lowest-index action among the optimal ones")]
    First,
    /// Every action on some shortest path.
    #[value(help = "Every optimal action")]
    All,
}

impl ExpertMode {
    /// `first` or `all`.
    pub fn name(self) -> &'static str {
        match self {
            ExpertMode::First => "first",
            ExpertMode::All => "all",
        }
    }
}

/// `--expert` (clap), for the commands that solve a task exactly.
#[derive(clap::Args, Clone, Debug)]
pub struct ExpertArg {
    /// Which shortest-path actions count as expert: the lowest-index one, or all of them.
    #[arg(long, value_enum, default_value = "first")]
    pub expert: ExpertMode,
}

/// Which state-action pairs the oracle discriminator scores as expert.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Discriminator {
    /// The expert's actions in every state (the paper's oracle): `D` depends on the action.
    #[value(help = "The expert's action in every state")]
    Action,
    /// Only the pairs the expert's trajectories visit from the exact initial distribution:
    /// GAIL's optimal discriminator against a learner that leaves the expert's support
    /// (an expert action in a state the expert never visits gets the non-expert value).
    #[value(help = "Only the state-action pairs the expert's trajectories visit")]
    Occupancy,
    /// GAIL's nominal equilibrium: D = 1/2 on the occupancy support (and on DAC's absorbing
    /// state), `--d-off` (or every value in (0, 1/2)) elsewhere ([`crate::verify::equilibrium`]).
    #[value(help = "D = 1/2 on the expert's occupancy support, --d-off elsewhere")]
    Equilibrium,
}

impl Discriminator {
    /// `action` or `occupancy`.
    pub fn name(self) -> &'static str {
        match self {
            Discriminator::Action => "action",
            Discriminator::Occupancy => "occupancy",
            Discriminator::Equilibrium => "equilibrium",
        }
    }
}

/// A user's per-pair table (`verify --reward-table`), read instead of the oracle.
#[derive(Clone, Debug)]
pub struct TableSource {
    /// The file (JSONL or CSV, ids of `states --pairs`).
    pub path: std::path::PathBuf,
    /// What its values are.
    pub kind: crate::rewards::table::TableKind,
    /// `--thresholds`: the thresholds in gamma even for a table outside
    /// [`crate::verify::table::thresholds_by_default`] (exact and complete, but a learned `D`
    /// on a large task takes minutes and gigabytes).
    pub thresholds: bool,
}

/// Validated options of one verify run.
#[derive(Clone, Debug)]
pub struct Options {
    /// Discount factor.
    pub gamma: Gamma,
    /// Tasks, in output order.
    pub envs: Vec<EnvKind>,
    /// Reward rows, in output order.
    pub rewards: Vec<RewardFn>,
    /// Rules.
    pub variant: Variant,
    /// Horizon semantics.
    pub horizon: Horizon,
    /// Expert tie-break.
    pub expert: ExpertMode,
    /// The oracle's reward magnitude R (and the constant rows' c).
    pub scale: BigRational,
    /// Imperfect discriminator: D = 1 - eps on expert actions, eps elsewhere.
    pub eps: Option<BigRational>,
    /// DAC's absorbing-state reward per step (default: the expert reward, as an oracle that
    /// recognises the expert's padded absorbing states would pay).
    pub dac_absorbing: Option<BigRational>,
    /// The oracle's support.
    pub discriminator: Discriminator,
    /// Solve under a user's table instead of an oracle.
    pub table: Option<TableSource>,
    /// `--d-off`: the equilibrium discriminator's value off the support, in (0, 1/2); `None`
    /// with the equilibrium discriminator: every value (the critical ones reported).
    pub d_off: Option<BigRational>,
}

impl Options {
    /// The defaults of `rewardbias verify` (all tasks, all rows, paper variant, infinite
    /// horizon, first-action expert, R = 1) at `gamma`: the options of
    /// [`Args::default`](super::command::Args), so they are declared once, in its flags.
    pub fn new(gamma: Gamma) -> Options {
        let defaults = super::command::Args::default()
            .options()
            .expect("verify's default flags are valid");
        Options { gamma, ..defaults }
    }
}

impl Options {
    /// The options of an oracle-discriminator, infinite-horizon analysis (what `claims` and
    /// `export` run): `envs` and `rewards` empty mean all of them.
    ///
    /// # Errors
    /// A requested reward without a finite oracle reward (FAIRL).
    pub fn oracle(
        gamma: Gamma,
        envs: Vec<EnvKind>,
        rewards: Vec<RewardFn>,
        variant: Variant,
        expert: ExpertMode,
    ) -> Result<Options> {
        let mut o = Options::new(gamma);
        if !envs.is_empty() {
            o.envs = envs;
        }
        if !rewards.is_empty() {
            o.rewards = rewards.clone();
        }
        o.variant = variant;
        o.expert = expert;
        o.check_rewards(&rewards)?;
        Ok(o)
    }

    /// Refuses a reward row the user `asked` for that these options cannot analyse: FAIRL
    /// without an imperfect discriminator (its oracle reward is infinite).
    pub fn check_rewards(&self, asked: &[RewardFn]) -> Result<()> {
        // The equilibrium discriminator's D is 1/2 or d_off, never 1: FAIRL is finite there.
        if asked.contains(&RewardFn::Fairl)
            && self.eps.is_none()
            && self.discriminator != Discriminator::Equilibrium
        {
            return Err(Error::Usage(
                "--reward fairl has no finite oracle-discriminator reward: add --eps (e.g. --eps 1/10)"
                    .into(),
            ));
        }
        Ok(())
    }
}
