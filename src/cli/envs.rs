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
}

pub(super) fn render(a: RenderArgs) -> Result<()> {
    let spec = EnvSpec::new(a.env, a.variant);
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
