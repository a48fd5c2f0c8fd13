//! What the command families share: the variant flag, value parsers, and writing output.

use std::io::Write;

use clap::ValueEnum;

use crate::envs::{EnvKind, Variant};
use crate::error::{Error, Result};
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

/// A spinner on stderr (hidden when stderr is not a terminal, e.g. in CI).
pub(super) fn progress_spinner() -> indicatif::ProgressBar {
    let bar = indicatif::ProgressBar::new_spinner();
    bar.set_draw_target(indicatif::ProgressDrawTarget::stderr());
    bar.enable_steady_tick(std::time::Duration::from_millis(120));
    bar
}

pub(super) fn print_out(text: &str) -> Result<()> {
    let mut out = std::io::stdout().lock();
    out.write_all(text.as_bytes())
        .and_then(|()| out.flush())
        .or_else(ignore_broken_pipe)
}

/// A closed pipe (`| head`) is the reader's choice, not an error.
pub(super) fn ignore_broken_pipe(e: std::io::Error) -> Result<()> {
    if e.kind() == std::io::ErrorKind::BrokenPipe {
        Ok(())
    } else {
        Err(Error::io("<stdout>", e))
    }
}

/// Writes `text` atomically to `path`, or to standard output without one.
pub(super) fn write_out(path: Option<&std::path::Path>, text: &str) -> Result<()> {
    match path {
        Some(p) => crate::fsutil::write(p, text.as_bytes()),
        None => print_out(text),
    }
}
