//! `conform`, `states`, `render`, `bench` and `demos`: the environments.

use std::path::PathBuf;

use clap::ValueEnum;

use super::common::{MaybeOutput, Task, Tasks, ENV_HELP};
use crate::envs::initial_states::{self, ListFormat};
use crate::envs::{EnvKind, EnvSpec, Variant};
use crate::error::{Error, Result};
use crate::mdp::pairs::{Pairs, PairsFormat};

#[derive(clap::Args, Debug)]
pub(super) struct ConformArgs {
    /// Trace files in the format of docs/conformance.md (JSON Lines, one episode a line).
    #[arg(required = true)]
    files: Vec<PathBuf>,
    /// Check as this variant only (default: each episode's own `variant` field, reference
    /// when absent); a file of the other variant is one variant-mismatch line.
    #[arg(long, value_enum)]
    variant: Option<Variant>,
}

pub(super) fn conform(a: ConformArgs) -> Result<()> {
    crate::conform::run(&a.files, a.variant)
}

#[derive(Clone, Copy, Debug, ValueEnum)]
enum StatesFormat {
    /// One JSON object a line.
    Jsonl,
    /// CSV with a header; the grid is a JSON string (initial states only).
    Csv,
    /// numpy's .npz arrays (with --pairs; needs -o).
    Npz,
    /// With --pairs: the merged MDP `verify` solves, as a finite-MDP file of
    /// docs/mdp-format.md (`verify --mdp FILE` reads it back).
    Mdp,
}

#[derive(clap::Args, Debug)]
pub(super) struct StatesArgs {
    #[arg(long, help = ENV_HELP)]
    env: EnvKind,
    /// Rules to follow: reference by default for the initial states (to compare with the
    /// Python package), paper with --pairs (as `verify`, whose --reward-table reads the ids).
    #[arg(long, value_enum)]
    variant: Option<Variant>,
    /// Output format.
    #[arg(long, value_enum, default_value = "jsonl")]
    format: StatesFormat,
    /// Print only the number of initial states (with --pairs: of pairs).
    #[arg(long)]
    count: bool,
    /// Every reachable state-action pair instead of the initial states (docs/pairs.md).
    #[arg(long)]
    pairs: bool,
    #[command(flatten)]
    out: MaybeOutput,
}

/// `states`: the flags checked together first (`--count` overrides `--format`), then one
/// listing or count.
pub(super) fn states(a: StatesArgs) -> Result<()> {
    let out = a.out.output.as_deref();
    let usage = |m: &str| Err(Error::Usage(m.into()));
    if a.pairs && matches!(a.format, StatesFormat::Mdp) && !a.count {
        let spec = EnvSpec::new(a.env, a.variant.unwrap_or(Variant::Paper));
        let m = crate::mdpfile::write::from_task(&crate::mdp::builder::build(spec));
        let text = crate::mdpfile::write::to_json(&m);
        return crate::fsutil::write_or_print(out, text.as_bytes());
    }
    if a.pairs {
        let format =
            match a.format {
                _ if a.count => None,
                StatesFormat::Jsonl => Some(PairsFormat::Jsonl),
                StatesFormat::Npz if out.is_some() => Some(PairsFormat::Npz),
                StatesFormat::Npz => {
                    return usage("--format npz writes a binary archive: add -o FILE.npz")
                }
                StatesFormat::Mdp => None,
                StatesFormat::Csv => return usage(
                    "--pairs writes jsonl or npz: use --format jsonl or --format npz -o FILE.npz",
                ),
            };
        let pairs = Pairs::build(EnvSpec::new(a.env, a.variant.unwrap_or(Variant::Paper)));
        return match format {
            None => Ok(println!("{}", pairs.n_pairs())),
            Some(f) => pairs.write_to(f, out),
        };
    }
    let format = match a.format {
        _ if a.count => None,
        StatesFormat::Jsonl => Some(ListFormat::Jsonl),
        StatesFormat::Csv => Some(ListFormat::Csv),
        StatesFormat::Npz | StatesFormat::Mdp => {
            return usage(
                "--format npz and mdp are for --pairs; list initial states as jsonl or csv",
            )
        }
    };
    let spec = EnvSpec::new(a.env, a.variant.unwrap_or(Variant::Reference));
    match format {
        None => Ok(println!("{}", initial_states::count(spec))),
        Some(f) => crate::fsutil::write_or_print(out, &initial_states::listing(spec, f)),
    }
}

