//! `rewardbias export`: its flags (clap; the doc comments are its `--help`) and the command.

use std::path::PathBuf;

use clap::ValueEnum;

use crate::envs::args::Task;
use crate::error::Result;
use crate::rational::GammaArg;
use crate::rewards::RewardFn;
use crate::verify::{ExpertArg, Options};

/// `export`'s flags.
#[derive(clap::Args, Clone, Debug)]
#[command(mut_arg("gamma", |a| a.help(
    "Discount factor (it only enters DAC's absorbing reward; check the file with \
     `R{\"name\"}max=? [ Cdiscount=G ]`, written in the file's header)"
)))]
pub struct Args {
    /// `--env` and `--variant`.
    #[command(flatten)]
    pub task: Task,
    /// Reward rows to attach as reward models (repeatable); all oracle rows by default.
    #[arg(long)]
    pub reward: Vec<RewardFn>,
    /// `--gamma`: it only enters DAC's absorbing reward.
    #[command(flatten)]
    pub gamma: GammaArg,
    /// `--expert`.
    #[command(flatten)]
    pub expert: ExpertArg,
    /// Output format (Storm's explicit DRN).
    #[arg(long, value_enum, default_value = "drn")]
    pub format: ExportFormat,
    /// The file to write (atomically).
    #[arg(short, long)]
    pub output: PathBuf,
    /// Also write this JSON side file: per reward model, rewardbias's exact optimal value of
    /// every initial state of the DRN file (its DRN state id, probability and value).
    #[arg(long)]
    pub values: Option<PathBuf>,
}

/// `export --format`.
#[derive(Clone, Copy, Debug, ValueEnum)]
pub enum ExportFormat {
    /// Storm's explicit format, exact rationals.
    Drn,
}

impl Args {
    /// The oracle analysis whose rows become reward models; FAIRL (no finite oracle reward)
    /// is left out.
    pub fn options(&self) -> Result<Options> {
        let (env, variant, gamma) = (self.task.env, self.task.variant, self.gamma.gamma()?);
        let rewards = self.reward.clone();
        let mut o = Options::oracle(gamma, vec![env], rewards, variant, self.expert.expert)?;
        o.rewards.retain(|r| *r != RewardFn::Fairl);
        Ok(o)
    }
}

/// `rewardbias export`: the DRN file of `--env` with a reward model per oracle row, written
/// atomically to `-o`, and with `--values` the exact start values beside it
/// ([`super::export`]).
pub fn run(args: Args) -> Result<()> {
    let ExportFormat::Drn = args.format;
    let opts = args.options()?;
    let (output, values) = (&args.output, args.values.as_deref());
    crate::fsutil::check_writable(output)?;
    if let Some(v) = values {
        crate::fsutil::check_writable(v)?;
    }
    let out = super::export(&opts, args.task.env, values.is_some())?;
    crate::fsutil::write(output, out.drn.as_bytes())?;
    match (values, out.values) {
        (Some(p), Some(text)) => crate::fsutil::write(p, text.as_bytes()),
        _ => Ok(()),
    }
}
