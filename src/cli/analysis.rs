//! `verify`, `claims` and `export`: the exact analysis.

use std::path::PathBuf;

use clap::ValueEnum;

use super::common::{parse_reward, Expert, MaybeOutput, Task, Tasks};
use crate::error::Result;
use crate::rewards::RewardFn;
use crate::verify::flags::{self, gamma_arg, Flags};
use crate::verify::{self, output::Format, Options};

#[derive(clap::Args, Debug)]
pub(super) struct VerifyArgs {
    /// Discount factor, strictly between 0 and 1: a decimal (read exactly: 0.99 = 99/100) or a/b.
    #[arg(long, default_value = "0.99", allow_hyphen_values = true)]
    gamma: String,
    #[command(flatten)]
    tasks: Tasks,
    /// Reward rows (repeatable): positive, negative, neutral, const-positive, const-negative,
    /// dac, dac-logit, bounded-neutral, fairl (fairl needs --eps); all by default.
    #[arg(long, value_parser = parse_reward)]
    reward: Vec<RewardFn>,
    /// `infinite` (discounted, time not in the state: the paper's analysis), `episode` (the
    /// task's max_steps, time in the state) or a number of steps.
    #[arg(long, default_value = "infinite")]
    horizon: String,
    #[command(flatten)]
    expert: Expert,
    /// No-op, kept for compatibility: every threshold in (0, 1) is always computed exactly.
    #[arg(long, hide = true)]
    thresholds: bool,
    /// Print each threshold's integer polynomial and isolating interval in the table.
    #[arg(long)]
    show_polynomials: bool,
    /// Sweep several discount factors instead of --gamma: a comma list (0.5,0.9,99/100) or
    /// LO:HI:N for N evenly spaced values from LO to HI inclusive.
    #[arg(long, allow_hyphen_values = true)]
    gamma_grid: Option<String>,
    /// The oracle discriminator's reward magnitude R (and the constant rows' c), rational.
    #[arg(long, default_value = "1")]
    reward_scale: String,
    /// Imperfect discriminator: D = 1 - eps on expert actions and eps elsewhere, eps in (0, 1/2).
    #[arg(long)]
    eps: Option<String>,
    /// The DAC rows' (dac, dac-logit) absorbing-state reward per step (default: the expert
    /// reward R).
    #[arg(long, allow_hyphen_values = true)]
    dac_absorbing: Option<String>,
    /// Which pairs the oracle discriminator scores as expert: `action` (the expert's action in
    /// every state, the paper's oracle) or `occupancy` (only the pairs the expert visits from
    /// the initial states; everything else gets the non-expert value).
    #[arg(long, value_enum, default_value = "action")]
    discriminator: DiscriminatorArg,
    /// Solve under your own per-pair table instead of an oracle: JSONL {"id","value"} or CSV
    /// id,value (.csv), ids of `states --pairs` for the same --env and --variant.
    #[arg(long)]
    reward_table: Option<PathBuf>,
    /// What the table's values are: d (the discriminator's probability), logit, or reward.
    #[arg(long)]
    table_kind: Option<String>,
    /// Output format.
    #[arg(long, value_enum, default_value = "table")]
    format: VerifyFormat,
}

#[derive(Clone, Copy, Debug, ValueEnum)]
enum DiscriminatorArg {
    /// The expert's action in every state.
    Action,
    /// Only the state-action pairs the expert's trajectories visit.
    Occupancy,
}

#[derive(Clone, Copy, Debug, ValueEnum)]
enum VerifyFormat {
    /// Aligned columns for a person, with witnesses.
    Table,
    /// One flat row per task x reward.
    Csv,
    /// One object: {gamma, variant, horizon, expert, rows}.
    Json,
}

pub(super) fn verify(a: VerifyArgs) -> Result<()> {
    let format = match a.format {
        VerifyFormat::Table if a.show_polynomials => Format::TablePolynomials,
        VerifyFormat::Table => Format::Table,
        VerifyFormat::Csv => Format::Csv,
        VerifyFormat::Json => Format::Json,
    };
    let opts = Flags {
        gamma: a.gamma,
        env: a.tasks.env,
        reward: a.reward,
        variant: a.tasks.variant.into(),
        horizon: a.horizon,
        expert: a.expert.mode(),
        thresholds: a.thresholds,
        reward_scale: a.reward_scale,
        eps: a.eps,
        dac_absorbing: a.dac_absorbing,
        discriminator: match a.discriminator {
            DiscriminatorArg::Action => verify::Discriminator::Action,
            DiscriminatorArg::Occupancy => verify::Discriminator::Occupancy,
        },
        reward_table: a.reward_table,
        table_kind: a.table_kind,
    }
    .resolve()?;
    flags::print_grid(&opts, a.gamma_grid.as_deref(), format)
}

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
    #[command(flatten)]
    out: MaybeOutput,
}

#[derive(Clone, Copy, Debug, ValueEnum)]
enum ClaimsFormat {
    /// The table RESULTS.md shows.
    Markdown,
    /// A JSON list of {claim, env, verdict, guarantee, evidence, witness, proof}.
    Json,
}

pub(super) fn claims(a: ClaimsArgs) -> Result<()> {
    let (env, variant) = (a.tasks.env, a.tasks.variant.into());
    let opts = Options::oracle(
        gamma_arg(&a.gamma)?,
        env,
        Vec::new(),
        variant,
        a.expert.mode(),
    )?;
    let markdown = matches!(a.format, ClaimsFormat::Markdown);
    flags::write_claims(&opts, markdown, a.out.output.as_deref())
}

#[derive(clap::Args, Debug)]
pub(super) struct ExportArgs {
    #[command(flatten)]
    task: Task,
    /// Reward rows to attach as reward models (repeatable); all oracle rows by default.
    #[arg(long, value_parser = parse_reward)]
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
}

#[derive(Clone, Copy, Debug, ValueEnum)]
enum ExportFormat {
    /// Storm's explicit format, exact rationals.
    Drn,
}

pub(super) fn export(a: ExportArgs) -> Result<()> {
    let ExportFormat::Drn = a.format;
    let (env, variant) = (a.task.env, a.task.variant.into());
    let gamma = gamma_arg(&a.gamma)?;
    let opts = Options::oracle(gamma, vec![env], a.reward, variant, a.expert.mode())?;
    flags::export_drn(opts, env, &a.output)
}
