//! What the command families share: the variant flag and the value parsers.

use clap::ValueEnum;

use crate::envs::{EnvKind, Variant};
use crate::rewards::RewardFn;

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

pub(super) fn parse_env(s: &str) -> std::result::Result<EnvKind, String> {
    s.parse()
}

pub(super) fn parse_reward(s: &str) -> std::result::Result<RewardFn, String> {
    s.parse::<RewardFn>().map_err(|e| e.to_string())
}
