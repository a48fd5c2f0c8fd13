//! `verify`'s flags as given -> validated [`Options`]: every check of the command line and its
//! message, in one place for every front end (the command line, the Python package), and the
//! runs the command makes of them.

use std::path::{Path, PathBuf};

use num_rational::BigRational;
use num_traits::Zero;

use super::output::Format;
use super::{Discriminator, ExpertMode, Horizon, Options, Report, TableSource};
use crate::envs::{EnvKind, Variant};
use crate::error::{Error, Result};
use crate::rational::{q, Gamma};
use crate::rewards::table::TableKind;
use crate::rewards::RewardFn;

/// `verify`'s flags as typed: the command line's (clap; the doc comments are its `--help`) and,
/// through [`VerifyFlags`], the Python package's. [`Flags::resolve`] checks them.
#[derive(clap::Args, Clone, Debug)]
pub struct Flags {
    /// Discount factor, strictly between 0 and 1: a decimal (read exactly: 0.99 = 99/100) or a/b.
    #[arg(long, default_value = "0.99", allow_hyphen_values = true)]
    pub gamma: String,
    /// Tasks (repeatable); all five by default.
    #[arg(long)]
    pub env: Vec<EnvKind>,
    /// Rules to follow.
    #[arg(long, value_enum, default_value = "paper")]
    pub variant: Variant,
    /// Reward rows (repeatable): positive, negative, neutral, const-positive, const-negative,
    /// dac, dac-logit, bounded-neutral, fairl (fairl needs --eps); all by default.
    #[arg(long)]
    pub reward: Vec<RewardFn>,
    /// `infinite` (discounted, time not in the state: the paper's analysis), `episode` (the
    /// task's max_steps, time in the state) or a number of steps.
    #[arg(long, default_value = "infinite")]
    pub horizon: String,
    /// Which shortest-path actions count as expert: the lowest-index one, or all of them.
    #[arg(long, value_enum, default_value = "first")]
    pub expert: ExpertMode,
    /// With --reward-table: its thresholds in gamma even when it has more than 16 distinct
    /// rewards or colour-dependent values (exact and complete, but a learned D on a large task
    /// takes minutes and gigabytes). Oracle rows always have them.
    #[arg(long)]
    pub thresholds: bool,
    /// Print each threshold's integer polynomial and isolating interval in the table.
    #[arg(long)]
    pub show_polynomials: bool,
    /// Sweep several discount factors instead of --gamma: a comma list (0.5,0.9,99/100) or
    /// LO:HI:N for N evenly spaced values from LO to HI inclusive.
    #[arg(long, allow_hyphen_values = true)]
    pub gamma_grid: Option<String>,
    /// The oracle discriminator's reward magnitude R (and the constant rows' c), rational.
    #[arg(long, default_value = "1")]
    pub reward_scale: String,
    /// Imperfect discriminator: D = 1 - eps on expert actions and eps elsewhere, eps in (0, 1/2).
    #[arg(long)]
    pub eps: Option<String>,
    /// The DAC rows' (dac, dac-logit) absorbing-state reward per step (default: the expert
    /// reward R).
    #[arg(long, allow_hyphen_values = true)]
    pub dac_absorbing: Option<String>,
    /// Which pairs the oracle discriminator scores as expert: `action` (the expert's action in
    /// every state, the paper's oracle) or `occupancy` (only the pairs the expert visits from
    /// the initial states; everything else gets the non-expert value).
    #[arg(long, value_enum, default_value = "action")]
    pub discriminator: Discriminator,
    /// With --discriminator equilibrium: D off the expert's support, strictly between 0 and 1/2
    /// (1/10 or 0.1, read exactly); without it every critical value is reported.
    #[arg(long)]
    pub d_off: Option<String>,
    /// Solve under your own per-pair table instead of an oracle: JSONL {"id","value"} or CSV
    /// id,value (.csv), ids of `states --pairs` for the same --env and --variant.
    #[arg(long)]
    pub reward_table: Option<PathBuf>,
    /// What the table's values are: d (the discriminator's probability), logit, or reward.
    #[arg(long)]
    pub table_kind: Option<String>,
    /// Output format.
    #[arg(long, value_enum, default_value = "table")]
    pub format: Format,
    /// The table as one line per row with every column (about 330 characters wide). The
    /// default table fits 120 columns: a short line per row, then per task the verdicts,
    /// every threshold and the witnesses. CSV and JSON are the same either way.
    #[arg(long)]
    pub wide: bool,
    /// Analyse your own finite MDP (docs/mdp-format.md) instead of the five tasks.
    #[arg(long)]
    pub mdp: Option<PathBuf>,
}

