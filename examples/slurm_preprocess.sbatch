#!/bin/bash
# DeepSDF training data for a whole dataset on a cluster, as a SLURM job array:
# each array task converts and samples its own share of the split
# (cloudsdf preprocess --shard slurm: shapes k with k mod COUNT == task index),
# so the tasks never overlap and together cover every instance.
#
#   sbatch --array=0-99 examples/slurm_preprocess.sbatch scans/ train.json data/ corn50
#
# Re-submitting the same array after a crash, a time-out or a preemption
# resumes: shapes whose outputs all exist are skipped, and files appear only
# complete (written beside their targets, renamed into place). Failed shapes
# are listed at the end of each task's log and make the task exit nonzero.
#
#SBATCH --job-name=cloudsdf-preprocess
#SBATCH --cpus-per-task=8
#SBATCH --mem=8G
#SBATCH --time=04:00:00
#SBATCH --output=cloudsdf-preprocess-%A_%a.log
#SBATCH --requeue
set -euo pipefail

SOURCE=${1:?usage: sbatch --array=0-N slurm_preprocess.sbatch SOURCE SPLIT DATA_DIR [NAME]}
SPLIT=${2:?split .json}
DATA_DIR=${3:?output data directory}
NAME=${4:-}
CLOUDSDF=${CLOUDSDF:-cloudsdf}   # path to the binary if it is not on PATH

# One job per task, all of its cores for that shape (TBB arenas share them).
# Extra arguments (e.g. --rotations 32, --resolution 256) go in CLOUDSDF_ARGS.
exec "$CLOUDSDF" preprocess \
    --source "$SOURCE" --split "$SPLIT" --data-dir "$DATA_DIR" ${NAME:+--name "$NAME"} \
    --shard slurm --jobs 1 --threads "${SLURM_CPUS_PER_TASK:-0}" --quiet \
    ${CLOUDSDF_ARGS:-}
