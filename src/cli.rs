//! The command line: clap types live here and nowhere else. Each subcommand turns its raw
//! arguments into validated options once, then calls the library.

use std::io::Write;
use std::path::PathBuf;

use clap::{Parser, Subcommand, ValueEnum};

use num_rational::BigRational;
use num_traits::{One, Zero};

use crate::envs::{support, Env, EnvKind, EnvSpec, Variant};
use crate::error::{Error, Result};
use crate::rewards::RewardFn;
use crate::verify;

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
    /// Check the paper's theoretical claims on the real MDPs (confirmed / refuted with a witness).
    Claims(ClaimsArgs),
    /// Export a task's MDP with exact rewards for an independent model checker (Storm DRN).
    Export(ExportArgs),
    /// Replay conformance traces (reference package or the authors' fork) and compare every field.
    Conform(ConformArgs),
    /// List the exact initial-state distribution of an env (one state a line).
    States(StatesArgs),
    /// Print an env's layout after reset(seed) as text (the reference's ASCII letters).
    Render(RenderArgs),
    /// Measure single-threaded env throughput (steps/s, resets/s).
    Bench(BenchArgs),
    /// Write expert demonstrations (the exact shortest-path planner) as JSON Lines.
    Demos(DemosArgs),
    /// Train one run (linear PPO on a GAIL reward or on the env reward) and evaluate it.
    Train(TrainArgs),
    /// Run every training run of a scenario (reward rows x envs x seeds): parallel, atomic
    /// per run, resumable, shardable.
    Reproduce(ReproduceArgs),
    /// Regenerate RESULTS.md's generated section and the SVG learning curves from a
    /// reproduce directory's files.
    Report(ReportArgs),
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
    /// Discount factor, strictly between 0 and 1: a decimal (read exactly: 0.99 = 99/100) or a/b.
    #[arg(long, default_value = "0.99", allow_hyphen_values = true)]
    gamma: String,
    /// Tasks to analyse (repeatable); all five by default.
    #[arg(long, value_parser = parse_env)]
    env: Vec<EnvKind>,
    /// Reward rows (repeatable): positive, negative, neutral, const-positive, const-negative,
    /// dac, bounded-neutral, fairl (fairl needs --eps); all by default.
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
    /// Also find every discount factor in (0,1) where the verdict changes (certified intervals
    /// of width <= 1e-6).
    #[arg(long)]
    thresholds: bool,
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
    /// DAC's absorbing-state reward per step (default: the expert reward R).
    #[arg(long, allow_hyphen_values = true)]
    dac_absorbing: Option<String>,
    /// Output format.
    #[arg(long, value_enum, default_value = "table")]
    format: VerifyFormat,
}

impl VerifyArgs {
    /// The arguments of an oracle-discriminator, infinite-horizon analysis (what `claims` and
    /// `export` run), validated by the same [`verify_options`] as `verify`'s own.
    fn oracle(
        gamma: &str,
        env: Vec<EnvKind>,
        reward: Vec<RewardFn>,
        variant: VariantArg,
        expert: ExpertArg,
    ) -> Self {
        VerifyArgs {
            gamma: gamma.to_string(),
            env,
            reward,
            variant,
            horizon: "infinite".into(),
            expert,
            thresholds: false,
            gamma_grid: None,
            reward_scale: "1".into(),
            eps: None,
            dac_absorbing: None,
            format: VerifyFormat::Table,
        }
    }
}

#[derive(Clone, Copy, Debug, ValueEnum)]
enum ExpertArg {
    /// The lowest-index action among the optimal ones.
    First,
    /// Every optimal action.
    All,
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

fn parse_reward(s: &str) -> std::result::Result<RewardFn, String> {
    s.parse::<RewardFn>().map_err(|e| e.to_string())
}

fn rational_arg(flag: &str, s: &str, hint: &str) -> Result<BigRational> {
    crate::verify::parse_rational(s)
        .ok_or_else(|| Error::Usage(format!("{flag} '{s}' is not a number: {hint}")))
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
    /// `--thresholds`.
    pub thresholds: bool,
    /// `--reward-scale`.
    pub reward_scale: String,
    /// `--eps`.
    pub eps: Option<String>,
    /// `--dac-absorbing`.
    pub dac_absorbing: Option<String>,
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
        gamma_grid: None,
        reward_scale: f.reward_scale.clone(),
        eps: f.eps.clone(),
        dac_absorbing: f.dac_absorbing.clone(),
        format: VerifyFormat::Json,
    })
}

