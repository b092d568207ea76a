#!/usr/bin/env bash
# The CLI contract (DESIGN.md): --help, exit codes, one `error: FILE: ...` line on failure,
# --json documents, determinism, atomic writes under SIGKILL.
set -uo pipefail
d3p=$1 build=$2
work="$build/test-work/cli"
rm -rf "$work" && mkdir -p "$work" && cd "$work" || exit 1
py=/usr/bin/python3
pass=0 fail=0
check() {  # check NAME COMMAND...: the command must succeed
  local name=$1; shift
  if "$@"; then pass=$((pass + 1)); else fail=$((fail + 1)); echo "FAILED: $name"; fi
}
# fails_with NAME PATTERN COMMAND...: exit 1, stderr one line starting "error: " matching PATTERN
fails_with() {
  local name=$1 pattern=$2; shift 2
  "$@" >out.txt 2>err.txt; local rc=$?
  local lines; lines=$(wc -l <err.txt)
  if [ $rc -eq 1 ] && [ "$lines" -eq 1 ] && grep -qE "^error: .*$pattern" err.txt; then
    pass=$((pass + 1))
  else
    fail=$((fail + 1)); echo "FAILED: $name (rc=$rc, stderr:)"; cat err.txt
  fi
}

check "help" "$d3p" --help
check "info help" bash -c "'$d3p' info --help | grep -q FILE"
check "synth" "$d3p" synth -o a.h5 --episodes 3 --image-size 32 --seed 5
check "synth again" "$d3p" synth -o b.h5 --episodes 3 --image-size 32 --seed 5
check "same options, same bytes" cmp -s a.h5 b.h5
check "validate" "$d3p" validate a.h5
"$d3p" info a.h5 --json >info.json
check "info json keys" $py -c "
import json; j = json.load(open('info.json'))
for k in ['format_version','episodes','frames','windows','cameras','qpos_dim','action_dim','fps','horizon','chunk','pad_mode','stats','provenance','file_bytes','compression_ratio']:
    assert k in j, k
assert j['episodes'] == 3 and j['qpos_dim'] == 8 and j['cameras'][0] == {'name': 'front', 'height': 32, 'width': 32}
assert j['windows'] == j['frames'] - 3 * j['horizon']
"
check "info text" bash -c "'$d3p' info a.h5 | grep -q 'cameras     front 32x32, wrist 32x32'"
check "split" bash -c "'$d3p' split a.h5 --val 0.34 --seed 1 | grep -q 'train 2 val 1'"
check "split shows in info" bash -c "'$d3p' info a.h5 --json | grep -q '\"val\"'"
check "stats" bash -c "'$d3p' stats a.h5 | grep -q gripper_open"
check "merge" "$d3p" merge a.h5 b.h5 -o m.h5
check "merged validates" "$d3p" validate m.h5
"$d3p" synth -o c.h5 --episodes 2 --image-size 16 >/dev/null
fails_with "merge incompatible" "c.h5: incompatible with a.h5: camera 0 is front 32x32 vs front 16x16" \
  "$d3p" merge a.h5 c.h5 -o bad.h5
check "no output after refused merge" test ! -e bad.h5
fails_with "missing file" "nope.h5: cannot open" "$d3p" info nope.h5
echo "hello" >text.h5
fails_with "not hdf5" "text.h5: not an HDF5 file" "$d3p" info text.h5
head -c 20000 a.h5 >cut.h5
fails_with "truncated" "cut.h5: " "$d3p" info cut.h5
fails_with "truncated validate" "cut.h5: " "$d3p" validate cut.h5
$py -c "import h5py; f = h5py.File('other.h5', 'w'); f['data/x'] = [1, 2]"
fails_with "other layout" "other.h5: /: attribute 'format' missing: not a d3p dataset" "$d3p" info other.h5
fails_with "bad flag" "--frobnicate" "$d3p" info a.h5 --frobnicate
"$d3p" validate other.h5 --json >v.json; rc=$?
check "validate json on foreign file exits 1" test $rc -eq 1
check "validate json lists the problem" $py -c "
import json; j = json.load(open('v.json')); assert j['valid'] is False and j['problems'][0]['object'] == '/'"
"$d3p" bench loader a.h5 --windows 200 --repeats 1 --json >bench.json
check "bench loader json" $py -c "
import json; j = json.load(open('bench.json')); assert j['windows_per_s'] > 0 and j['bound_windows_per_s'] > 0"

# SIGKILL mid-write: the previous file survives byte for byte, the next run succeeds.
cp a.h5 keep.h5
"$d3p" synth -o a.h5 --episodes 400 --image-size 96 >/dev/null 2>&1 &
pid=$!
for _ in $(seq 1 400); do [ -s a.h5.partial ] && break; sleep 0.02; done
sleep 0.3
kill -9 $pid; wait $pid 2>/dev/null
check "killed writer left the old file" cmp -s a.h5 keep.h5
check "old file still valid" "$d3p" validate a.h5
check "next run succeeds" "$d3p" synth -o a.h5 --episodes 2 --image-size 32
check "and is valid" "$d3p" validate a.h5

echo "cli contract: $pass passed, $fail failed"
[ $fail -eq 0 ]
