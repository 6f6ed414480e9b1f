#!/usr/bin/env bash
# tools/slurm/sweep.sbatch: one `patchpanel sweep` spread over a Slurm job array, one
# shard per array task; then `patchpanel sweep merge` joins the shards (docs/latency.md).
#
#   sbatch --array=1-16 tools/slurm/sweep.sbatch                        # 16 shards
#   patchpanel sweep merge out/sweep-vision/shard-* --out out/sweep-vision/all
#
# Every task runs the same sweep (edit SWEEP below, or export it before sbatch) with
# --shard TASK/COUNT and its own --out; a task that was cut short is resubmitted with the
# same array index and goes on (--resume). Run it from the project's root on a shared
# file system, the build in build/ (tools/dev build).
#SBATCH --job-name=patchpanel-sweep
#SBATCH --cpus-per-task=2
#SBATCH --time=02:00:00
#SBATCH --output=out/slurm-%A_%a.log
set -euo pipefail
: "${SLURM_ARRAY_TASK_ID:?submit as an array: sbatch --array=1-N tools/slurm/sweep.sbatch}"
: "${SLURM_ARRAY_TASK_COUNT:?submit as an array: sbatch --array=1-N tools/slurm/sweep.sbatch}"
SWEEP_OUT=${SWEEP_OUT:-out/sweep-vision}
SWEEP=${SWEEP:-"topology/yale_juggler.toml --set link[00:0-20:0].latency_us=0:40000:2000 --set link[00:0-20:0].mode=pipelined --seeds 8 --duration 300"}
out="$SWEEP_OUT/shard-$SLURM_ARRAY_TASK_ID"
resume=()
[ -f "$out/sweep.json" ] && resume=(--resume)
# shellcheck disable=SC2086  # SWEEP is a list of arguments
exec build/bin/patchpanel sweep $SWEEP --jobs "${SLURM_CPUS_PER_TASK:-1}" --quiet \
  --shard "$SLURM_ARRAY_TASK_ID/$SLURM_ARRAY_TASK_COUNT" --out "$out" "${resume[@]}"