/// Turns the raw verify arguments into validated options.
fn verify_options(a: &VerifyArgs) -> Result<verify::Options> {
    let ghint = "use a rational strictly between 0 and 1, e.g. --gamma 0.99 or --gamma 99/100";
    let gamma = rational_arg("--gamma", &a.gamma, ghint)?;
    if gamma <= BigRational::zero() || gamma >= BigRational::one() {
        return Err(Error::Usage(format!(
            "--gamma {} is outside (0, 1): {ghint}",
            a.gamma
        )));
    }
    let mut o = verify::Options::new(gamma);
    if !a.env.is_empty() {
        o.envs = a.env.clone();
    }
    if !a.reward.is_empty() {
        o.rewards = a.reward.clone();
    }
    o.variant = a.variant.into();
    o.horizon = match a.horizon.as_str() {
        "infinite" => verify::Horizon::Infinite,
        "episode" => verify::Horizon::Episode,
        n => match n.parse::<u32>() {
            Ok(n) if n > 0 => verify::Horizon::Steps(n),
            _ => {
                return Err(Error::Usage(format!(
                    "--horizon '{n}': use infinite, episode, or a positive number of steps"
                )))
            }
        },
    };
    o.expert = match a.expert {
        ExpertArg::First => verify::ExpertMode::First,
        ExpertArg::All => verify::ExpertMode::All,
    };
    o.thresholds = a.thresholds;
    if o.thresholds && o.horizon != verify::Horizon::Infinite {
        return Err(Error::Usage(
            "--thresholds needs --horizon infinite (finite horizons are solved in floating point)"
                .into(),
        ));
    }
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
        if eps <= BigRational::zero() || eps >= BigRational::new(1.into(), 2.into()) {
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
    if a.reward.contains(&RewardFn::Fairl) && o.eps.is_none() {
        return Err(Error::Usage(
            "--reward fairl has no finite oracle-discriminator reward: add --eps (e.g. --eps 1/10)"
                .into(),
        ));
    }
    Ok(o)
}

#[derive(clap::Args, Debug)]
struct ClaimsArgs {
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

#[derive(clap::Args, Debug)]
struct ExportArgs {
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

#[derive(clap::Args, Debug)]
struct ConformArgs {
    /// Trace files in the format of shared/conformance/FORMAT.md (JSON Lines, one episode a line).
    #[arg(required = true)]
    files: Vec<PathBuf>,
    /// Check as this variant only (default: each episode's own `variant` field, reference
    /// when absent); a file of the other variant is one variant-mismatch line.
    #[arg(long, value_enum)]
    variant: Option<VariantArg>,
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
        Command::Claims(a) => claims(a),
        Command::Export(a) => export(a),
        Command::Conform(a) => conform(a),
        Command::States(a) => states(a),
        Command::Render(a) => render(a),
        Command::Bench(a) => bench(a),
        Command::Demos(a) => demos(a),
        Command::Train(a) => train(a),
        Command::Reproduce(a) => reproduce(a),
        Command::Report(a) => report(a),
    }
}

fn verify(a: VerifyArgs) -> Result<()> {
    let opts = verify_options(&a)?;
    let gammas = match &a.gamma_grid {
        None => vec![opts.gamma.clone()],
        Some(g) => gamma_grid(g)?,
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
    let text = match a.format {
        VerifyFormat::Table => reports
            .iter()
            .map(verify::output::table)
            .collect::<Vec<_>>()
            .join("\n"),
        VerifyFormat::Csv => {
            // One header, then every gamma's rows (the gamma column tells them apart).
            let mut out = String::new();
            for (i, r) in reports.iter().enumerate() {
                let c = verify::output::csv(r);
                out.push_str(if i == 0 {
                    &c
                } else {
                    c.split_once('\n').map_or("", |x| x.1)
                });
            }
            out
        }
        VerifyFormat::Json if a.gamma_grid.is_none() => verify::output::json(&reports[0]) + "\n",
        VerifyFormat::Json => {
            let items: Vec<String> = reports.iter().map(verify::output::json).collect();
            format!("[\n{}\n]\n", items.join(",\n"))
        }
    };
    print_out(&text)
}

/// Parses `--gamma-grid`: a comma list of rationals or `LO:HI:N`.
fn gamma_grid(spec: &str) -> Result<Vec<BigRational>> {
    let bad = |why: &str| {
        Error::Usage(format!(
            "--gamma-grid '{spec}': {why}; use a comma list like 0.5,0.9,0.99 or LO:HI:N like 0.5:0.99:8, all strictly between 0 and 1"
        ))
    };
    let parts: Vec<&str> = spec.split(':').collect();
    let values: Vec<BigRational> = if parts.len() == 3 {
        let lo = verify::parse_rational(parts[0]).ok_or_else(|| bad("LO is not a number"))?;
        let hi = verify::parse_rational(parts[1]).ok_or_else(|| bad("HI is not a number"))?;
        let n: usize = parts[2]
            .trim()
            .parse()
            .map_err(|_| bad("N is not a whole number"))?;
        if !(2..=10_000).contains(&n) || hi <= lo {
            return Err(bad("need LO < HI and 2 <= N <= 10000"));
        }
        let step = (&hi - &lo) / BigRational::from_integer((n as i64 - 1).into());
        (0..n)
            .map(|k| &lo + &step * BigRational::from_integer((k as i64).into()))
            .collect()
    } else if parts.len() == 1 {
        spec.split(',')
            .map(|x| verify::parse_rational(x).ok_or_else(|| bad("a value is not a number")))
            .collect::<Result<_>>()?
    } else {
        return Err(bad("malformed"));
    };
    if values
        .iter()
        .any(|g| *g <= BigRational::zero() || *g >= BigRational::one())
    {
        return Err(bad("a value is outside (0, 1)"));
    }
    Ok(values)
}

/// A spinner on stderr (hidden when stderr is not a terminal, e.g. in CI).
fn progress_spinner() -> indicatif::ProgressBar {
    let bar = indicatif::ProgressBar::new_spinner();
    bar.set_draw_target(indicatif::ProgressDrawTarget::stderr());
    bar.enable_steady_tick(std::time::Duration::from_millis(120));
    bar
}

fn print_out(text: &str) -> Result<()> {
    let mut out = std::io::stdout().lock();
    out.write_all(text.as_bytes())
        .and_then(|()| out.flush())
        .or_else(ignore_broken_pipe)
}

fn claims(a: ClaimsArgs) -> Result<()> {
    let opts = verify_options(&VerifyArgs::oracle(
        &a.gamma,
        a.env.clone(),
        Vec::new(),
        a.variant,
        a.expert,
    ))?;
    if let Some(p) = &a.output {
        crate::atomic::check_writable(p)?;
    }
    let bar = progress_spinner();
    let rows = verify::claims::check_all(&opts, |m| bar.set_message(format!("claims: {m}")))?;
    bar.finish_and_clear();
    let text = match a.format {
        ClaimsFormat::Markdown => verify::claims::markdown(&rows, &opts),
        ClaimsFormat::Json => serde_json::to_string_pretty(&rows).expect("rows serialise") + "\n",
    };
    match &a.output {
        Some(p) => crate::atomic::write(p, text.as_bytes()),
        None => print_out(&text),
    }
}

fn export(a: ExportArgs) -> Result<()> {
    let ExportFormat::Drn = a.format;
    let mut opts = verify_options(&VerifyArgs::oracle(
        &a.gamma,
        vec![a.env],
        a.reward.clone(),
        a.variant,
        a.expert,
    ))?;
    opts.rewards.retain(|r| *r != RewardFn::Fairl);
    crate::atomic::check_writable(&a.output)?;
    let text = verify::export::drn(&opts, a.env)?;
    crate::atomic::write(&a.output, text.as_bytes())
}

fn conform(a: ConformArgs) -> Result<()> {
    let mut total = crate::conform::Summary::default();
    let stdout = std::io::stdout();
    for f in &a.files {
        let mut out = stdout.lock();
        match crate::conform::check_file(f, a.variant.map(Variant::from), &mut |line| {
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

#[derive(clap::Args, Debug)]
struct DemosArgs {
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

fn demos(a: DemosArgs) -> Result<()> {
    crate::atomic::check_writable(&a.output)?;
    let spec = EnvSpec::new(a.env, a.variant.into());
    let eps = crate::gail::minigrid::demos::expert_episodes(spec, a.episodes);
    crate::gail::minigrid::demos::write_jsonl(&a.output, &eps)
}

#[derive(clap::Args, Debug)]
#[command(group(clap::ArgGroup::new("objective").required(true).args(["reward", "env_reward"])))]
struct TrainArgs {
    /// The env: empty, doorkey, distshift1, gotodoor, redbluedoors, or a gymnasium id.
    #[arg(long, value_parser = parse_env)]
    env: EnvKind,
    /// GAIL reward row: positive, negative, neutral, const-positive, const-negative, dac,
    /// bounded-neutral, fairl.
    #[arg(long, value_parser = parse_reward)]
    reward: Option<RewardFn>,
    /// Train PPO on the env's own reward instead (the sanity baseline).
    #[arg(long)]
    env_reward: bool,
    /// The run seed.
    #[arg(long)]
    seed: u64,
    /// Rules to follow.
    #[arg(long, value_enum, default_value = "paper")]
    variant: VariantArg,
    /// Expert episodes used as demonstrations (GAIL rows).
    #[arg(long, default_value_t = 1000)]
    demo_episodes: usize,
    /// Evaluation sizes, comma separated (one evaluation each, from separate seeds).
    #[arg(long, value_delimiter = ',', default_value = "20,1000")]
    eval_episodes: Vec<usize>,
    #[command(flatten)]
    config: crate::gail::GailConfig,
    /// The output directory: curve.csv, timing.csv, eval.csv, config.toml.
    #[arg(short, long)]
    output: PathBuf,
}

/// Whether `flag` of the `train` subcommand was left at its default on this command line
/// (the paper's per-env frames and steps apply then). Re-reads the process arguments
/// through clap, so it sees exactly what `Cli::parse` saw.
fn train_flag_defaulted(flag: &str) -> bool {
    use clap::CommandFactory;
    let Ok(m) = Cli::command().try_get_matches_from(std::env::args_os()) else {
        return false;
    };
    m.subcommand_matches("train")
        .and_then(|t| t.value_source(flag))
        .is_none_or(|s| s == clap::parser::ValueSource::DefaultValue)
}

fn train(mut a: TrainArgs) -> Result<()> {
    use crate::gail::minigrid::{self, output, RunSpec};
    // Protocol §4 per env when not given: the paper's budget, and RedBlueDoors' 4096 steps.
    if train_flag_defaulted("frames") {
        a.config.frames = minigrid::paper_frames(a.env);
    }
    if train_flag_defaulted("num_steps") {
        a.config.num_steps = minigrid::paper_num_steps(a.env);
    }
    a.config
        .validate()
        .map_err(|e| Error::Usage(e.to_string()))?;
    if a.eval_episodes.contains(&0) {
        return Err(Error::Usage(
            "--eval-episodes: every size must be positive, e.g. 20,1000".into(),
        ));
    }
    std::fs::create_dir_all(&a.output).map_err(|e| {
        Error::Other(format!(
            "{}: cannot create the output directory ({e}): choose another -o DIR",
            a.output.display()
        ))
    })?;
    crate::atomic::check_writable(&a.output.join("curve.csv"))?;
    let spec = RunSpec {
        env: a.env,
        variant: a.variant.into(),
        reward: if a.env_reward { None } else { a.reward },
        seed: a.seed,
        config: a.config.clone(),
        demo_episodes: a.demo_episodes,
        eval_episodes: a.eval_episodes.clone(),
    };
    let total = a.config.num_updates(a.config.frames) * a.config.batch_size() as u64;
    let bar = indicatif::ProgressBar::with_draw_target(
        Some(total),
        indicatif::ProgressDrawTarget::stderr(),
    );
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{prefix} [{bar:30}] {human_pos}/{human_len} frames, {per_sec}, ETA {eta} {msg}",
        )
        .expect("a valid template")
        .progress_chars("=> "),
    );
    bar.set_prefix(format!(
        "{} {} seed {}",
        a.env,
        spec.reward.map_or("env-reward", |r| r.name()),
        a.seed
    ));
    let out = minigrid::run(&spec, |s| {
        bar.set_position(s.frames);
        if let Some(sr) = s.success_rate {
            bar.set_message(format!("success {sr:.3}"));
        }
    })?;
    bar.finish_and_clear();
    output::write_run(&a.output, &spec, &out)?;
    for e in &out.evals {
        eprintln!(
            "eval {} episodes: success rate {:.3}, mean return {:.4}",
            e.episodes, e.success_rate, e.mean_return
        );
    }
    Ok(())
}

// ---------------------------------------------------------------------------------------------
// reproduce and report (the experiments module).
// ---------------------------------------------------------------------------------------------

#[derive(clap::Args, Debug)]
#[command(after_help = "\
Scenario file (TOML; unknown keys are errors; full example: scenarios/table1.toml):
  name = \"table1\"                   id, cited in RESULTS.md
  variant = \"paper\"                 env rules: paper (default) or reference
  seeds = [1, 2, 4]                 seeds of every env without its own
  rewards = [\"positive\", ..., \"env-reward\"]   rows in table order; env-reward = PPO baseline
  demo_episodes = 1000              expert episodes
  eval_episodes = [20, 1000]        per seed: [the paper's protocol, the large evaluation]
  [envs.<env>]                      empty, doorkey, distshift1, gotodoor, redbluedoors
  frames = 200000                   frame budget (required); seeds = [..] optional;
                                    num_steps = N optional (protocol: RedBlueDoors 4096)
  [train]                           the learner's hyperparameters, one set for all runs:
                                    the fields of gail::GailConfig except frames; missing
                                    keys take protocol section 4's defaults
Output directory: DIR/scenario.toml (copy), DIR/summary.csv (one row per run),
DIR/runs/<env>/<reward>/seed<S>/{curve.csv, eval.csv, timing.csv, done.json}.
Split the grid over machines with --shard 1/3, 2/3, 3/3 (or --shard slurm in a Slurm array,
scripts/slurm/): shards may write into one shared DIR at the same time (pass --resume);
otherwise gather the runs/ trees into one DIR and run `reproduce --resume` there once.")]
struct ReproduceArgs {
    /// The scenario file (TOML).
    scenario: PathBuf,
    /// The output directory.
    #[arg(short, long)]
    output: PathBuf,
    /// Runs trained at the same time (default: the number of cores); results do not depend on it.
    #[arg(short, long)]
    jobs: Option<usize>,
    /// Threads inside each run (default: cores / jobs, at least 1); results do not depend on it.
    #[arg(long)]
    threads_per_run: Option<usize>,
    /// Take only the i-th of n interleaved parts of the grid (run k belongs to part k mod n + 1);
    /// `slurm`: i and n from the Slurm array task's SLURM_ARRAY_TASK_* variables.
    #[arg(long, default_value = "1/1")]
    shard: String,
    /// Keep the finished runs in the output directory, redo interrupted ones, run the rest.
    #[arg(long)]
    resume: bool,
    /// Use an output directory that holds a different scenario: adopt the new one there,
    /// keeping the runs whose settings did not change (implies --resume).
    #[arg(long)]
    force: bool,
    /// For tests of the plumbing only: a deterministic stand-in learner (learns nothing).
    #[arg(long, hide = true)]
    fake_runner: bool,
}

#[derive(clap::Args, Debug)]
struct ReportArgs {
    /// The output directory of `rewardbias reproduce`.
    dir: PathBuf,
    /// The Markdown file: its generated section (between the markers) is replaced, the rest
    /// kept; created if missing.
    #[arg(short, long, default_value = "RESULTS.md")]
    output: PathBuf,
    /// The paper's Table 1 (a data file citing its source).
    #[arg(long, default_value = "scenarios/paper_table1.csv")]
    paper: PathBuf,
}

fn reproduce(a: ReproduceArgs) -> Result<()> {
    use crate::experiments::{self, ReproduceOptions, Shard};
    let shard: Shard = experiments::slurm::parse_shard_arg(&a.shard).map_err(Error::Usage)?;
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    if a.jobs == Some(0) || a.threads_per_run == Some(0) {
        return Err(Error::Usage(
            "--jobs and --threads-per-run must be at least 1, e.g. --jobs 2".into(),
        ));
    }
    let jobs = a.jobs.unwrap_or(cores);
    let opts = ReproduceOptions {
        scenario: a.scenario.clone(),
        out: a.output.clone(),
        jobs,
        threads_per_run: a.threads_per_run.unwrap_or((cores / jobs).max(1)),
        shard,
        resume: a.resume || a.force,
        force: a.force,
        progress: true,
    };
    let outcome = if a.fake_runner {
        experiments::reproduce_with(&opts, "fake", &|spec, cb| experiments::fake::run(spec, cb))?
    } else {
        experiments::reproduce(&opts)?
    };
    eprintln!(
        "reproduce: shard {shard} has {} of the grid's {} runs: ran {}, skipped {} finished (of the ran, {} redone after an interruption or change); {} of {} runs of the grid are finished; summary in {}",
        outcome.in_shard,
        outcome.grid,
        outcome.ran,
        outcome.skipped,
        outcome.redone,
        outcome.done,
        outcome.grid,
        a.output.join("summary.csv").display()
    );
    if outcome.done == outcome.grid {
        eprintln!(
            "next: rewardbias report {} -o RESULTS.md",
            a.output.display()
        );
    }
    Ok(())
}

fn report(a: ReportArgs) -> Result<()> {
    let out = crate::experiments::report(&crate::experiments::ReportOptions {
        dir: a.dir,
        output: a.output,
        paper: a.paper,
    })?;
    for w in &out.warnings {
        eprintln!("warning: {w}");
    }
    eprintln!(
        "report: wrote {} and {} plots",
        out.output.display(),
        out.plots.len()
    );
    Ok(())
}
