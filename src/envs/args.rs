//! The env flags several commands flatten in (clap): `--env` and `--variant`.

use super::{EnvKind, Variant};

/// The help of every single `--env`.
pub const ENV_HELP: &str =
    "The env: empty, doorkey, distshift1, gotodoor, redbluedoors, or a gymnasium id";

/// `--env` and `--variant`: one task under the paper's rules unless told otherwise.
#[derive(clap::Args, Clone, Debug)]
pub struct Task {
    /// The task (its `--help` is [`ENV_HELP`]).
    #[arg(long, help = ENV_HELP)]
    pub env: EnvKind,
    /// Rules to follow.
    #[arg(long, value_enum, default_value = "paper")]
    pub variant: Variant,
}

/// `--env` (repeatable) and `--variant`: the tasks a command covers.
#[derive(clap::Args, Clone, Debug)]
pub struct Tasks {
    /// Tasks (repeatable); all five by default.
    #[arg(long)]
    pub env: Vec<EnvKind>,
    /// Rules to follow.
    #[arg(long, value_enum, default_value = "paper")]
    pub variant: Variant,
}
