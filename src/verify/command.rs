//! `rewardbias verify`: its flags as typed ([`Args`], clap; the doc comments are its `--help`),
//! checked once into the library's [`Options`] ([`Args::options`]: every check of the command
//! line and its message, for every front end: the Python package fills the same [`Args`]),
//! and the command itself ([`run`]).
//!
//! The defaults are the attributes below and nowhere else: [`Args::default`] parses no flags,
//! and [`Options::new`] is that parse's options.

use std::path::PathBuf;

use num_rational::BigRational;
use num_traits::Zero;

use super::output::Format;
use super::{Discriminator, ExpertArg, Horizon, Options, Report, TableSource};
use crate::envs::args::Tasks;
use crate::envs::EnvKind;
use crate::error::{Error, Result};
use crate::rational::{q, Gamma, GammaArg};
use crate::rewards::table::TableKind;
use crate::rewards::RewardFn;

/// `verify`'s flags as typed: the command line's, and the Python package's (which starts from
/// [`Args::default`] and sets what the caller gave). [`Args::options`] checks them.
#[derive(clap::Args, Clone, Debug)]
pub struct Args {
    /// `--gamma`.
    #[command(flatten)]
    pub gamma: GammaArg,
    /// `--env` (repeatable) and `--variant`.
    #[command(flatten)]
    pub tasks: Tasks,
    /// Reward rows (repeatable): positive, negative, neutral, const-positive, const-negative,
    /// dac, dac-logit, bounded-neutral, fairl (fairl needs --eps); all by default.
    #[arg(long)]
    pub reward: Vec<RewardFn>,
    /// `infinite` (discounted, time not in the state: the paper's analysis), `episode` (the
    /// task's max_steps, time in the state) or a number of steps.
    #[arg(long, default_value = "infinite")]
    pub horizon: String,
    /// `--expert`.
    #[command(flatten)]
    pub expert: ExpertArg,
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

impl Default for Args {
    /// The command line's defaults: `rewardbias verify` with no flags.
    fn default() -> Self {
        crate::cliargs::defaults("verify")
    }
}

/// A value of a clap value enum named by text, for a front end without clap (the Python
/// package): `what` names the flag in the message, `unknown expert 'x': use first or all`.
pub fn choice<T: clap::ValueEnum>(what: &str, s: &str) -> Result<T> {
    T::from_str(s, false).map_err(|_| {
        let names: Vec<String> = T::value_variants()
            .iter()
            .filter_map(|v| v.to_possible_value())
            .filter(|p| !p.is_hide_set())
            .map(|p| p.get_name().to_string())
            .collect();
        let list = match names.split_last() {
            Some((last, [])) => last.clone(),
            Some((last, rest)) => format!("{} or {last}", rest.join(", ")),
            None => String::new(),
        };
        Error::Usage(format!("unknown {what} '{s}': use {list}"))
    })
}

fn rational_arg(flag: &str, s: &str, hint: &str) -> Result<BigRational> {
    crate::rational::parse(s)
        .ok_or_else(|| Error::Usage(format!("{flag} '{s}' is not a number: {hint}")))
}

impl Args {
    /// The validated options, or the first problem as a one-line usage error naming the flag.
    pub fn options(&self) -> Result<Options> {
        let gamma = self.gamma.gamma()?;
        let horizon = Horizon::parse(&self.horizon)?;
        let scale = rational_arg(
            "--reward-scale",
            &self.reward_scale,
            "use a positive rational, e.g. 1 or 1/2",
        )?;
        if scale <= BigRational::zero() {
            return Err(Error::Usage(format!(
                "--reward-scale {}: use a positive rational, e.g. 1",
                self.reward_scale
            )));
        }
        let mut o = Options {
            gamma,
            envs: or_all(&self.tasks.env, &EnvKind::ALL),
            rewards: or_all(&self.reward, &RewardFn::all()),
            variant: self.tasks.variant,
            horizon,
            expert: self.expert.expert,
            scale,
            eps: self.eps()?,
            dac_absorbing: None,
            discriminator: self.discriminator,
            // `--thresholds` matters only for a table (below): an oracle row's thresholds
            // are always computed (infinite horizon).
            table: None,
            d_off: None,
        };
        if let Some(d) = &self.dac_absorbing {
            o.dac_absorbing = Some(rational_arg(
                "--dac-absorbing",
                d,
                "use a rational, e.g. 1 or -1/2",
            )?);
        }
        self.equilibrium_flags(&mut o)?;
        o.table = self.table(&o)?;
        if o.table.is_none() {
            o.check_rewards(&self.reward)?;
        }
        Ok(o)
    }

