//! What the command families share: the argument groups several commands flatten in, the value
//! enums of library types, and the value parsers.

use std::path::PathBuf;

use clap::ValueEnum;

use crate::envs::{EnvKind, Variant};
use crate::rewards::RewardFn;
use crate::verify::ExpertMode;

/// The help of every single `--env`.
pub(super) const ENV_HELP: &str =
    "The env: empty, doorkey, distshift1, gotodoor, redbluedoors, or a gymnasium id";

/// `--env` and `--variant`: one task under the paper's rules unless told otherwise.
#[derive(clap::Args, Debug)]
pub(super) struct Task {
    #[arg(long, value_parser = parse_env, help = ENV_HELP)]
    pub env: EnvKind,
    /// Rules to follow.
    #[arg(long, value_enum, default_value = "paper")]
    pub variant: VariantArg,
}

/// `--env` (repeatable) and `--variant`: the tasks a command covers.
#[derive(clap::Args, Debug)]
pub(super) struct Tasks {
    /// Tasks (repeatable); all five by default.
    #[arg(long, value_parser = parse_env)]
    pub env: Vec<EnvKind>,
    /// Rules to follow.
    #[arg(long, value_enum, default_value = "paper")]
    pub variant: VariantArg,
}

/// `--expert`, for the commands that solve the task exactly.
#[derive(clap::Args, Debug)]
pub(super) struct Expert {
    /// Which shortest-path actions count as expert: the lowest-index one, or all of them.
    #[arg(long, value_enum, default_value = "first")]
    expert: ExpertArg,
}

impl Expert {
    pub fn mode(&self) -> ExpertMode {
        match self.expert {
            ExpertArg::First => ExpertMode::First,
            ExpertArg::All => ExpertMode::All,
        }
    }
}

/// `-o`, for the commands that print to standard output without it.
#[derive(clap::Args, Debug)]
pub(super) struct MaybeOutput {
    /// Write to this file (atomically) instead of standard output.
    #[arg(short, long)]
    pub output: Option<PathBuf>,
}

/// The env variant.
#[derive(Clone, Copy, Debug, ValueEnum)]
pub(super) enum VariantArg {
    /// The paper authors' fork (docs/protocol.md §1).
    Paper,
    /// minigrid 3.2.0 exactly.
    Reference,
}

impl From<VariantArg> for Variant {
    fn from(v: VariantArg) -> Variant {
        match v {
            VariantArg::Paper => Variant::Paper,
            VariantArg::Reference => Variant::Reference,
        }
    }
}

#[derive(Clone, Copy, Debug, ValueEnum)]
enum ExpertArg {
    /// The lowest-index action among the optimal ones.
    First,
    /// Every optimal action.
    All,
}

pub(super) fn parse_env(s: &str) -> std::result::Result<EnvKind, String> {
    s.parse()
}

pub(super) fn parse_reward(s: &str) -> std::result::Result<RewardFn, String> {
    s.parse::<RewardFn>().map_err(|e| e.to_string())
}
