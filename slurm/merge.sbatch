#!/bin/bash
# The merge step of a sharded conversion (see slurm/ingest_array.sbatch): runs after every
# array task succeeded (sbatch --dependency=afterok:ARRAY_JOB_ID) and merges SHARDS/shard_*.h5
# into OUT. `d3p merge` checks that the shards are the complete set 0..N-1 of one conversion
# (same inputs, flags and d3p version) and refuses anything else, naming the files.
#
#SBATCH --job-name=d3p-merge
#SBATCH --ntasks=1
#SBATCH --cpus-per-task=1
#SBATCH --time=02:00:00
#SBATCH --output=d3p-merge-%j.log
set -euo pipefail

# ---- what users edit (or pass in the environment) ----
D3P=${D3P:-d3p}                 # the d3p binary
SHARDS=${D3P_SHARDS:-shards}    # where the array wrote shard_I.h5
OUT=${D3P_OUT:-all.h5}          # the merged dataset (written atomically)
KEEP_SHARDS=${D3P_KEEP_SHARDS:-1}  # 0: delete the shards once the merge succeeded
SINCE=${D3P_SINCE:-}            # a sharded update (ingest_array.sbatch's D3P_SINCE): append the
                                #   shards to this dataset in place instead of writing OUT
# ------------------------------------------------------

shopt -s nullglob
shards=("$SHARDS"/shard_*.h5)
if [[ -n $SINCE ]]; then
  # Every block empty: nothing was new, SINCE is up to date.
  (( ${#shards[@]} )) || { echo "d3p-merge: no new inputs: $SINCE is up to date"; exit 0; }
  "$D3P" merge "${shards[@]}" --into "$SINCE"
  OUT=$SINCE
else
  (( ${#shards[@]} )) || { echo "d3p-merge: no $SHARDS/shard_*.h5" >&2; exit 1; }
  "$D3P" merge "${shards[@]}" -o "$OUT"
fi
"$D3P" validate "$OUT" --skip-images
if [[ $KEEP_SHARDS == 0 ]]; then rm -f "${shards[@]}"; fi
