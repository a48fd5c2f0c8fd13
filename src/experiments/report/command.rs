//! `rewardbias report`: its flags as typed ([`Args`], clap; the doc comments are its `--help`)
//! and the command ([`run`]). Nothing to check before [`super::report`] reads the files, so
//! the flags are the options.

use std::path::PathBuf;

use crate::error::Result;

/// `report`'s flags as typed, and what [`super::report`] is asked to do.
#[derive(clap::Args, Clone, Debug)]
pub struct Args {
    /// The output directory of `rewardbias reproduce`.
    pub dir: PathBuf,
    /// The Markdown file: its generated section (between the markers) is replaced, the rest
    /// kept; created if missing.
    #[arg(short, long, default_value = "RESULTS.md")]
    pub output: PathBuf,
    /// The paper's Table 1 (a data file citing its source).
    #[arg(long, default_value = "scenarios/paper_table1.csv")]
    pub paper: PathBuf,
    /// Write committed results even from a binary built from a modified tree (for
    /// experiments: the section then names a `-dirty` commit).
    #[arg(long)]
    pub allow_dirty: bool,
}

/// `rewardbias report`: the section and plots written, then the warnings and what was written
/// on stderr.
///
/// # Errors
/// As [`super::report`].
pub fn run(args: Args) -> Result<()> {
    let out = super::report(&args)?;
    eprintln!("{}", out.describe());
    Ok(())
}
