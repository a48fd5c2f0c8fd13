//! `verify`, `claims` and `export`: the exact analysis.

use std::path::PathBuf;

use clap::ValueEnum;
use num_rational::BigRational;
use num_traits::Zero;

use super::common::{parse_env, parse_reward, print_out, progress_spinner, write_out, VariantArg};
use crate::envs::{EnvKind, Variant};
use crate::error::{Error, Result};
use crate::rational::{q, Gamma};
use crate::rewards::RewardFn;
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

fn rational_arg(flag: &str, s: &str, hint: &str) -> Result<BigRational> {
    crate::rational::parse(s)
        .ok_or_else(|| Error::Usage(format!("{flag} '{s}' is not a number: {hint}")))
}

fn gamma_arg(s: &str) -> Result<Gamma> {
    Gamma::parse(s).map_err(|e| Error::Usage(e.to_string()))
}

/// `verify`'s flags as plain strings, for another front end than the command line (the
/// Python package): [`verify_options_from_flags`] checks them with the command line's own code
/// and messages.
#[derive(Clone, Debug)]
pub struct VerifyFlags {
    /// `--gamma`.
    pub gamma: String,
    /// `--env`, repeatable (empty: all five).
    pub env: Vec<String>,
    /// `--reward`, repeatable (empty: all rows).
    pub reward: Vec<String>,
    /// `--variant`.
    pub variant: String,
    /// `--horizon`.
    pub horizon: String,
    /// `--expert`.
    pub expert: String,
    /// `--thresholds` (a no-op, kept for compatibility).
    pub thresholds: bool,
    /// `--reward-scale`.
    pub reward_scale: String,
    /// `--eps`.
    pub eps: Option<String>,
    /// `--dac-absorbing`.
    pub dac_absorbing: Option<String>,
    /// `--discriminator`.
    pub discriminator: String,
}

impl Default for VerifyFlags {
    /// The command line's defaults.
    fn default() -> Self {
        VerifyFlags {
            gamma: "0.99".into(),
            env: Vec::new(),
            reward: Vec::new(),
            variant: "paper".into(),
            horizon: "infinite".into(),
            expert: "first".into(),
            thresholds: false,
            reward_scale: "1".into(),
            eps: None,
            dac_absorbing: None,
            discriminator: "action".into(),
        }
    }
}

/// The validated options of `verify` with these flags, or the command line's error message.
pub fn verify_options_from_flags(f: &VerifyFlags) -> Result<verify::Options> {
    let env = f
        .env
        .iter()
        .map(|e| parse_env(e).map_err(Error::Usage))
        .collect::<Result<_>>()?;
    let reward = f
        .reward
        .iter()
        .map(|r| parse_reward(r).map_err(Error::Usage))
        .collect::<Result<_>>()?;
    let variant = match f.variant.parse::<Variant>().map_err(Error::Usage)? {
        Variant::Paper => VariantArg::Paper,
        Variant::Reference => VariantArg::Reference,
    };
    let expert = match f.expert.as_str() {
        "first" => ExpertArg::First,
        "all" => ExpertArg::All,
        x => {
            return Err(Error::Usage(format!(
                "unknown expert '{x}': use first or all"
            )))
        }
    };
    verify_options(&VerifyArgs {
        gamma: f.gamma.clone(),
        env,
        reward,
        variant,
        horizon: f.horizon.clone(),
        expert,
        thresholds: f.thresholds,
        show_polynomials: false,
        gamma_grid: None,
        reward_scale: f.reward_scale.clone(),
        eps: f.eps.clone(),
        dac_absorbing: f.dac_absorbing.clone(),
        discriminator: match f.discriminator.as_str() {
            "action" => DiscriminatorArg::Action,
            "occupancy" => DiscriminatorArg::Occupancy,
            x => {
                return Err(Error::Usage(format!(
                    "unknown discriminator '{x}': use action or occupancy"
                )))
            }
        },
        reward_table: None,
        table_kind: None,
        format: VerifyFormat::Json,
    })
}

