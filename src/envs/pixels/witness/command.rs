//! `rewardbias witness`: its flags (clap; the doc comments are its `--help`) and the command:
//! [`super::pictures`] of a report, one SVG file each.

use std::path::PathBuf;

use crate::envs::pixels::FrameOpts;
use crate::error::{Error, Result};

/// `witness`' flags.
#[derive(clap::Args, Clone, Debug)]
pub struct Args {
    /// A report of `rewardbias verify --format json` (`-` for stdin).
    pub report: PathBuf,
    /// The directory to write one SVG per witness into (`<env>-<reward>.svg`).
    #[arg(short = 'o', long)]
    pub out: PathBuf,
    /// Pixels per cell side, 1..=256.
    #[arg(long, default_value_t = 32)]
    pub tile_size: usize,
}

/// `rewardbias witness`: the report read, every picture written, its path printed.
pub fn run(args: Args) -> Result<()> {
    let opts = FrameOpts {
        tile_size: args.tile_size,
        ..Default::default()
    };
    opts.check()
        .map_err(|e| Error::Usage(format!("--tile-size: {e}")))?;
    let text = if args.report.as_os_str() == "-" {
        std::io::read_to_string(std::io::stdin()).map_err(|e| Error::io("<stdin>", e))?
    } else {
        std::fs::read_to_string(&args.report).map_err(|e| Error::io(&args.report, e))?
    };
    let pics = super::pictures(&text, args.tile_size).map_err(|m| Error::Malformed {
        path: args.report.clone(),
        line: 1,
        field: m.split(':').next().unwrap_or("report").to_string(),
        message: format!("{m} (pass the output of `rewardbias verify --format json`)"),
    })?;
    std::fs::create_dir_all(&args.out).map_err(|e| Error::io(&args.out, e))?;
    for p in &pics {
        let path = args.out.join(&p.name);
        crate::fsutil::write(&path, p.svg.as_bytes())?;
        println!("{}", path.display());
    }
    if pics.is_empty() {
        eprintln!(
            "no witness in {}: every row succeeds",
            args.report.display()
        );
    }
    Ok(())
}
