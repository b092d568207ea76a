#!/bin/bash
# Submits a sharded conversion: the ingest array (N tasks) and the merge job that waits for it.
#   slurm/submit_ingest.sh N [sbatch flags for both jobs...]
# Reads the same variables as slurm/ingest_array.sbatch and slurm/merge.sbatch (D3P,
# D3P_INPUT_LIST, D3P_SHARDS, D3P_INGEST_ARGS, D3P_OUT); sbatch passes the environment on.
# Prints the two job ids.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
n=${1:?usage: $0 N [sbatch flags...]}
shift
[[ $n =~ ^[1-9][0-9]*$ ]] || { echo "$0: N must be a positive integer, not '$n'" >&2; exit 2; }
array=$(sbatch --parsable --array=0-$((n - 1)) "$@" "$here/ingest_array.sbatch")
array=${array%%;*}
merge=$(sbatch --parsable --dependency=afterok:"$array" --kill-on-invalid-dep=yes "$@" \
  "$here/merge.sbatch")
echo "ingest array job $array ($n shards), merge job $merge (after it)"
