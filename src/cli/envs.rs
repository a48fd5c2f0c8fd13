//! `conform`, `states`, `render`, `bench` and `demos`: the environments.

use std::io::Write;
use std::path::PathBuf;

use clap::ValueEnum;

use super::common::{ignore_broken_pipe, parse_env, VariantArg};
use crate::envs::{initial_states, Env, EnvKind, EnvSpec};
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
    let mut total = crate::conform::Summary::default();
    let stdout = std::io::stdout();
    for f in &a.files {
        let mut out = stdout.lock();
        match crate::conform::check_file(
            f,
            a.variant.map(crate::envs::Variant::from),
            &mut |line| {
                let _ = writeln!(out, "{line}");
            },
        ) {
            Ok(s) => {
                total.passed += s.passed;
                total.failed += s.failed;
            }
            Err(e) => {
                // An unreadable file counts as one failure; the others are still checked.
                let _ = writeln!(out, "{e}");
                total.failed += 1;
            }
        }
    }
    println!("{} passed, {} failed", total.passed, total.failed);
    if total.failed > 0 {
        return Err(Error::Other(String::new()));
    }
    Ok(())
}

#[derive(Clone, Copy, Debug, ValueEnum)]
enum StatesFormat {
    /// One JSON object a line.
    Jsonl,
    /// CSV with a header; the grid is a JSON string.
    Csv,
}

#[derive(clap::Args, Debug)]
pub(super) struct StatesArgs {
    /// The env: empty, doorkey, distshift1, gotodoor, redbluedoors, or a gymnasium id.
    #[arg(long, value_parser = parse_env)]
    env: EnvKind,
    /// Rules to follow (reference by default here, to compare with the Python package).
    #[arg(long, value_enum, default_value = "reference")]
    variant: VariantArg,
    /// Output format.
    #[arg(long, value_enum, default_value = "jsonl")]
    format: StatesFormat,
    /// Print only the number of initial states.
    #[arg(long)]
    count: bool,
}

pub(super) fn states(a: StatesArgs) -> Result<()> {
    let spec = EnvSpec::new(a.env, a.variant.into());
    if a.count {
        println!("{}", initial_states::count(spec));
        return Ok(());
    }
    let format = match a.format {
        StatesFormat::Jsonl => initial_states::ListFormat::Jsonl,
        StatesFormat::Csv => initial_states::ListFormat::Csv,
    };
    let stdout = std::io::stdout();
    let mut out = std::io::BufWriter::new(stdout.lock());
    initial_states::write_initial_states(spec, format, &mut out)
        .and_then(|()| out.flush())
        .or_else(ignore_broken_pipe)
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
    let mut env = Env::new(spec);
    env.reset(Some(a.seed));
    println!("{}", crate::envs::render::ascii(&env.state));
    println!("mission: {}", env.mission());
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
    if !(a.seconds.is_finite() && a.seconds > 0.0) {
        return Err(Error::Usage(format!(
            "--seconds {}: use a positive number of seconds, e.g. 1",
            a.seconds
        )));
    }
    let kinds = if a.env.is_empty() {
        EnvKind::ALL.to_vec()
    } else {
        a.env.clone()
    };
    let specs: Vec<EnvSpec> = kinds
        .into_iter()
        .map(|k| EnvSpec::new(k, a.variant.into()))
        .collect();
    let table = matches!(a.format, BenchFormat::Table);
    if table {
        println!("{}", crate::bench::table_header());
    }
    let rows = crate::bench::run(&specs, a.seconds, |r| {
        if table {
            println!("{}", crate::bench::table_row(r));
        }
    });
    if !table {
        println!("{}", crate::bench::json(&rows));
    }
    Ok(())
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
