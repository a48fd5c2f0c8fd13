//! `phase`'s flags as given -> validated [`Options`]: every check and its one-line message
//! (naming the flag and the fix), shared by the command line and the Python package.
//!
//! # Complexity
//! Linear in the grids' lengths (plus one exact comparison per neighbouring pair).

use std::path::PathBuf;

use num_bigint::BigInt;
use num_traits::{One, Signed, Zero};

use super::direction::{default_thetas, Direction};
use super::{Options, Support};
use crate::envs::{EnvKind, Variant};
use crate::error::{Error, Result};
use crate::rational::Gamma;
use crate::verify::ExpertMode;

/// The output formats.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Format {
    /// Lines of at most 120 characters for a person.
    Table,
    /// One CSV line per change on a line.
    Csv,
    /// `{"tasks": [{"env", "support", "direction_lines", "gamma_lines", "boundaries"}]}`.
    Json,
}

/// `rewardbias phase`'s flags (clap; the doc comments are its `--help`).
#[derive(clap::Args, Clone, Debug)]
pub struct Args {
    /// Tasks (repeatable); all five by default.
    #[arg(long)]
    pub env: Vec<EnvKind>,
    /// Rules to follow.
    #[arg(long, value_enum, default_value = "paper")]
    pub variant: Variant,
    /// Supports (repeatable): `action` (the expert's action in every state) or `occupancy`
    /// (the pairs the expert visits from the initial states); both by default.
    #[arg(long, value_enum)]
    pub support: Vec<Support>,
    /// Which shortest-path actions count as expert: the lowest-index one, or all of them.
    #[arg(long, value_enum, default_value = "first")]
    pub expert: ExpertMode,
    /// The absorbing reward per step after a terminal as B:P, a ratio to p (integers, P != 0):
    /// 1:1 is the plane of DAC's rows. Without it: no absorbing reward.
    #[arg(long, allow_hyphen_values = true)]
    pub absorbing: Option<String>,
    /// The gamma lines: N (the N values k/(N+1)), LO:HI:N (N values from LO to HI), or an
    /// increasing comma list of rationals in (0, 1).
    #[arg(long, default_value = "64", allow_hyphen_values = true)]
    pub gammas: String,
    /// The direction lines: N (theta = -180 + 360 k/N degrees, k = 1..N, as integer
    /// directions), or a comma list of directions p:q in increasing angle on (-180, 180].
    #[arg(long, default_value = "64", allow_hyphen_values = true)]
    pub thetas: String,
    /// Extra direction lines, a comma list of integer directions p:q (e.g. 1:0,1:-1,0:-1, the
    /// positive, neutral and log D oracle rows at R = 1).
    #[arg(long, allow_hyphen_values = true)]
    pub directions: Option<String>,
    /// Output format.
    #[arg(long, value_enum, default_value = "table")]
    pub format: Format,
    /// Also write one SVG diagram per task and support into this directory.
    #[arg(long)]
    pub svg: Option<PathBuf>,
    /// Draw learned runs over the SVGs: a JSON file of paths of (D on the support, D off it)
    /// per run (src/phase/overlay.rs; scripts/phase-pictures writes one from diagnose).
    #[arg(long)]
    pub overlay: Option<PathBuf>,
    /// Write to this file (atomically) instead of standard output.
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    /// Draw the diagram of your own deterministic finite MDP (docs/mdp-format.md) instead of
    /// the five tasks.
    #[arg(long)]
    pub mdp: Option<PathBuf>,
}

/// Reads `--gammas`.
pub fn gammas_arg(s: &str) -> Result<Vec<Gamma>> {
    let hint =
        "use N (e.g. 64), LO:HI:N (e.g. 0.5:0.99:8) or an increasing comma list like 0.5,0.9,0.99";
    let bad = |why: &str| Error::Usage(format!("--gammas '{s}': {why}; {hint}"));
    let t = s.trim();
    if t.is_empty() {
        return Err(bad("the grid is empty"));
    }
    if let Ok(n) = t.parse::<usize>() {
        if !(1..=10_000).contains(&n) {
            return Err(bad("N must be between 1 and 10000"));
        }
        let d = BigInt::from(n + 1);
        return Ok((1..=n)
            .map(|k| {
                Gamma::new(num_rational::BigRational::new(k.into(), d.clone())).expect("in (0, 1)")
            })
            .collect());
    }
    if t.split(',').any(|x| x.trim().is_empty()) {
        return Err(bad("the grid has an empty entry"));
    }
    let g = Gamma::parse_grid(t)
        .map_err(|e| Error::Usage(e.replacen("--gamma-grid", "--gammas", 1)))?;
    if g.windows(2).any(|w| w[0] >= w[1]) {
        return Err(bad("the grid is not increasing"));
    }
    Ok(g)
}

