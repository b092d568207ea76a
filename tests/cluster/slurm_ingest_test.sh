#!/usr/bin/env bash
# Through the real local Slurm (slurm/local.sh, started by the ctest fixture): the job templates
# slurm/ingest_array.sbatch (2 array tasks, `d3p ingest --shard I/2`) and slurm/merge.sbatch
# (afterok dependency) submitted by slurm/submit_ingest.sh; the merged file must be cmp-equal to
# the unsharded `d3p ingest` run here. Inputs: robomimic files written by h5py.
#   slurm_ingest_test.sh D3P SOURCE_DIR FIXTURES_PY WORKDIR
set -uo pipefail
d3p=$1 src=$2 fixtures=$3 work=$4
eval "$("$src/slurm/local.sh" env)"
rm -rf "$work" && mkdir -p "$work" && cd "$work" || exit 1
fail() { echo "FAILED: $*"; for f in "$work"/*.log; do echo "== $f"; cat "$f"; done; exit 1; }
source "$src/tests/cluster/slurm_lib.sh"  # queued, wait_gone

/usr/bin/python3 "$fixtures" robomimic a.hdf5 || exit 1
/usr/bin/python3 "$fixtures" robomimic b.hdf5 || exit 1
printf '# inputs, in episode order\n%s\n%s\n' "$work/a.hdf5" "$work/b.hdf5" > inputs.txt
args="--image-size 16 --horizon 2 --chunk 3 --action command"
# shellcheck disable=SC2086
"$d3p" ingest "$work/a.hdf5" "$work/b.hdf5" -o all.h5 $args >/dev/null 2>&1 || fail "unsharded ingest"

jobs=$(D3P=$d3p D3P_INPUT_LIST=$work/inputs.txt D3P_SHARDS=$work/shards D3P_INGEST_ARGS=$args \
       D3P_OUT=$work/merged.h5 "$src/slurm/submit_ingest.sh" 2 --chdir="$work") ||
  fail "submit_ingest.sh"
echo "$jobs"
array=$(sed -E 's/^ingest array job ([0-9]+).*/\1/' <<<"$jobs")
merge=$(sed -E 's/.*merge job ([0-9]+).*/\1/' <<<"$jobs")
wait_gone "$array" 120
wait_gone "$merge" 120
state=$(scontrol show job "$merge" | grep -oE 'JobState=[A-Z_]+')
[[ $state == JobState=COMPLETED ]] || fail "merge job $merge ended $state"
grep -q "shard 0/2" d3p-ingest-"$array"_0.log || fail "task 0 did not run shard 0/2"
grep -q "shard 1/2" d3p-ingest-"$array"_1.log || fail "task 1 did not run shard 1/2"
[[ -f shards/shard_0.h5 && -f shards/shard_1.h5 ]] || fail "shards missing"
cmp merged.h5 all.h5 || fail "merged.h5 differs from the unsharded conversion"
echo "slurm ingest array: 2 shards + merge == unsharded (cmp)"
