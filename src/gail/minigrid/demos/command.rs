//! `rewardbias demos`: its flags (clap; the doc comments are its `--help`) and the command.

use std::path::PathBuf;

use crate::envs::args::Task;
use crate::envs::EnvSpec;
use crate::error::Result;

/// `demos`' flags.
#[derive(clap::Args, Clone, Debug)]
pub struct Args {
    /// `--env` and `--variant`.
    #[command(flatten)]
    pub task: Task,
    /// Number of (successful) episodes, from seeds 1000000, 1000001, ...
    #[arg(short = 'n', long = "episodes", default_value_t = 1000)]
    pub episodes: usize,
    /// The JSONL file to write (atomically); format in `gail::minigrid::demos`.
    #[arg(short, long)]
    pub output: PathBuf,
}

/// `rewardbias demos`: [`super::write_expert_jsonl`].
pub fn run(args: Args) -> Result<()> {
    let spec = EnvSpec::new(args.task.env, args.task.variant);
    super::write_expert_jsonl(spec, args.episodes, &args.output)
}