    /// `--eps`, checked to lie in (0, 1/2).
    fn eps(&self) -> Result<Option<BigRational>> {
        let Some(e) = &self.eps else { return Ok(None) };
        let hint = "use a rational strictly between 0 and 1/2, e.g. --eps 1/10";
        let eps = rational_arg("--eps", e, hint)?;
        if eps <= BigRational::zero() || eps >= q(1, 2) {
            return Err(Error::Usage(format!(
                "--eps {e} is outside (0, 1/2): {hint}"
            )));
        }
        Ok(Some(eps))
    }

    /// `--reward-table` with its `--table-kind`, checked against the other options.
    fn table(&self, o: &Options) -> Result<Option<TableSource>> {
        match (&self.reward_table, &self.table_kind) {
            (None, None) => Ok(None),
            (None, Some(_)) => Err(Error::Usage(
                "--table-kind needs --reward-table FILE (the table it describes)".into(),
            )),
            (Some(p), None) => Err(Error::Usage(format!(
                "--reward-table {}: add --table-kind d, logit or reward (what the values are)",
                p.display()
            ))),
            (Some(p), Some(k)) => {
                let kind = k
                    .parse::<TableKind>()
                    .map_err(|e| Error::Usage(format!("--table-kind: {e}")))?;
                self.table_conflicts(o).map_err(|why| {
                    Error::Usage(format!("--reward-table {}: {why}", p.display()))
                })?;
                if kind == TableKind::Reward && self.reward.is_empty() {
                    return Err(Error::Usage(format!(
                        "--reward-table {} --table-kind reward: add --reward ROW (the row it is reported as; for dac it also adds the absorbing reward)",
                        p.display()
                    )));
                }
                Ok(Some(TableSource {
                    path: p.clone(),
                    kind,
                    thresholds: self.thresholds,
                }))
            }
        }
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
        if self.mdp.is_some() {
            return Err("a table is read for the five tasks only (its ids are a task's `states --pairs` ids, docs/pairs.md), not for an --mdp file: drop --reward-table".into());
        }
        if self.tasks.env.len() != 1 {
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

    /// How the reports are printed: `--format` with `--wide`, `--show-polynomials` and
    /// `--gamma-grid` (a grid's JSON is one list, even of one report; a single run's one
    /// object).
    fn output_format(&self) -> Result<Format> {
        Ok(match self.format {
            Format::Table if self.wide && self.show_polynomials => Format::WidePolynomials,
            Format::Table if self.wide => Format::Wide,
            Format::Table if self.show_polynomials => Format::TablePolynomials,
            _ if self.wide => {
                return Err(Error::Usage(
                    "--wide is a layout of the table: drop it, or use --format table".into(),
                ))
            }
            Format::Json if self.gamma_grid.is_some() => Format::JsonList,
            f => f,
        })
    }
}

/// `given`, or every value when none is given.
fn or_all<T: Clone>(given: &[T], all: &[T]) -> Vec<T> {
    if given.is_empty() { all } else { given }.to_vec()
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

/// `rewardbias verify`: [`run_grid`] of the checked options (of the tasks, or of `--mdp`'s
/// file) under a progress spinner, then the reports printed.
pub fn run(args: Args) -> Result<()> {
    let opts = args.options()?;
    let format = args.output_format()?;
    let grid = args.gamma_grid.as_deref();
    let bar = crate::progress::spinner();
    let reports = match &args.mdp {
        None => run_grid(&opts, grid, |msg| bar.set_message(msg.to_string()))?,
        Some(p) => {
            if !args.tasks.env.is_empty() {
                return Err(Error::Usage(format!(
                    "--mdp {}: the file is the env: drop --env",
                    p.display()
                )));
            }
            crate::mdpfile::rows::run_grid(&opts, p, grid, |msg| bar.set_message(msg.to_string()))?
        }
    };
    bar.finish_and_clear();
    crate::fsutil::print(super::output::render(&reports, format).as_bytes())
}