/// Turns the raw verify arguments into validated options.
fn verify_options(a: &VerifyArgs) -> Result<verify::Options> {
    let mut o = verify::Options::new(gamma_arg(&a.gamma)?);
    if !a.env.is_empty() {
        o.envs = a.env.clone();
    }
    if !a.reward.is_empty() {
        o.rewards = a.reward.clone();
    }
    o.variant = a.variant.into();
    o.horizon = verify::Horizon::parse(&a.horizon)?;
    o.expert = a.expert.into();
    // `--thresholds` is a no-op: the thresholds are always computed (infinite horizon).
    let _ = a.thresholds;
    o.scale = rational_arg(
        "--reward-scale",
        &a.reward_scale,
        "use a positive rational, e.g. 1 or 1/2",
    )?;
    if o.scale <= BigRational::zero() {
        return Err(Error::Usage(format!(
            "--reward-scale {}: use a positive rational, e.g. 1",
            a.reward_scale
        )));
    }
    if let Some(e) = &a.eps {
        let hint = "use a rational strictly between 0 and 1/2, e.g. --eps 1/10";
        let eps = rational_arg("--eps", e, hint)?;
        if eps <= BigRational::zero() || eps >= q(1, 2) {
            return Err(Error::Usage(format!(
                "--eps {e} is outside (0, 1/2): {hint}"
            )));
        }
        o.eps = Some(eps);
    }
    if let Some(d) = &a.dac_absorbing {
        o.dac_absorbing = Some(rational_arg(
            "--dac-absorbing",
            d,
            "use a rational, e.g. 1 or -1/2",
        )?);
    }
    o.discriminator = match a.discriminator {
        DiscriminatorArg::Action => verify::Discriminator::Action,
        DiscriminatorArg::Occupancy => verify::Discriminator::Occupancy,
    };
    match (&a.reward_table, &a.table_kind) {
        (None, None) => o.check_rewards(&a.reward)?,
        (None, Some(_)) => {
            return Err(Error::Usage(
                "--table-kind needs --reward-table FILE (the table it describes)".into(),
            ))
        }
        (Some(p), None) => {
            return Err(Error::Usage(format!(
                "--reward-table {}: add --table-kind d, logit or reward (what the values are)",
                p.display()
            )))
        }
        (Some(p), Some(k)) => {
            let kind = k
                .parse::<crate::rewards::table::TableKind>()
                .map_err(|e| Error::Usage(format!("--table-kind: {e}")))?;
            table_conflicts(a, &o)
                .map_err(|why| Error::Usage(format!("--reward-table {}: {why}", p.display())))?;
            if kind == crate::rewards::table::TableKind::Reward && a.reward.is_empty() {
                return Err(Error::Usage(format!(
                    "--reward-table {} --table-kind reward: add --reward ROW (the row it is reported as; for dac it also adds the absorbing reward)",
                    p.display()
                )));
            }
            o.table = Some(verify::TableSource {
                path: p.clone(),
                kind,
            });
        }
    }
    Ok(o)
}

/// What a user's table cannot be combined with, as the fix to make.
fn table_conflicts(a: &VerifyArgs, o: &verify::Options) -> std::result::Result<(), String> {
    if a.env.len() != 1 {
        return Err("a table's ids belong to one task: give exactly one --env".into());
    }
    if o.horizon != verify::Horizon::Infinite {
        return Err(
            "only the infinite horizon at fixed gammas is solved under a table: drop --horizon"
                .into(),
        );
    }
    if o.eps.is_some() || o.discriminator != verify::Discriminator::Action {
        return Err("the table replaces the oracle: drop --eps and --discriminator".into());
    }
    Ok(())
}

pub(super) fn verify(a: VerifyArgs) -> Result<()> {
    let opts = verify_options(&a)?;
    let gammas = match &a.gamma_grid {
        None => vec![opts.gamma.clone()],
        Some(g) => Gamma::parse_grid(g).map_err(Error::Usage)?,
    };
    let bar = progress_spinner();
    let mut reports = Vec::new();
    for g in gammas {
        let o = verify::Options {
            gamma: g,
            ..opts.clone()
        };
        reports.push(verify::run(&o, |msg| bar.set_message(msg.to_string()))?);
    }
    bar.finish_and_clear();
    let format = match a.format {
        VerifyFormat::Table if a.show_polynomials => Format::TablePolynomials,
        VerifyFormat::Table => Format::Table,
        VerifyFormat::Csv => Format::Csv,
        VerifyFormat::Json if a.gamma_grid.is_none() => Format::Json,
        VerifyFormat::Json => Format::JsonList,
    };
    print_out(&verify::output::render(&reports, format))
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
        a.env.clone(),
        Vec::new(),
        a.variant.into(),
        a.expert.into(),
    )?;
    if let Some(p) = &a.output {
        crate::fsutil::check_writable(p)?;
    }
    let bar = progress_spinner();
    let rows = verify::claims::check_all(&opts, |m| bar.set_message(format!("claims: {m}")))?;
    bar.finish_and_clear();
    let text = match a.format {
        ClaimsFormat::Markdown => verify::claims::markdown(&rows, &opts),
        ClaimsFormat::Json => verify::claims::json(&rows),
    };
    write_out(a.output.as_deref(), &text)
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
    let mut opts = verify::Options::oracle(
        gamma_arg(&a.gamma)?,
        vec![a.env],
        a.reward.clone(),
        a.variant.into(),
        a.expert.into(),
    )?;
    opts.rewards.retain(|r| *r != RewardFn::Fairl);
    crate::fsutil::check_writable(&a.output)?;
    let text = verify::export::drn(&opts, a.env)?;
    crate::fsutil::write(&a.output, text.as_bytes())
}
