//! `rewardbias claims`: its flags (clap; the doc comments are its `--help`) and the command.

use clap::ValueEnum;

use crate::envs::args::Tasks;
use crate::error::{Error, Result};
use crate::fsutil::MaybeOutput;
use crate::rational::GammaArg;
use crate::verify::{ExpertArg, Options};

/// `claims`' flags.
#[derive(clap::Args, Clone, Debug)]
#[command(mut_arg("gamma", |a| a.help(
    "Discount factor at which the claims are read (thresholds are searched over all of (0,1))"
)))]
pub struct Args {
    /// `--gamma`: where the claims are read.
    #[command(flatten)]
    pub gamma: GammaArg,
    /// `--env` (repeatable) and `--variant`.
    #[command(flatten)]
    pub tasks: Tasks,
    /// `--expert`.
    #[command(flatten)]
    pub expert: ExpertArg,
    /// Output format.
    #[arg(long, value_enum, default_value = "markdown")]
    pub format: ClaimsFormat,
    /// The Markdown as one table line per claim and task with every column (up to ~550
    /// characters). The default fits 120 columns: the verdicts as a table, then the evidence
    /// and witnesses as a list.
    #[arg(long)]
    pub wide: bool,
    /// `-o`.
    #[command(flatten)]
    pub out: MaybeOutput,
}

/// `claims --format`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum ClaimsFormat {
    /// The table RESULTS.md shows.
    Markdown,
    /// A JSON list of {claim, env, verdict, guarantee, evidence, witness, proof}.
    Json,
}

impl Args {
    /// The analysis the claims are read from: the oracle discriminator, infinite horizon.
    pub fn options(&self) -> Result<Options> {
        let gamma = self.gamma.gamma()?;
        let (envs, variant) = (self.tasks.env.clone(), self.tasks.variant);
        Options::oracle(gamma, envs, Vec::new(), variant, self.expert.expert)
    }
}

/// `rewardbias claims`: checks every claim and writes the Markdown table (within 120
/// columns, or one line per claim with `--wide`) or the JSON list, atomically to `-o` or to
/// standard output.
pub fn run(args: Args) -> Result<()> {
    let opts = args.options()?;
    let markdown = args.format == ClaimsFormat::Markdown;
    if args.wide && !markdown {
        return Err(Error::Usage(
            "--wide is a layout of the Markdown table: drop it, or use --format markdown".into(),
        ));
    }
    let output = args.out.output.as_deref();
    if let Some(p) = output {
        crate::fsutil::check_writable(p)?;
    }
    let bar = crate::progress::spinner();
    let rows = super::check_all(&opts, |m| bar.set_message(format!("claims: {m}")))?;
    bar.finish_and_clear();
    let text = if markdown && args.wide {
        super::markdown(&rows, &opts)
    } else if markdown {
        super::markdown_narrow(&rows, &opts)
    } else {
        super::json(&rows)
    };
    crate::fsutil::write_or_print(output, text.as_bytes())
}
