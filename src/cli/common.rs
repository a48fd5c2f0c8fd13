//! The argument groups several commands flatten in.

use std::path::PathBuf;

use crate::envs::{EnvKind, Variant};
use crate::verify::ExpertMode;

/// The help of every single `--env`.
pub(super) const ENV_HELP: &str =
    "The env: empty, doorkey, distshift1, gotodoor, redbluedoors, or a gymnasium id";

/// `--env` and `--variant`: one task under the paper's rules unless told otherwise.
#[derive(clap::Args, Debug)]
pub(super) struct Task {
    #[arg(long, help = ENV_HELP)]
    pub env: EnvKind,
    /// Rules to follow.
    #[arg(long, value_enum, default_value = "paper")]
    pub variant: Variant,
}

/// `--env` (repeatable) and `--variant`: the tasks a command covers.
#[derive(clap::Args, Debug)]
pub(super) struct Tasks {
    /// Tasks (repeatable); all five by default.
    #[arg(long)]
    pub env: Vec<EnvKind>,
    /// Rules to follow.
    #[arg(long, value_enum, default_value = "paper")]
    pub variant: Variant,
}

/// `--expert`, for the commands that solve the task exactly.
#[derive(clap::Args, Debug)]
pub(super) struct Expert {
    /// Which shortest-path actions count as expert: the lowest-index one, or all of them.
    #[arg(long, value_enum, default_value = "first")]
    pub expert: ExpertMode,
}

/// `-o`, for the commands that print to standard output without it.
#[derive(clap::Args, Debug)]
pub(super) struct MaybeOutput {
    /// Write to this file (atomically) instead of standard output.
    #[arg(short, long)]
    pub output: Option<PathBuf>,
}
