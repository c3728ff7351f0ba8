#!/bin/bash
# DeepSDF training data for a whole dataset as a Slurm job array: each array
# task converts and samples its own share of the split (cloudsdf preprocess
# --shard slurm), so the tasks never overlap and together cover every shape.
#
# Run:
#   sbatch --array=0-99 examples/slurm_preprocess.sbatch SOURCE SPLIT DATA_DIR [NAME]
#     SOURCE    folder of clouds (<class>/<instance>.ply ...: see `cloudsdf preprocess --help`)
#     SPLIT     DeepSDF split .json; DATA_DIR  output root; NAME  dataset folder name
#   Task k of --array=0-(N-1) takes shapes j with j mod N == k of the sorted split;
#   --array=1-N and --array=0-M:S map the same way (shard count from the range).
#
# Binary: $CLOUDSDF if set, else `cloudsdf` on PATH (tools/bootstrap.sh links
#   /usr/local/bin/cloudsdf), else build/cloudsdf of the checkout this script
#   is in (or of the submit directory).
# CPUs: 2 per task by default; more with sbatch --cpus-per-task=16 (the threads
#   follow SLURM_CPUS_PER_TASK). Memory: 2G (a Corn50 shape at the default 256^3
#   peaked at 146 MB); raise
#   --mem with --resolution.
# Extra preprocess options: CLOUDSDF_ARGS="--rotations 32 --resolution 256" sbatch ...
#
# Resume: submit the same command again after a crash, time-out, scancel or
#   preemption: shapes whose outputs all exist are skipped, files appear only
#   complete (written to hidden temporaries, renamed into place), SIGTERM
#   (scancel, time limit, preemption) stops a task cleanly (exit 143), and
#   temporaries a SIGKILL left are removed by the next run of that shard.
# Resubmit only some indices: keep the first submission's shard count with
#   CLOUDSDF_SHARDS=N (its task count; indices 0..N-1), e.g. tasks 4 and 7 of 0-99:
#     CLOUDSDF_SHARDS=100 sbatch --array=4,7 examples/slurm_preprocess.sbatch SOURCE SPLIT DATA_DIR
#   Without CLOUDSDF_SHARDS the count comes from the array's range (--array=0,2,5 of
#   a first 0-5 works; --array=4 alone would mean one shard of everything).
# Logs: cloudsdf-preprocess-<job>_<task>.log in the submit directory, appended
#   per attempt (requeue); failed shapes are listed at the end and make the
#   task exit nonzero. Measured on a real Slurm 22.05: docs/slurm.md.
#
#SBATCH --job-name=cloudsdf-preprocess
#SBATCH --cpus-per-task=2
#SBATCH --mem=2G
#SBATCH --time=04:00:00
#SBATCH --output=cloudsdf-preprocess-%A_%a.log
#SBATCH --open-mode=append
#SBATCH --requeue
set -euo pipefail

usage="usage: sbatch --array=0-N slurm_preprocess.sbatch SOURCE SPLIT DATA_DIR [NAME]"
if [ $# -lt 3 ] || [ $# -gt 4 ]; then
    echo "error: expected 3 or 4 arguments, got $#" >&2
    echo "$usage" >&2
    exit 2
fi
SOURCE=$1 SPLIT=$2 DATA_DIR=$3 NAME=${4:-}

# Slurm runs a copy of this script from its spool directory: the original
# path is the job's Command.
script=$0
if [ -n "${SLURM_JOB_ID:-}" ] && command -v scontrol >/dev/null 2>&1; then
    command_path=$(scontrol show job "$SLURM_JOB_ID" 2>/dev/null |
                   sed -n 's/^ *Command=\([^ ]*\).*/\1/p' | head -n 1) || true
    [ -f "${command_path:-}" ] && script=$command_path
fi
if [ -n "${CLOUDSDF:-}" ]; then
    binary=$CLOUDSDF
elif command -v cloudsdf >/dev/null 2>&1; then
    binary=$(command -v cloudsdf)
elif [ -x "$(dirname "$script")/../build/cloudsdf" ]; then
    binary=$(dirname "$script")/../build/cloudsdf
elif [ -x "${SLURM_SUBMIT_DIR:-.}/build/cloudsdf" ]; then
    binary=${SLURM_SUBMIT_DIR:-.}/build/cloudsdf
else
    echo "error: cloudsdf not found: set CLOUDSDF=/path/to/cloudsdf, or run tools/bootstrap.sh" \
         "(links /usr/local/bin/cloudsdf), or build it in build/ beside examples/" >&2
    exit 127
fi

echo "cloudsdf-preprocess: job ${SLURM_ARRAY_JOB_ID:-?}_${SLURM_ARRAY_TASK_ID:-?}" \
     "attempt $((${SLURM_RESTART_COUNT:-0} + 1)) on $(hostname -s) at $(date -u +%FT%TZ)," \
     "${SLURM_CPUS_PER_TASK:-all} CPUs, $binary" >&2
# One shape at a time, all of the task's CPUs on it (--threads 0: every core).
# exec: the signals Slurm sends reach cloudsdf itself.
exec "$binary" preprocess \
    --source "$SOURCE" --split "$SPLIT" --data-dir "$DATA_DIR" ${NAME:+--name "$NAME"} \
    --shard slurm ${CLOUDSDF_SHARDS:+--shards "$CLOUDSDF_SHARDS"} \
    --jobs 1 --threads "${SLURM_CPUS_PER_TASK:-0}" --quiet \
    ${CLOUDSDF_ARGS:-}