#[derive(clap::Args, Debug)]
pub(super) struct RenderArgs {
    #[arg(long, help = ENV_HELP)]
    env: EnvKind,
    /// The seed passed to reset (0 ..= 2^64 - 1).
    #[arg(long)]
    seed: u64,
    /// Rules to follow (reference by default here, to compare with the Python package).
    #[arg(long, value_enum, default_value = "reference")]
    variant: Variant,
    /// `ascii` (the reference's letters), `png` (minigrid's RGB frame, pixel for pixel, with
    /// the agent's view highlighted) or `svg` (the same shapes as vector graphics).
    #[arg(long, value_enum, default_value = "ascii")]
    format: RenderFormat,
    /// Write to this file instead of stdout (needed for png).
    #[arg(short = 'o', long)]
    output: Option<PathBuf>,
    /// Pixels per cell side (png, svg), 1..=256.
    #[arg(long, default_value_t = 32)]
    tile_size: usize,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
enum RenderFormat {
    /// The reference's ASCII letters and the mission.
    Ascii,
    /// An RGB PNG of minigrid's frame.
    Png,
    /// An SVG of the layout.
    Svg,
}

pub(super) fn render(a: RenderArgs) -> Result<()> {
    use crate::envs::pixels;
    let spec = EnvSpec::new(a.env, a.variant);
    let opts = pixels::FrameOpts {
        tile_size: a.tile_size,
        ..Default::default()
    };
    if a.format != RenderFormat::Ascii {
        opts.check()
            .map_err(|e| Error::Usage(format!("--tile-size: {e}")))?;
    }
    let bytes = match a.format {
        RenderFormat::Ascii => crate::envs::render::after_reset(spec, a.seed).into_bytes(),
        RenderFormat::Png | RenderFormat::Svg => {
            let mut env = crate::envs::Env::new(spec);
            env.reset(Some(a.seed));
            if a.format == RenderFormat::Png {
                if a.output.is_none() {
                    return Err(Error::Usage(
                        "--format png writes binary data: pass -o FILE.png".into(),
                    ));
                }
                let (rgb, (h, w)) = pixels::frame(&env.state, a.env.see_through_walls(), opts);
                pixels::png::encode_rgb(&rgb, w, h)
            } else {
                let caption = vec![env.mission()];
                pixels::svg::layout(&env.state, a.tile_size, &[], &caption).into_bytes()
            }
        }
    };
    crate::fsutil::write_or_print(a.output.as_deref(), &bytes)
}

#[derive(clap::Args, Debug)]
pub(super) struct WitnessArgs {
    /// A report of `rewardbias verify --format json` (`-` for stdin).
    report: PathBuf,
    /// The directory to write one SVG per witness into (`<env>-<reward>.svg`).
    #[arg(short = 'o', long)]
    out: PathBuf,
    /// Pixels per cell side, 1..=256.
    #[arg(long, default_value_t = 32)]
    tile_size: usize,
}

pub(super) fn witness(a: WitnessArgs) -> Result<()> {
    use crate::envs::pixels;
    let opts = pixels::FrameOpts {
        tile_size: a.tile_size,
        ..Default::default()
    };
    opts.check()
        .map_err(|e| Error::Usage(format!("--tile-size: {e}")))?;
    let text = if a.report.as_os_str() == "-" {
        std::io::read_to_string(std::io::stdin()).map_err(|e| Error::io("<stdin>", e))?
    } else {
        std::fs::read_to_string(&a.report).map_err(|e| Error::io(&a.report, e))?
    };
    let pics = pixels::witness::pictures(&text, a.tile_size).map_err(|m| Error::Malformed {
        path: a.report.clone(),
        line: 1,
        field: m.split(':').next().unwrap_or("report").to_string(),
        message: format!("{m} (pass the output of `rewardbias verify --format json`)"),
    })?;
    std::fs::create_dir_all(&a.out).map_err(|e| Error::io(&a.out, e))?;
    for p in &pics {
        let path = a.out.join(&p.name);
        crate::fsutil::write(&path, p.svg.as_bytes())?;
        println!("{}", path.display());
    }
    if pics.is_empty() {
        eprintln!("no witness in {}: every row succeeds", a.report.display());
    }
    Ok(())
}

#[derive(Clone, Copy, Debug, ValueEnum)]
enum BenchFormat {
    /// Aligned columns for a person.
    Table,
    /// A JSON list of {env, variant, encode, steps_per_sec, resets_per_sec}.
    Json,
}

#[derive(clap::Args, Debug)]
pub(super) struct BenchArgs {
    #[command(flatten)]
    tasks: Tasks,
    /// Seconds per measurement.
    #[arg(long, default_value_t = 1.0)]
    seconds: f64,
    /// Output format.
    #[arg(long, value_enum, default_value = "table")]
    format: BenchFormat,
}

pub(super) fn bench(a: BenchArgs) -> Result<()> {
    let table = matches!(a.format, BenchFormat::Table);
    let (envs, variant) = (&a.tasks.env, a.tasks.variant);
    crate::bench::measure(envs, variant, a.seconds, table, &mut |line| {
        println!("{line}")
    })
}

#[derive(clap::Args, Debug)]
pub(super) struct DemosArgs {
    #[command(flatten)]
    task: Task,
    /// Number of (successful) episodes, from seeds 1000000, 1000001, ...
    #[arg(short = 'n', long = "episodes", default_value_t = 1000)]
    episodes: usize,
    /// The JSONL file to write (atomically); format in `gail::minigrid::demos`.
    #[arg(short, long)]
    output: PathBuf,
}

pub(super) fn demos(a: DemosArgs) -> Result<()> {
    let spec = EnvSpec::new(a.task.env, a.task.variant);
    crate::gail::minigrid::demos::write_expert_jsonl(spec, a.episodes, &a.output)
}