fn directions_list(flag: &str, s: &str) -> Result<Vec<Direction>> {
    let t = s.trim();
    if t.is_empty() {
        return Err(Error::Usage(format!(
            "{flag} '{s}': the list is empty; give integer directions p:q like 1:0,1:-1,0:-1"
        )));
    }
    t.split(',')
        .map(|x| {
            Direction::parse(x).ok_or_else(|| {
                Error::Usage(format!(
                    "{flag} '{s}': '{x}' is not a direction; give integers p:q, not both 0, like 1:-1"
                ))
            })
        })
        .collect()
}

/// Reads `--thetas`.
pub fn thetas_arg(s: &str) -> Result<Vec<Direction>> {
    if let Ok(n) = s.trim().parse::<usize>() {
        if !(1..=10_000).contains(&n) {
            return Err(Error::Usage(format!(
                "--thetas {s}: the grid is empty or too large; use N between 1 and 10000 (e.g. 64) or directions p:q"
            )));
        }
        return Ok(default_thetas(n));
    }
    let d = directions_list("--thetas", s)?;
    if d.windows(2)
        .any(|w| w[0].cmp_angle(&w[1]) != std::cmp::Ordering::Less)
    {
        return Err(Error::Usage(format!(
            "--thetas '{s}': the directions are not in increasing angle on (-180, 180] degrees (or repeat one); sort them, e.g. 0:-1,1:-1,1:0,1:1"
        )));
    }
    Ok(d)
}

/// Reads `--absorbing B:P`.
pub fn absorbing_arg(s: &str) -> Result<(BigInt, BigInt)> {
    let bad = |why: &str| {
        Error::Usage(format!(
            "--absorbing '{s}': {why}; give the absorbing reward per step as a ratio B:P to p with integers and P != 0 (1:1 for DAC's rows), or drop --absorbing"
        ))
    };
    let (b, p) = s
        .trim()
        .split_once(':')
        .ok_or_else(|| bad("not of the form B:P"))?;
    let (b, p): (BigInt, BigInt) = (
        b.trim().parse().map_err(|_| bad("B is not an integer"))?,
        p.trim().parse().map_err(|_| bad("P is not an integer"))?,
    );
    if p.is_zero() {
        return Err(bad("P is 0 (b must be a multiple of p)"));
    }
    let (b, p) = if p.is_negative() { (-b, -p) } else { (b, p) };
    Ok((b, p))
}

impl Args {
    /// The validated options, or the first problem as a one-line usage error naming the flag.
    pub fn options(&self) -> Result<Options> {
        if let Some(p) = &self.mdp {
            let p = p.display();
            if !self.env.is_empty() {
                return Err(Error::Usage(format!(
                    "--mdp {p}: the file is the env: drop --env"
                )));
            }
            if self.variant != Variant::Paper {
                return Err(Error::Usage(format!(
                    "--mdp {p}: the file's transitions are its rules: drop --variant"
                )));
            }
            if self.overlay.is_some() {
                return Err(Error::Usage(format!(
                    "--mdp {p}: --overlay draws learned runs of the five tasks: drop --overlay"
                )));
            }
        }
        Ok(Options {
            envs: if self.mdp.is_some() {
                Vec::new()
            } else if self.env.is_empty() {
                EnvKind::ALL.to_vec()
            } else {
                self.env.clone()
            },
            supports: if self.support.is_empty() {
                vec![Support::Action, Support::Occupancy]
            } else {
                self.support.clone()
            },
            variant: self.variant,
            expert: self.expert,
            absorbing: self.absorbing.as_deref().map(absorbing_arg).transpose()?,
            gammas: gammas_arg(&self.gammas)?,
            thetas: thetas_arg(&self.thetas)?,
            directions: match &self.directions {
                None => Vec::new(),
                Some(d) => directions_list("--directions", d)?,
            },
            mdp: self.mdp.clone(),
        })
    }
}

/// `rewardbias phase`: the run under a progress spinner, the SVGs, then the output.
///
/// # Errors
/// As [`Args::options`], an overlay that cannot be read, or an output that cannot be written.
pub fn run(args: Args) -> Result<()> {
    let opts = args.options()?;
    if let Some(p) = &args.output {
        crate::fsutil::check_writable(p)?;
    }
    let overlay = match (&args.overlay, &args.svg) {
        (None, _) => Vec::new(),
        (Some(_), None) => {
            return Err(Error::Usage(
                "--overlay: the learned runs are drawn on the SVGs: add --svg DIR".into(),
            ))
        }
        (Some(f), Some(_)) => super::overlay::read(f, opts.ratio().is_one())?,
    };
    let bar = crate::progress::spinner();
    let ph = super::run(&opts, |m| bar.set_message(m.to_string()))?;
    bar.finish_and_clear();
    if let Some(dir) = &args.svg {
        super::svg::write_all(&ph, dir, &overlay)?;
    }
    let text = match args.format {
        Format::Json => super::output::json(&ph),
        Format::Csv => super::output::csv(&ph),
        Format::Table => super::output::table(&ph),
    };
    crate::fsutil::write_or_print(args.output.as_deref(), text.as_bytes())
}

impl Default for Args {
    /// The command line's defaults: `rewardbias phase` with no flags.
    fn default() -> Self {
        crate::cliargs::defaults("phase")
    }
}
