//! `rewardbias conform`: its flags (clap; the doc comments are its `--help`) and the command.

use std::path::PathBuf;

use crate::envs::Variant;
use crate::error::Result;

/// `conform`'s flags.
#[derive(clap::Args, Clone, Debug)]
pub struct Args {
    /// Trace files in the format of docs/conformance.md (JSON Lines, one episode a line).
    #[arg(required = true)]
    pub files: Vec<PathBuf>,
    /// Check as this variant only (default: each episode's own `variant` field, reference
    /// when absent); a file of the other variant is one variant-mismatch line.
    #[arg(long, value_enum)]
    pub variant: Option<Variant>,
}

/// `rewardbias conform`: every file replayed and compared ([`super::run`]).
pub fn run(args: Args) -> Result<()> {
    super::run(&args.files, args.variant)
}
