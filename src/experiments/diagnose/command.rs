//! `rewardbias diagnose` as one call: its flags ([`Args`], clap; the doc comments are its `--help`) and
//! the command's steps around [`diagnose`] (the output checked writable before hours of
//! solving, a progress bar, the rendering written atomically or printed).

use std::path::PathBuf;

use super::{count_checkpoints, diagnose, render, Format};
use crate::error::Result;

/// `diagnose`'s flags.
#[derive(clap::Args, Clone, Debug)]
pub struct Args {
    /// Run directories (`train -o DIR`, `runs/<env>/<row>/seed<S>` of a reproduce output) or
    /// whole reproduce output directories.
    #[arg(required = true)]
    pub dirs: Vec<PathBuf>,
    /// Output format.
    #[arg(long, value_enum, default_value = "table")]
    pub format: Format,
    /// Write to this file (atomically) instead of standard output.
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    /// Write committed results even from a binary built from a modified tree (for
    /// experiments: the file then names a `-dirty` commit).
    #[arg(long)]
    pub allow_dirty: bool,
    /// No-op, kept for compatibility: `optimum_episode` is always computed.
    #[arg(long, hide = true)]
    pub episode: bool,
}

/// `rewardbias diagnose`: every checkpoint under `args.dirs` diagnosed, rendered in
/// `args.format`, written to `args.output` or standard output. Nothing to check before the
/// files are read, so the flags are the options.
///
/// # Errors
/// An output that cannot be written (before any solving); as [`diagnose`].
pub fn run(args: Args) -> Result<()> {
    if let Some(o) = &args.output {
        crate::provenance::check_clean(crate::experiments::run_files::COMMIT, o, args.allow_dirty)
            .map_err(crate::error::Error::Usage)?;
        crate::fsutil::check_writable(o)?;
    }
    let bar = crate::progress::bar(
        count_checkpoints(&args.dirs),
        "diagnose [{bar:30}] {pos}/{len} checkpoints, ETA {eta}",
    );
    let d = diagnose(&args.dirs, &|n| bar.inc(n));
    bar.finish_and_clear();
    let text = render(&d?, args.format);
    crate::fsutil::write_or_print(args.output.as_deref(), text.as_bytes())
}
