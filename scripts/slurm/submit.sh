#!/bin/bash
# Submits a scenario as a Slurm job array of SHARDS tasks, then `report` as a job that runs
# once every task has succeeded:
#
#   scripts/slurm/submit.sh SCENARIO.toml OUTPUT_DIR SHARDS [sbatch options...]
#   e.g. scripts/slurm/submit.sh scenarios/table1.toml /shared/results/table1 8 --partition=cpu
#
# Run it from the repository root after `cargo build --release` (or set RB_BIN to the binary);
# OUTPUT_DIR must be on a filesystem every node sees, with file locks. A failed task leaves
# the report job pending (afterok): resubmit the same command and the array redoes only the
# unfinished runs.

set -euo pipefail

if [ $# -lt 3 ]; then
    echo "usage: $0 SCENARIO.toml OUTPUT_DIR SHARDS [sbatch options...]" >&2
    exit 2
fi
scenario=$1
out=$2
shards=$3
shift 3
case $shards in
    '' | *[!0-9]* | 0)
        echo "$0: SHARDS must be a positive integer, got '$shards'" >&2
        exit 2
        ;;
esac
here=$(cd "$(dirname "$0")" && pwd)
mkdir -p "$out"

array=$(sbatch --parsable --array="1-$shards" "$@" "$here/reproduce.sbatch" "$scenario" "$out")
array=${array%%;*} # --parsable prints "jobid[;cluster]"
report=$(sbatch --parsable --dependency="afterok:$array" "$@" "$here/report.sbatch" "$out")
report=${report%%;*}
echo "reproduce array $array ($shards tasks), report job $report; results in $out"
