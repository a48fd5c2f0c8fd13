//! `rewardbias states`: its flags (clap; the doc comments are its `--help`) and the command:
//! an env's exact initial states ([`crate::envs::initial_states`]), every reachable
//! state-action pair ([`crate::mdp::pairs`]), or the merged MDP as this module's file
//! ([`super::write`]). It lives here, the highest of the layers it draws on.

use clap::ValueEnum;

use crate::envs::args::ENV_HELP;
use crate::envs::initial_states::{self, ListFormat};
use crate::envs::{EnvKind, EnvSpec, Variant};
use crate::error::{Error, Result};
use crate::fsutil::MaybeOutput;
use crate::mdp::pairs::{Pairs, PairsFormat};

/// `states --format`.
#[derive(Clone, Copy, Debug, ValueEnum)]
pub enum StatesFormat {
    /// One JSON object a line.
    Jsonl,
    /// CSV with a header; the grid is a JSON string (initial states only).
    Csv,
    /// numpy's .npz arrays (with --pairs; needs -o).
    Npz,
    /// With --pairs: the merged MDP `verify` solves, as a finite-MDP file of
    /// docs/mdp-format.md (`verify --mdp FILE` reads it back).
    Mdp,
}

/// `states`' flags.
#[derive(clap::Args, Clone, Debug)]
pub struct Args {
    /// The env (its `--help` is [`ENV_HELP`]).
    #[arg(long, help = ENV_HELP)]
    pub env: EnvKind,
    /// Rules to follow: reference by default for the initial states (to compare with the
    /// Python package), paper with --pairs (as `verify`, whose --reward-table reads the ids).
    #[arg(long, value_enum)]
    pub variant: Option<Variant>,
    /// Output format.
    #[arg(long, value_enum, default_value = "jsonl")]
    pub format: StatesFormat,
    /// Print only the number of initial states (with --pairs: of pairs).
    #[arg(long)]
    pub count: bool,
    /// Every reachable state-action pair instead of the initial states (docs/pairs.md).
    #[arg(long)]
    pub pairs: bool,
    /// `-o`.
    #[command(flatten)]
    pub out: MaybeOutput,
}

/// `rewardbias states`: the flags checked together first (`--count` overrides `--format`),
/// then one listing or count.
pub fn run(a: Args) -> Result<()> {
    let out = a.out.output.as_deref();
    let usage = |m: &str| Err(Error::Usage(m.into()));
    if a.pairs && matches!(a.format, StatesFormat::Mdp) && !a.count {
        let spec = EnvSpec::new(a.env, a.variant.unwrap_or(Variant::Paper));
        let m = super::write::from_task(&crate::mdp::builder::build(spec));
        // `-o FILE.npz`: the npz form of the same file (docs/mdp-format.md).
        if let Some(p) = out.filter(|p| p.extension().is_some_and(|e| e == "npz")) {
            return super::npz::write(&m, p);
        }
        let text = super::write::to_json(&m);
        return crate::fsutil::write_or_print(out, text.as_bytes());
    }
    if a.pairs {
        let format =
            match a.format {
                _ if a.count => None,
                StatesFormat::Jsonl => Some(PairsFormat::Jsonl),
                StatesFormat::Npz if out.is_some() => Some(PairsFormat::Npz),
                StatesFormat::Npz => {
                    return usage("--format npz writes a binary archive: add -o FILE.npz")
                }
                StatesFormat::Mdp => None,
                StatesFormat::Csv => return usage(
                    "--pairs writes jsonl or npz: use --format jsonl or --format npz -o FILE.npz",
                ),
            };
        let pairs = Pairs::build(EnvSpec::new(a.env, a.variant.unwrap_or(Variant::Paper)));
        return match format {
            None => Ok(println!("{}", pairs.n_pairs())),
            Some(f) => pairs.write_to(f, out),
        };
    }
    let format = match a.format {
        _ if a.count => None,
        StatesFormat::Jsonl => Some(ListFormat::Jsonl),
        StatesFormat::Csv => Some(ListFormat::Csv),
        StatesFormat::Npz | StatesFormat::Mdp => {
            return usage(
                "--format npz and mdp are for --pairs; list initial states as jsonl or csv",
            )
        }
    };
    let spec = EnvSpec::new(a.env, a.variant.unwrap_or(Variant::Reference));
    match format {
        None => Ok(println!("{}", initial_states::count(spec))),
        Some(f) => crate::fsutil::write_or_print(out, &initial_states::listing(spec, f)),
    }
}
