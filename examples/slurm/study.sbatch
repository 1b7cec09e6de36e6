#!/usr/bin/env bash
# A suspgpu study on Slurm: one array task per shard, then one merge job that runs only when
# every shard succeeded.
#
# Submit both jobs at once by running this file with bash (not sbatch) on a login node:
#
#     bash examples/slurm/study.sbatch                      # 4 shards of the default study
#     SUSPGPU_SHARDS=8 SUSPGPU_ARGS="--speeds 10:30 --backend gpu" \
#         bash examples/slurm/study.sbatch --partition=gpu --gres=gpu:1
#
# Arguments after the file name are handed to both sbatch calls (partition, account, GPUs,
# time limit, ...). What it does, if you prefer to type it yourself:
#
#     ARRAY_JOB_ID=$(sbatch --parsable --array=0-3 examples/slurm/study.sbatch)
#     sbatch --dependency=afterok:$ARRAY_JOB_ID --kill-on-invalid-dep=yes \
#         --wrap 'suspgpu merge results/shard-* -o results/merged'
#
# Each array task runs `suspgpu run $SUSPGPU_ARGS --shard -o results/shard-<task id>`; `--shard`
# alone reads K and N from SLURM_ARRAY_TASK_ID, _MIN and _COUNT, so the number of shards is the
# size of the array and nothing else has to agree with it. The merged folder holds the same
# results.csv, results.json (apart from wall times), figures and report as an unsharded run.
#
# Settings (environment variables; sbatch exports the submitting shell's environment to the jobs
# by default, so set them before submitting):
#   SUSPGPU_BIN      the suspgpu binary                 [default: suspgpu, from PATH]
#   SUSPGPU_ARGS     the study's flags, split on spaces [default: none: the configuration's
#                    defaults]; e.g. "--config study.toml" or "--speeds 10:30 --roads 20".
#                    Every shard must get the same flags: merge refuses shards of other studies.
#   SUSPGPU_RESULTS  folder for shard-K/ and merged/, relative to the submit folder
#                    [default: results]; it must be on a file system every node sees.
#   SUSPGPU_SHARDS   number of shards when submitting with bash [default: 4]
#
# The directives below apply when this file is submitted with sbatch; flags on the sbatch
# command line override them.
#SBATCH --job-name=suspgpu-study
#SBATCH --array=0-3
#SBATCH --output=slurm-%A_%a.out
#SBATCH --cpus-per-task=1
#SBATCH --time=02:00:00
# For the GPU backend, ask for a GPU per task (and use --backend gpu in SUSPGPU_ARGS):
##SBATCH --gres=gpu:1
set -euo pipefail

bin="${SUSPGPU_BIN:-suspgpu}"
results="${SUSPGPU_RESULTS:-results}"
# Intentionally split on spaces into separate flags.
read -r -a study <<<"${SUSPGPU_ARGS:-}"

# One array task: shard SLURM_ARRAY_TASK_ID of the array's tasks.
run_shard() {
  mkdir -p "$results"
  # A requeued task finds its own earlier folder; --force replaces it rather than failing.
  exec "$bin" run "${study[@]}" --shard --force -o "$results/shard-$SLURM_ARRAY_TASK_ID"
}

# A word quoted for the /bin/sh that runs a --wrap job.
sq() { printf "'%s'" "${1//\'/\'\\\'\'}"; }

# Outside a job: submit the array and the merge that waits for it; print both job ids.
submit() {
  local shards="${SUSPGPU_SHARDS:-4}" array_id merge_id
  if ! [[ "$shards" =~ ^[1-9][0-9]*$ ]]; then
    echo "SUSPGPU_SHARDS must be a positive whole number, not '$shards'" >&2
    exit 2
  fi
  array_id="$(sbatch --parsable --array="0-$((shards - 1))" "$@" "$0")"
  array_id="${array_id%%;*}" # --parsable prints "id;cluster" on federated clusters
  # afterok: only when every task of the array exited 0; kill-on-invalid-dep: if a shard fails
  # the merge is cancelled instead of pending forever.
  merge_id="$(sbatch --parsable --job-name=suspgpu-merge --output=slurm-%j.out \
    --dependency="afterok:$array_id" --kill-on-invalid-dep=yes "$@" \
    --wrap="exec $(sq "$bin") merge $(sq "$results")/shard-* -o $(sq "$results/merged")")"
  merge_id="${merge_id%%;*}"
  echo "submitted $shards shards as array job $array_id and the merge as job $merge_id;" \
    "results in $results/merged" >&2
  echo "ARRAY_JOB_ID=$array_id MERGE_JOB_ID=$merge_id"
}

if [ -n "${SLURM_ARRAY_TASK_ID:-}" ]; then
  run_shard
elif [ -n "${SLURM_JOB_ID:-}" ]; then
  echo "submit this file as an array job (sbatch --array=0-3 $0), or run it with bash to submit" \
    "the array and the merge" >&2
  exit 2
else
  submit "$@"
fi
