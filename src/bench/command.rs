//! `rewardbias bench`: its flags (clap; the doc comments are its `--help`) and the command.

use clap::ValueEnum;

use crate::envs::args::Tasks;
use crate::error::Result;

/// `bench --format`.
#[derive(Clone, Copy, Debug, ValueEnum)]
pub enum BenchFormat {
    /// Aligned columns for a person.
    Table,
    /// A JSON list of {env, variant, encode, steps_per_sec, resets_per_sec}.
    Json,
}

/// `bench`'s flags.
#[derive(clap::Args, Clone, Debug)]
pub struct Args {
    /// `--env` (repeatable) and `--variant`.
    #[command(flatten)]
    pub tasks: Tasks,
    /// Seconds per measurement.
    #[arg(long, default_value_t = 1.0)]
    pub seconds: f64,
    /// Output format.
    #[arg(long, value_enum, default_value = "table")]
    pub format: BenchFormat,
}

/// `rewardbias bench`: [`super::measure`], a line printed as soon as it is measured.
pub fn run(args: Args) -> Result<()> {
    let table = matches!(args.format, BenchFormat::Table);
    let (envs, variant) = (&args.tasks.env, args.tasks.variant);
    super::measure(envs, variant, args.seconds, table, &mut |line| {
        println!("{line}")
    })
}
