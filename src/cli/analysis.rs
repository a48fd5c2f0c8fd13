//! `claims` and `export` (the exact analysis; `verify`'s flags are the library's
//! [`Flags`](crate::verify::flags::Flags)).

use std::path::PathBuf;

use clap::ValueEnum;

use super::common::{Expert, MaybeOutput, Task, Tasks};
use crate::error::Result;
use crate::rewards::RewardFn;
use crate::verify::flags::{self, gamma_arg};
use crate::verify::Options;

#[derive(clap::Args, Debug)]
pub(super) struct ClaimsArgs {
    /// Discount factor at which the claims are read (thresholds are searched over all of (0,1)).
    #[arg(long, default_value = "0.99", allow_hyphen_values = true)]
    gamma: String,
    #[command(flatten)]
    tasks: Tasks,
    #[command(flatten)]
    expert: Expert,
    /// Output format.
    #[arg(long, value_enum, default_value = "markdown")]
    format: ClaimsFormat,
    /// The Markdown as one table line per claim and task with every column (up to ~550
    /// characters). The default fits 120 columns: the verdicts as a table, then the evidence
    /// and witnesses as a list.
    #[arg(long)]
    wide: bool,
    #[command(flatten)]
    out: MaybeOutput,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
enum ClaimsFormat {
    /// The table RESULTS.md shows.
    Markdown,
    /// A JSON list of {claim, env, verdict, guarantee, evidence, witness, proof}.
    Json,
}

pub(super) fn claims(a: ClaimsArgs) -> Result<()> {
    let (gamma, variant) = (gamma_arg(&a.gamma)?, a.tasks.variant);
    let opts = Options::oracle(gamma, a.tasks.env, Vec::new(), variant, a.expert.expert)?;
    let markdown = a.format == ClaimsFormat::Markdown;
    if a.wide && !markdown {
        return Err(crate::error::Error::Usage(
            "--wide is a layout of the Markdown table: drop it, or use --format markdown".into(),
        ));
    }
    flags::write_claims(&opts, markdown, a.wide, a.out.output.as_deref())
}

#[derive(clap::Args, Debug)]
pub(super) struct ExportArgs {
    #[command(flatten)]
    task: Task,
    /// Reward rows to attach as reward models (repeatable); all oracle rows by default.
    #[arg(long)]
    reward: Vec<RewardFn>,
    /// Discount factor (it only enters DAC's absorbing reward; check the file with
    /// `R{"name"}max=? [ Cdiscount=G ]`, written in the file's header).
    #[arg(long, default_value = "0.99", allow_hyphen_values = true)]
    gamma: String,
    #[command(flatten)]
    expert: Expert,
    /// Output format (Storm's explicit DRN).
    #[arg(long, value_enum, default_value = "drn")]
    format: ExportFormat,
    /// The file to write (atomically).
    #[arg(short, long)]
    output: PathBuf,
    /// Also write this JSON side file: per reward model, rewardbias's exact optimal value of
    /// every initial state of the DRN file (its DRN state id, probability and value).
    #[arg(long)]
    values: Option<PathBuf>,
}

#[derive(Clone, Copy, Debug, ValueEnum)]
enum ExportFormat {
    /// Storm's explicit format, exact rationals.
    Drn,
}

pub(super) fn export(a: ExportArgs) -> Result<()> {
    let ExportFormat::Drn = a.format;
    let (env, variant, gamma) = (a.task.env, a.task.variant, gamma_arg(&a.gamma)?);
    let opts = Options::oracle(gamma, vec![env], a.reward, variant, a.expert.expert)?;
    flags::export_drn(opts, env, &a.output, a.values.as_deref())
}
