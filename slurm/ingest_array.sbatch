#!/bin/bash
# Sharded conversion: one array task per shard, each running `d3p ingest --shard I/N` on the
# whole input list and writing SHARDS/shard_I.h5. Then slurm/merge.sbatch (a job that depends
# on this one, afterok) runs `d3p merge`, which gives the same bytes as the unsharded
# `d3p ingest INPUTS... -o OUT.h5` with the same flags. slurm/submit_ingest.sh submits both:
#
#   slurm/submit_ingest.sh 8                      (8 shards; edit the variables below first)
#
# or by hand:
#
#   jid=$(sbatch --parsable --array=0-7 slurm/ingest_array.sbatch)
#   sbatch --dependency=afterok:$jid slurm/merge.sbatch
#
# Shard I converts the contiguous block I*E/N .. (I+1)*E/N of the E episodes that the inputs
# list (every task opens every input to list them; each input is hashed by one task only), so
# use at most E shards. docs/cluster.md has the rule and what merge checks.
#
#SBATCH --job-name=d3p-ingest
#SBATCH --array=0-3
#SBATCH --ntasks=1
#SBATCH --cpus-per-task=1
#SBATCH --time=04:00:00
#SBATCH --output=d3p-ingest-%A_%a.log
set -euo pipefail

# ---- what users edit (or pass in the environment) ----
D3P=${D3P:-d3p}                              # the d3p binary (a path on every node)
INPUT_LIST=${D3P_INPUT_LIST:-inputs.txt}     # recordings / sim files, one path per line, in order
SHARDS=${D3P_SHARDS:-shards}                 # folder for shard_I.h5 (shared file system)
INGEST_ARGS=${D3P_INGEST_ARGS:-}             # the same flags as the unsharded run, e.g.
                                             #   "--map map.yaml --rate 10 --image-size 128"
SINCE=${D3P_SINCE:-}                         # a sharded update: the merged dataset to grow;
                                             #   only inputs not in it are converted (blocks
                                             #   may be empty: no shard file), and merge.sbatch
                                             #   appends the set to it (d3p merge --into)
# ------------------------------------------------------

I=${SLURM_ARRAY_TASK_ID:?run me as an array job (sbatch --array=0-N-1)}
# N is the array's task count; set D3P_SHARD_COUNT=N to rerun some tasks of an N-shard
# conversion alone (D3P_SHARD_COUNT=16 sbatch --array=5,9 slurm/ingest_array.sbatch).
N=${D3P_SHARD_COUNT:-${SLURM_ARRAY_TASK_COUNT:?run me as an array job (sbatch --array=0-N-1)}}
[[ -f $INPUT_LIST ]] || { echo "d3p-ingest: $INPUT_LIST: no such input list" >&2; exit 1; }
mapfile -t inputs < <(grep -v '^[[:space:]]*\(#\|$\)' "$INPUT_LIST")
mkdir -p "$SHARDS"
echo "d3p-ingest: shard $I/$N of ${#inputs[@]} inputs on $(hostname)"
# Jobs: decode on every CPU Slurm gave this task.
# shellcheck disable=SC2086
"$D3P" ingest "${inputs[@]}" -o "$SHARDS/shard_$I.h5" --shard "$I/$N" \
  --jobs "${SLURM_CPUS_PER_TASK:-1}" ${SINCE:+--since "$SINCE"} $INGEST_ARGS