fn rational_arg(flag: &str, s: &str, hint: &str) -> Result<BigRational> {
    crate::rational::parse(s)
        .ok_or_else(|| Error::Usage(format!("{flag} '{s}' is not a number: {hint}")))
}

/// Reads `--gamma` (a decimal read exactly, or a/b, strictly between 0 and 1).
pub fn gamma_arg(s: &str) -> Result<Gamma> {
    Gamma::parse(s).map_err(|e| Error::Usage(e.to_string()))
}

impl Flags {
    /// The validated options, or the first problem as a one-line usage error naming the flag.
    pub fn resolve(&self) -> Result<Options> {
        let mut o = Options::new(gamma_arg(&self.gamma)?);
        if !self.env.is_empty() {
            o.envs = self.env.clone();
        }
        if !self.reward.is_empty() {
            o.rewards = self.reward.clone();
        }
        o.variant = self.variant;
        o.horizon = Horizon::parse(&self.horizon)?;
        o.expert = self.expert;
        // `--thresholds` matters only for a table (below): an oracle row's thresholds are
        // always computed (infinite horizon).
        o.scale = rational_arg(
            "--reward-scale",
            &self.reward_scale,
            "use a positive rational, e.g. 1 or 1/2",
        )?;
        if o.scale <= BigRational::zero() {
            return Err(Error::Usage(format!(
                "--reward-scale {}: use a positive rational, e.g. 1",
                self.reward_scale
            )));
        }
        if let Some(e) = &self.eps {
            let hint = "use a rational strictly between 0 and 1/2, e.g. --eps 1/10";
            let eps = rational_arg("--eps", e, hint)?;
            if eps <= BigRational::zero() || eps >= q(1, 2) {
                return Err(Error::Usage(format!(
                    "--eps {e} is outside (0, 1/2): {hint}"
                )));
            }
            o.eps = Some(eps);
        }
        if let Some(d) = &self.dac_absorbing {
            o.dac_absorbing = Some(rational_arg(
                "--dac-absorbing",
                d,
                "use a rational, e.g. 1 or -1/2",
            )?);
        }
        o.discriminator = self.discriminator;
        self.equilibrium_flags(&mut o)?;
        match (&self.reward_table, &self.table_kind) {
            (None, None) => o.check_rewards(&self.reward)?,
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
                    .parse::<TableKind>()
                    .map_err(|e| Error::Usage(format!("--table-kind: {e}")))?;
                self.table_conflicts(&o).map_err(|why| {
                    Error::Usage(format!("--reward-table {}: {why}", p.display()))
                })?;
                if kind == TableKind::Reward && self.reward.is_empty() {
                    return Err(Error::Usage(format!(
                        "--reward-table {} --table-kind reward: add --reward ROW (the row it is reported as; for dac it also adds the absorbing reward)",
                        p.display()
                    )));
                }
                o.table = Some(TableSource {
                    path: p.clone(),
                    kind,
                    thresholds: self.thresholds,
                });
            }
        }
        Ok(o)
    }

    /// `--d-off` and what the equilibrium discriminator cannot be combined with.
    fn equilibrium_flags(&self, o: &mut Options) -> Result<()> {
        let eq = o.discriminator == Discriminator::Equilibrium;
        if let Some(d) = &self.d_off {
            if !eq {
                return Err(Error::Usage(format!(
                    "--d-off {d} is the equilibrium discriminator's value off the support: add --discriminator equilibrium, or drop --d-off"
                )));
            }
            let hint =
                "use a rational strictly between 0 and 1/2, e.g. --d-off 1/10 or --d-off 0.1";
            let x = rational_arg("--d-off", d, hint)?;
            if x <= BigRational::zero() || x >= q(1, 2) {
                return Err(Error::Usage(format!(
                    "--d-off {d} is outside (0, 1/2): {hint}"
                )));
            }
            o.d_off = Some(x);
        }
        if !eq {
            return Ok(());
        }
        let why = "--discriminator equilibrium fixes D (1/2 on the expert's support and the absorbing state, --d-off elsewhere)";
        if self.eps.is_some() {
            return Err(Error::Usage(format!("--eps: {why}: drop --eps")));
        }
        if self.dac_absorbing.is_some() {
            return Err(Error::Usage(format!(
                "--dac-absorbing: {why}, so DAC's absorbing state pays f(1/2): drop --dac-absorbing"
            )));
        }
        if o.horizon != Horizon::Infinite {
            return Err(Error::Usage(format!(
                "--horizon {}: --discriminator equilibrium is analysed in the infinite horizon only: drop --horizon",
                self.horizon
            )));
        }
        Ok(())
    }

    /// What a user's table cannot be combined with, as the fix to make.
    fn table_conflicts(&self, o: &Options) -> std::result::Result<(), String> {
        if self.env.len() != 1 {
            return Err("a table's ids belong to one task: give exactly one --env".into());
        }
        if o.horizon != Horizon::Infinite {
            return Err(
                "only the infinite horizon at fixed gammas is solved under a table: drop --horizon"
                    .into(),
            );
        }
        if o.eps.is_some() || o.discriminator != Discriminator::Action {
            return Err("the table replaces the oracle: drop --eps and --discriminator".into());
        }
        Ok(())
    }
}

