//! `conform`, `states`, `render`, `bench` and `demos`: the environments.

use std::io::Write;
use std::path::PathBuf;

use clap::ValueEnum;

use super::common::{parse_env, VariantArg};
use crate::envs::{initial_states, EnvKind, EnvSpec, Variant};
use crate::error::{Error, Result};

#[derive(clap::Args, Debug)]
pub(super) struct ConformArgs {
    /// Trace files in the format of docs/conformance.md (JSON Lines, one episode a line).
    #[arg(required = true)]
    files: Vec<PathBuf>,
    /// Check as this variant only (default: each episode's own `variant` field, reference
    /// when absent); a file of the other variant is one variant-mismatch line.
    #[arg(long, value_enum)]
    variant: Option<VariantArg>,
}

pub(super) fn conform(a: ConformArgs) -> Result<()> {
    let stdout = std::io::stdout();
    let total = crate::conform::check_files(&a.files, a.variant.map(Variant::from), &mut |line| {
        let _ = writeln!(stdout.lock(), "{line}");
    });
    println!("{total}");
    if total.failed > 0 {
        return Err(Error::Other(String::new()));
    }
    Ok(())
}

#[derive(Clone, Copy, Debug, ValueEnum)]
enum StatesFormat {
    /// One JSON object a line.
    Jsonl,
    /// CSV with a header; the grid is a JSON string (initial states only).
    Csv,
    /// numpy's .npz arrays (with --pairs; needs -o).
    Npz,
}

#[derive(clap::Args, Debug)]
pub(super) struct StatesArgs {
    /// The env: empty, doorkey, distshift1, gotodoor, redbluedoors, or a gymnasium id.
    #[arg(long, value_parser = parse_env)]
    env: EnvKind,
    /// Rules to follow: reference by default for the initial states (to compare with the
    /// Python package), paper with --pairs (as `verify`, whose --reward-table reads the ids).
    #[arg(long, value_enum)]
    variant: Option<VariantArg>,
    /// Output format.
    #[arg(long, value_enum, default_value = "jsonl")]
    format: StatesFormat,
    /// Print only the number of initial states (with --pairs: of pairs).
    #[arg(long)]
    count: bool,
    /// Every reachable state-action pair instead of the initial states (docs/pairs.md).
    #[arg(long)]
    pairs: bool,
    /// Write to this file (atomically) instead of standard output.
    #[arg(short, long)]
    output: Option<std::path::PathBuf>,
}

pub(super) fn states(a: StatesArgs) -> Result<()> {
    if a.pairs {
        return pairs(a);
    }
    let variant = a.variant.unwrap_or(VariantArg::Reference);
    let spec = EnvSpec::new(a.env, variant.into());
    if a.count {
        println!("{}", initial_states::count(spec));
        return Ok(());
    }
    let format = match a.format {
        StatesFormat::Jsonl => initial_states::ListFormat::Jsonl,
        StatesFormat::Csv => initial_states::ListFormat::Csv,
        StatesFormat::Npz => {
            return Err(Error::Usage(
                "--format npz is for --pairs; list initial states as jsonl or csv".into(),
            ))
        }
    };
    let text = initial_states::listing(spec, format);
    crate::fsutil::write_or_print(a.output.as_deref(), &text)
}

/// `states --pairs`: every reachable state-action pair of the task, in id order.
fn pairs(a: StatesArgs) -> Result<()> {
    let variant = a.variant.unwrap_or(VariantArg::Paper);
    let pairs = crate::mdp::pairs::Pairs::build(EnvSpec::new(a.env, variant.into()));
    if a.count {
        println!("{}", pairs.n_pairs());
        return Ok(());
    }
    let mut buf = std::io::Cursor::new(Vec::new());
    let name = a
        .output
        .as_deref()
        .map_or("<stdout>".into(), |p| p.display().to_string());
    match a.format {
        StatesFormat::Jsonl => pairs.write_jsonl(&mut buf),
        StatesFormat::Npz if a.output.is_some() => pairs.write_npz(&mut buf),
        StatesFormat::Npz => {
            return Err(Error::Usage(
                "--format npz writes a binary archive: add -o FILE.npz".into(),
            ))
        }
        StatesFormat::Csv => {
            return Err(Error::Usage(
                "--pairs writes jsonl or npz: use --format jsonl or --format npz -o FILE.npz"
                    .into(),
            ))
        }
    }
    .map_err(|e| Error::io(&name, e))?;
    crate::fsutil::write_or_print(a.output.as_deref(), buf.get_ref())
}

#[derive(clap::Args, Debug)]
pub(super) struct RenderArgs {
    /// The env: empty, doorkey, distshift1, gotodoor, redbluedoors, or a gymnasium id.
    #[arg(long, value_parser = parse_env)]
    env: EnvKind,
    /// The seed passed to reset (0 ..= 2^64 - 1).
    #[arg(long)]
    seed: u64,
    /// Rules to follow (reference by default here, to compare with the Python package).
    #[arg(long, value_enum, default_value = "reference")]
    variant: VariantArg,
}

pub(super) fn render(a: RenderArgs) -> Result<()> {
    let spec = EnvSpec::new(a.env, a.variant.into());
    crate::fsutil::print(crate::envs::render::after_reset(spec, a.seed).as_bytes())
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
    /// Envs to measure (repeatable); all five by default.
    #[arg(long, value_parser = parse_env)]
    env: Vec<EnvKind>,
    /// Rules to follow.
    #[arg(long, value_enum, default_value = "paper")]
    variant: VariantArg,
    /// Seconds per measurement.
    #[arg(long, default_value_t = 1.0)]
    seconds: f64,
    /// Output format.
    #[arg(long, value_enum, default_value = "table")]
    format: BenchFormat,
}

pub(super) fn bench(a: BenchArgs) -> Result<()> {
    let table = matches!(a.format, BenchFormat::Table);
    crate::bench::measure(&a.env, a.variant.into(), a.seconds, table, &mut |line| {
        println!("{line}");
    })
}

#[derive(clap::Args, Debug)]
pub(super) struct DemosArgs {
    /// The env: empty, doorkey, distshift1, gotodoor, redbluedoors, or a gymnasium id.
    #[arg(long, value_parser = parse_env)]
    env: EnvKind,
    /// Rules to follow.
    #[arg(long, value_enum, default_value = "paper")]
    variant: VariantArg,
    /// Number of (successful) episodes, from seeds 1000000, 1000001, ...
    #[arg(short = 'n', long = "episodes", default_value_t = 1000)]
    episodes: usize,
    /// The JSONL file to write (atomically); format in `gail::minigrid::demos`.
    #[arg(short, long)]
    output: PathBuf,
}

pub(super) fn demos(a: DemosArgs) -> Result<()> {
    crate::fsutil::check_writable(&a.output)?;
    let spec = EnvSpec::new(a.env, a.variant.into());
    let eps = crate::gail::minigrid::demos::expert_episodes(spec, a.episodes);
    crate::gail::minigrid::demos::write_jsonl(&a.output, &eps)
}
