//! `verify`, `claims` and `export`: the exact analysis.

use std::path::PathBuf;

use clap::ValueEnum;

use super::common::{parse_env, parse_reward, VariantArg};
use crate::envs::EnvKind;
use crate::error::Result;
use crate::progress;
use crate::rewards::RewardFn;
use crate::verify::flags::{self, gamma_arg, Flags};
use crate::verify::{self, output::Format};

#[derive(clap::Args, Debug)]
pub(super) struct VerifyArgs {
    /// Discount factor, strictly between 0 and 1: a decimal (read exactly: 0.99 = 99/100) or a/b.
    #[arg(long, default_value = "0.99", allow_hyphen_values = true)]
    gamma: String,
    /// Tasks to analyse (repeatable); all five by default.
    #[arg(long, value_parser = parse_env)]
    env: Vec<EnvKind>,
    /// Reward rows (repeatable): positive, negative, neutral, const-positive, const-negative,
    /// dac, dac-logit, bounded-neutral, fairl (fairl needs --eps); all by default.
    #[arg(long, value_parser = parse_reward)]
    reward: Vec<RewardFn>,
    /// Rules to follow.
    #[arg(long, value_enum, default_value = "paper")]
    variant: VariantArg,
    /// `infinite` (discounted, time not in the state: the paper's analysis), `episode` (the
    /// task's max_steps, time in the state) or a number of steps.
    #[arg(long, default_value = "infinite")]
    horizon: String,
    /// Which shortest-path actions count as expert: the lowest-index one, or all of them.
    #[arg(long, value_enum, default_value = "first")]
    expert: ExpertArg,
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
enum ExpertArg {
    /// The lowest-index action among the optimal ones.
    First,
    /// Every optimal action.
    All,
}

impl From<ExpertArg> for verify::ExpertMode {
    fn from(e: ExpertArg) -> verify::ExpertMode {
        match e {
            ExpertArg::First => verify::ExpertMode::First,
            ExpertArg::All => verify::ExpertMode::All,
        }
    }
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

impl From<&VerifyArgs> for Flags {
    fn from(a: &VerifyArgs) -> Flags {
        Flags {
            gamma: a.gamma.clone(),
            env: a.env.clone(),
            reward: a.reward.clone(),
            variant: a.variant.into(),
            horizon: a.horizon.clone(),
            expert: a.expert.into(),
            thresholds: a.thresholds,
            reward_scale: a.reward_scale.clone(),
            eps: a.eps.clone(),
            dac_absorbing: a.dac_absorbing.clone(),
            discriminator: match a.discriminator {
                DiscriminatorArg::Action => verify::Discriminator::Action,
                DiscriminatorArg::Occupancy => verify::Discriminator::Occupancy,
            },
            reward_table: a.reward_table.clone(),
            table_kind: a.table_kind.clone(),
        }
    }
}

pub(super) fn verify(a: VerifyArgs) -> Result<()> {
    let opts = Flags::from(&a).resolve()?;
    let bar = progress::spinner();
    let reports = flags::run_grid(&opts, a.gamma_grid.as_deref(), |msg| {
        bar.set_message(msg.to_string())
    })?;
    bar.finish_and_clear();
    let format = match a.format {
        VerifyFormat::Table if a.show_polynomials => Format::TablePolynomials,
        VerifyFormat::Table => Format::Table,
        VerifyFormat::Csv => Format::Csv,
        VerifyFormat::Json if a.gamma_grid.is_none() => Format::Json,
        VerifyFormat::Json => Format::JsonList,
    };
    crate::fsutil::print(verify::output::render(&reports, format).as_bytes())
}

#[derive(clap::Args, Debug)]
pub(super) struct ClaimsArgs {
    /// Discount factor at which the claims are read (thresholds are searched over all of (0,1)).
    #[arg(long, default_value = "0.99", allow_hyphen_values = true)]
    gamma: String,
    /// Tasks (repeatable); all five by default.
    #[arg(long, value_parser = parse_env)]
    env: Vec<EnvKind>,
    /// Rules to follow.
    #[arg(long, value_enum, default_value = "paper")]
    variant: VariantArg,
    /// Which shortest-path actions count as expert.
    #[arg(long, value_enum, default_value = "first")]
    expert: ExpertArg,
    /// Output format.
    #[arg(long, value_enum, default_value = "markdown")]
    format: ClaimsFormat,
    /// Write to this file (atomically) instead of standard output.
    #[arg(short, long)]
    output: Option<PathBuf>,
}

#[derive(Clone, Copy, Debug, ValueEnum)]
enum ClaimsFormat {
    /// The table RESULTS.md shows.
    Markdown,
    /// A JSON list of {claim, env, verdict, guarantee, evidence, witness, proof}.
    Json,
}

pub(super) fn claims(a: ClaimsArgs) -> Result<()> {
    let opts = verify::Options::oracle(
        gamma_arg(&a.gamma)?,
        a.env,
        Vec::new(),
        a.variant.into(),
        a.expert.into(),
    )?;
    let markdown = matches!(a.format, ClaimsFormat::Markdown);
    flags::write_claims(&opts, markdown, a.output.as_deref())
}

#[derive(clap::Args, Debug)]
pub(super) struct ExportArgs {
    /// The task.
    #[arg(long, value_parser = parse_env)]
    env: EnvKind,
    /// Reward rows to attach as reward models (repeatable); all oracle rows by default.
    #[arg(long, value_parser = parse_reward)]
    reward: Vec<RewardFn>,
    /// Discount factor (it only enters DAC's absorbing reward; check the file with
    /// `R{"name"}max=? [ Cdiscount=G ]`, written in the file's header).
    #[arg(long, default_value = "0.99", allow_hyphen_values = true)]
    gamma: String,
    /// Rules to follow.
    #[arg(long, value_enum, default_value = "paper")]
    variant: VariantArg,
    /// Which shortest-path actions count as expert.
    #[arg(long, value_enum, default_value = "first")]
    expert: ExpertArg,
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
    let opts = verify::Options::oracle(
        gamma_arg(&a.gamma)?,
        vec![a.env],
        a.reward,
        a.variant.into(),
        a.expert.into(),
    )?;
    flags::export_drn(opts, a.env, &a.output)
}