/// Runs `opts` once per discount factor of `gamma_grid` (`--gamma-grid`: a comma list or
/// LO:HI:N), or once at `opts.gamma` without one; the reports in grid order.
pub fn run_grid(
    opts: &Options,
    gamma_grid: Option<&str>,
    progress: impl Fn(&str) + Sync,
) -> Result<Vec<Report>> {
    let gammas = match gamma_grid {
        None => vec![opts.gamma.clone()],
        Some(g) => Gamma::parse_grid(g).map_err(Error::Usage)?,
    };
    let mut reports = Vec::new();
    for g in gammas {
        let o = Options {
            gamma: g,
            ..opts.clone()
        };
        reports.push(super::run(&o, &progress)?);
    }
    Ok(reports)
}

impl Flags {
    /// `rewardbias verify`: [`run_grid`] of the resolved options under a progress spinner,
    /// then the reports printed; a grid's JSON is one list (even of one report), a single
    /// run's one object.
    pub fn print(&self) -> Result<()> {
        let opts = self.resolve()?;
        let grid = self.gamma_grid.as_deref();
        let format = match self.format {
            Format::Table if self.wide && self.show_polynomials => Format::WidePolynomials,
            Format::Table if self.wide => Format::Wide,
            Format::Table if self.show_polynomials => Format::TablePolynomials,
            _ if self.wide => {
                return Err(Error::Usage(
                    "--wide is a layout of the table: drop it, or use --format table".into(),
                ))
            }
            Format::Json if grid.is_some() => Format::JsonList,
            f => f,
        };
        let bar = crate::progress::spinner();
        let reports = match &self.mdp {
            None => run_grid(&opts, grid, |msg| bar.set_message(msg.to_string()))?,
            Some(p) => {
                if !self.env.is_empty() {
                    return Err(Error::Usage(format!(
                        "--mdp {}: the file is the env: drop --env",
                        p.display()
                    )));
                }
                crate::mdpfile::rows::run_grid(&opts, p, grid, |msg| {
                    bar.set_message(msg.to_string())
                })?
            }
        };
        bar.finish_and_clear();
        crate::fsutil::print(super::output::render(&reports, format).as_bytes())
    }
}

