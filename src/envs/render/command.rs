//! `rewardbias render`: its flags (clap; the doc comments are its `--help`) and the command:
//! the ASCII letters of [`super::after_reset`], or [`crate::envs::pixels`]' PNG frame or SVG.

use std::path::PathBuf;

use clap::ValueEnum;

use crate::envs::args::ENV_HELP;
use crate::envs::{pixels, Env, EnvKind, EnvSpec, Variant};
use crate::error::{Error, Result};

/// `render`'s flags.
#[derive(clap::Args, Clone, Debug)]
pub struct Args {
    /// The env (its `--help` is [`ENV_HELP`]).
    #[arg(long, help = ENV_HELP)]
    pub env: EnvKind,
    /// The seed passed to reset (0 ..= 2^64 - 1).
    #[arg(long)]
    pub seed: u64,
    /// Rules to follow (reference by default here, to compare with the Python package).
    #[arg(long, value_enum, default_value = "reference")]
    pub variant: Variant,
    /// `ascii` (the reference's letters), `png` (minigrid's RGB frame, pixel for pixel, with
    /// the agent's view highlighted) or `svg` (the same shapes as vector graphics).
    #[arg(long, value_enum, default_value = "ascii")]
    pub format: RenderFormat,
    /// Write to this file instead of stdout (needed for png).
    #[arg(short = 'o', long)]
    pub output: Option<PathBuf>,
    /// Pixels per cell side (png, svg), 1..=256.
    #[arg(long, default_value_t = 32)]
    pub tile_size: usize,
}

/// `render --format`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum RenderFormat {
    /// The reference's ASCII letters and the mission.
    Ascii,
    /// An RGB PNG of minigrid's frame.
    Png,
    /// An SVG of the layout.
    Svg,
}

impl Args {
    /// The frame options (`--tile-size` checked for the pictures; ASCII ignores it).
    pub fn options(&self) -> Result<pixels::FrameOpts> {
        let opts = pixels::FrameOpts {
            tile_size: self.tile_size,
            ..Default::default()
        };
        if self.format != RenderFormat::Ascii {
            opts.check()
                .map_err(|e| Error::Usage(format!("--tile-size: {e}")))?;
        }
        Ok(opts)
    }
}

/// `rewardbias render`: the layout after `reset(--seed)`, to `-o` or standard output.
pub fn run(args: Args) -> Result<()> {
    let opts = args.options()?;
    let spec = EnvSpec::new(args.env, args.variant);
    let bytes = match args.format {
        RenderFormat::Ascii => super::after_reset(spec, args.seed).into_bytes(),
        RenderFormat::Png | RenderFormat::Svg => {
            let mut env = Env::new(spec);
            env.reset(Some(args.seed));
            if args.format == RenderFormat::Png {
                if args.output.is_none() {
                    return Err(Error::Usage(
                        "--format png writes binary data: pass -o FILE.png".into(),
                    ));
                }
                let (rgb, (h, w)) = pixels::frame(&env.state, args.env.see_through_walls(), opts);
                pixels::png::encode_rgb(&rgb, w, h)
            } else {
                let caption = vec![env.mission()];
                pixels::svg::layout(&env.state, args.tile_size, &[], &caption).into_bytes()
            }
        }
    };
    crate::fsutil::write_or_print(args.output.as_deref(), &bytes)
}
