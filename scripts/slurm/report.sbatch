#!/bin/bash
# The job after a reproduce array (submit.sh makes it depend on the array with afterok):
# writes RESULTS.md and the plots from the output directory's files.
#
#   sbatch --dependency=afterok:JOBID scripts/slurm/report.sbatch OUTPUT_DIR [report options...]
#
#SBATCH --job-name=rewardbias-report
#SBATCH --cpus-per-task=1
#SBATCH --time=00:30:00
#SBATCH --output=slurm-%j.out

set -euo pipefail

if [ $# -lt 1 ]; then
    echo "usage: sbatch $0 OUTPUT_DIR [report options...]" >&2
    exit 2
fi
out=$1
shift
bin=${RB_BIN:-${SLURM_SUBMIT_DIR:-.}/target/release/rewardbias}
exec "$bin" report "$out" -o "$out/RESULTS.md" "$@"
