//! The command line: clap types live here and nowhere else. Each subcommand turns its raw
//! arguments into validated options once, then calls the library.

use std::io::Write;
use std::path::PathBuf;

use clap::{Parser, Subcommand, ValueEnum};

use crate::envs::{support, Env, EnvKind, EnvSpec, Variant};
use crate::error::{Error, Result};

/// Exact and empirical checks of reward bias in adversarial imitation learning (GAIL).
#[derive(Parser, Debug)]
#[command(name = "rewardbias", version, about, long_about = None)]
pub struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Certified exact analysis: what an optimal agent does under each GAIL reward.
    Verify(VerifyArgs),
    /// Replay conformance traces of the reference Python package and compare every field.
    Conform(ConformArgs),
    /// List the exact initial-state distribution of an env (one state a line).
    States(StatesArgs),
    /// Print an env's layout after reset(seed) as text (the reference's ASCII letters).
    Render(RenderArgs),
    /// Measure single-threaded env throughput (steps/s, resets/s).
    Bench(BenchArgs),
}

/// The env variant.
#[derive(Clone, Copy, Debug, ValueEnum)]
enum VariantArg {
    /// The paper authors' fork (protocol.md §1).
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

fn parse_env(s: &str) -> std::result::Result<EnvKind, String> {
    s.parse()
}

#[derive(clap::Args, Debug)]
struct VerifyArgs {
    /// Discount factor, strictly between 0 and 1 (e.g. 0.99 or 99/100).
    #[arg(long, default_value = "0.99")]
    gamma: String,
}

#[derive(clap::Args, Debug)]
struct ConformArgs {
    /// Trace files in the format of shared/conformance/FORMAT.md (JSON Lines, one episode a line).
    #[arg(required = true)]
    files: Vec<PathBuf>,
}

#[derive(Clone, Copy, Debug, ValueEnum)]
enum StatesFormat {
    /// One JSON object a line.
    Jsonl,
    /// CSV with a header; the grid is a JSON string.
    Csv,
}

#[derive(clap::Args, Debug)]
struct StatesArgs {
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

#[derive(clap::Args, Debug)]
struct RenderArgs {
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

#[derive(Clone, Copy, Debug, ValueEnum)]
enum BenchFormat {
    /// Aligned columns for a person.
    Table,
    /// A JSON list of {env, variant, encode, steps_per_sec, resets_per_sec}.
    Json,
}

#[derive(clap::Args, Debug)]
struct BenchArgs {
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

/// Parses the process arguments and runs the command.
pub fn run() -> Result<()> {
    let cli = Cli::parse();
    match cli.command {
        Command::Verify(a) => verify(a),
        Command::Conform(a) => conform(a),
        Command::States(a) => states(a),
        Command::Render(a) => render(a),
        Command::Bench(a) => bench(a),
    }
}

fn verify(_a: VerifyArgs) -> Result<()> {
    Err(Error::Other(
        "verify: not implemented yet (the exact analysis is being built)".into(),
    ))
}

fn conform(a: ConformArgs) -> Result<()> {
    let mut total = crate::conform::Summary::default();
    let stdout = std::io::stdout();
    for f in &a.files {
        let mut out = stdout.lock();
        match crate::conform::check_file(f, &mut |line| {
            let _ = writeln!(out, "{line}");
        }) {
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

fn states(a: StatesArgs) -> Result<()> {
    let spec = EnvSpec::new(a.env, a.variant.into());
    if a.count {
        println!("{}", support::count(spec));
        return Ok(());
    }
    let stdout = std::io::stdout();
    let mut out = std::io::BufWriter::new(stdout.lock());
    let mut res: std::io::Result<()> = Ok(());
    if let StatesFormat::Csv = a.format {
        res = writeln!(out, "grid,agent_x,agent_y,agent_dir,mission,p");
    }
    support::for_each_initial_state(spec, |s| {
        if res.is_err() {
            return;
        }
        let g = serde_json::to_string(&s.state.grid.encode_xy()).expect("a grid serialises");
        let mission = s.state.mission(spec.kind);
        let p = format!("1/{}", s.denominator);
        let (x, y) = s.state.agent_pos;
        res = match a.format {
            StatesFormat::Jsonl => {
                // Written by hand to keep the documented field order.
                let m = serde_json::to_string(&mission).expect("a string serialises");
                writeln!(
                    out,
                    "{{\"grid\":{g},\"agent_pos\":[{x},{y}],\"agent_dir\":{},\"mission\":{m},\"p\":\"{p}\"}}",
                    s.state.agent_dir
                )
            }
            StatesFormat::Csv => {
                writeln!(
                    out,
                    "\"{}\",{x},{y},{},{mission},{p}",
                    g.replace('"', "\"\""),
                    s.state.agent_dir
                )
            }
        };
    });
    res.and_then(|()| out.flush()).or_else(ignore_broken_pipe)
}

/// A closed pipe (`| head`) is the reader's choice, not an error.
fn ignore_broken_pipe(e: std::io::Error) -> Result<()> {
    if e.kind() == std::io::ErrorKind::BrokenPipe {
        Ok(())
    } else {
        Err(Error::io("<stdout>", e))
    }
}

fn render(a: RenderArgs) -> Result<()> {
    let spec = EnvSpec::new(a.env, a.variant.into());
    let mut env = Env::new(spec);
    env.reset(Some(a.seed));
    println!("{}", crate::envs::render::ascii(&env.state));
    println!("mission: {}", env.mission());
    Ok(())
}

fn bench(a: BenchArgs) -> Result<()> {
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
        println!(
            "{:<30} {:<9} {:<6} {:>14} {:>14}",
            "env", "variant", "encode", "steps/s", "resets/s"
        );
    }
    let rows = crate::bench::run(&specs, a.seconds, |r| {
        if table {
            println!(
                "{:<30} {:<9} {:<6} {:>14.0} {:>14.0}",
                r.env, r.variant, r.encode, r.steps_per_sec, r.resets_per_sec
            );
        }
    });
    if !table {
        println!(
            "{}",
            serde_json::to_string_pretty(&rows).expect("rows serialise")
        );
    }
    Ok(())
}