/// `rewardbias export`: the DRN file of `env` with a reward model per oracle row of `opts`
/// (FAIRL has no finite oracle reward and is left out), written atomically to `output`, and
/// with `values` the exact start values beside it ([`super::export::export`]).
pub fn export_drn(
    mut opts: Options,
    env: EnvKind,
    output: &Path,
    values: Option<&Path>,
) -> Result<()> {
    opts.rewards.retain(|r| *r != RewardFn::Fairl);
    crate::fsutil::check_writable(output)?;
    if let Some(v) = values {
        crate::fsutil::check_writable(v)?;
    }
    let out = super::export::export(&opts, env, values.is_some())?;
    crate::fsutil::write(output, out.drn.as_bytes())?;
    match (values, out.values) {
        (Some(p), Some(text)) => crate::fsutil::write(p, text.as_bytes()),
        _ => Ok(()),
    }
}

/// `rewardbias claims`: checks every claim under `opts` and writes the Markdown table
/// (`markdown`; within 120 columns, or one line per claim with `wide`) or the JSON list,
/// atomically to `output` or to standard output.
pub fn write_claims(
    opts: &Options,
    markdown: bool,
    wide: bool,
    output: Option<&Path>,
) -> Result<()> {
    if let Some(p) = output {
        crate::fsutil::check_writable(p)?;
    }
    let bar = crate::progress::spinner();
    let rows = super::claims::check_all(opts, |m| bar.set_message(format!("claims: {m}")))?;
    bar.finish_and_clear();
    let text = if markdown && wide {
        super::claims::markdown(&rows, opts)
    } else if markdown {
        super::claims::markdown_narrow(&rows, opts)
    } else {
        super::claims::json(&rows)
    };
    crate::fsutil::write_or_print(output, text.as_bytes())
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
    /// `--thresholds`: with a table, its thresholds in gamma whatever its size (oracle rows
    /// always have them).
    pub thresholds: bool,
    /// `--reward-scale`.
    pub reward_scale: String,
    /// `--eps`.
    pub eps: Option<String>,
    /// `--dac-absorbing`.
    pub dac_absorbing: Option<String>,
    /// `--discriminator`.
    pub discriminator: String,
    /// `--d-off`.
    pub d_off: Option<String>,
    /// `--reward-table`.
    pub reward_table: Option<PathBuf>,
    /// `--table-kind`.
    pub table_kind: Option<String>,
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
            d_off: None,
            reward_table: None,
            table_kind: None,
        }
    }
}

/// The validated options of `verify` with these flags, or the command line's error message.
pub fn verify_options_from_flags(f: &VerifyFlags) -> Result<Options> {
    let env = f
        .env
        .iter()
        .map(|e| e.parse::<EnvKind>().map_err(Error::Usage))
        .collect::<Result<_>>()?;
    let reward = f
        .reward
        .iter()
        .map(|r| {
            r.parse::<RewardFn>()
                .map_err(|e| Error::Usage(e.to_string()))
        })
        .collect::<Result<_>>()?;
    let variant = f.variant.parse::<Variant>().map_err(Error::Usage)?;
    let expert = match f.expert.as_str() {
        "first" => ExpertMode::First,
        "all" => ExpertMode::All,
        x => {
            return Err(Error::Usage(format!(
                "unknown expert '{x}': use first or all"
            )))
        }
    };
    Flags {
        gamma: f.gamma.clone(),
        env,
        reward,
        variant,
        horizon: f.horizon.clone(),
        expert,
        thresholds: f.thresholds,
        reward_scale: f.reward_scale.clone(),
        eps: f.eps.clone(),
        dac_absorbing: f.dac_absorbing.clone(),
        discriminator: match f.discriminator.as_str() {
            "action" => Discriminator::Action,
            "occupancy" => Discriminator::Occupancy,
            "equilibrium" => Discriminator::Equilibrium,
            x => {
                return Err(Error::Usage(format!(
                    "unknown discriminator '{x}': use action, occupancy or equilibrium"
                )))
            }
        },
        d_off: f.d_off.clone(),
        reward_table: f.reward_table.clone(),
        table_kind: f.table_kind.clone(),
        show_polynomials: false,
        gamma_grid: None,
        format: Format::Table,
        wide: false,
        mdp: None,
    }
    .resolve()
}
