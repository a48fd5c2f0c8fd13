#!/bin/bash
# One task of a Slurm job array running `rewardbias reproduce` on a shared filesystem.
#
# Every task takes its shard of the scenario's grid from the array (--shard slurm reads
# SLURM_ARRAY_TASK_ID/MIN/MAX/STEP/COUNT) and writes into the same output directory: each run
# lands atomically in its own runs/<env>/<reward>/seed<S>/, and summary.csv is rewritten under a
# file lock from every task's finished runs, so there is no merge step. A task that dies or is
# requeued resumes: it keeps its finished runs and redoes only the unfinished ones.
#
# Submit through submit.sh (which adds the dependent report job), or by hand:
#   sbatch --array=1-8 scripts/slurm/reproduce.sbatch scenarios/table1.toml /shared/results/table1
# The array must be one range MIN-MAX[:STEP] (a %LIMIT throttle is fine); its size is the
# number of shards. Extra arguments after the two are passed to reproduce (e.g. --jobs 4).
#
# Environment: RB_BIN, the rewardbias binary (default: target/release/rewardbias in the
# submission directory, built beforehand with `cargo build --release`).
#
#SBATCH --job-name=rewardbias-reproduce
#SBATCH --cpus-per-task=4
#SBATCH --time=04:00:00
#SBATCH --requeue
#SBATCH --output=slurm-%A_%a.out

set -euo pipefail

if [ $# -lt 2 ]; then
    echo "usage: sbatch --array=1-N $0 SCENARIO.toml OUTPUT_DIR [reproduce options...]" >&2
    exit 2
fi
scenario=$1
out=$2
shift 2
bin=${RB_BIN:-${SLURM_SUBMIT_DIR:-.}/target/release/rewardbias}
if [ ! -x "$bin" ]; then
    echo "$0: $bin is not an executable: build it with cargo build --release, or set RB_BIN" >&2
    exit 2
fi

# One run at a time per CPU the task was given; results do not depend on it.
jobs=${SLURM_CPUS_PER_TASK:-1}
exec "$bin" reproduce "$scenario" -o "$out" --shard slurm --resume --jobs "$jobs" "$@"
