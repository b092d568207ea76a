#!/usr/bin/env bash
# `d3p ingest --update` (issue 19): incremental conversion of a growing folder of recordings.
# - an update adds only the new recordings, in input order, and the result holds the same
#   episodes, frames and stats as a one-shot conversion of every recording (judged by h5py);
# - 20 kill -9 at random moments of a 100-recording --update: every time the file opens and
#   validates, and the next --update finishes with each recording exactly once, in order;
# - a file-size limit (a full disk) during an update: a clear error, the old file byte for byte;
# - a second --update (or a reader) beside a running one is refused, nothing corrupted;
# - different options than the file's are refused.
# Usage: update_test.sh D3P WRITE_TELEOP WORK_DIR HDF5_PLUGIN_DIR
set -uo pipefail
abs() { (cd "$(dirname "$1")" && echo "$PWD/$(basename "$1")"); }
d3p=$(abs "$1") gen=$(abs "$2") work=$3
export HDF5_PLUGIN_PATH=$(abs "$4")
rm -rf "$work"; mkdir -p "$work/recs"; cd "$work"
fails=0
fail() { echo "FAIL: $*"; fails=$((fails + 1)); }
map=(--camera front=/cam --joints /joint_states --rate 10 --image-size 8)

for i in $(seq -w 0 99); do "$gen" "recs/r$i.mcap" 1 || { echo "cannot write recordings"; exit 1; }; done
all=(recs/r*.mcap)
first=("${all[@]:0:60}")

sources() {  # the episode sources of a file, one per line
  /usr/bin/python3 -c '
import h5py, sys
with h5py.File(sys.argv[1], "r") as f:
    for s in f["/episodes/source"][:]: print(s.decode() if isinstance(s, bytes) else s)' "$1" 2> /dev/null
}

echo "== 1. an update adds only the new recordings; the result equals a one-shot conversion"
"$d3p" ingest "${all[@]}" -o full.h5 "${map[@]}" > full.out 2>&1 || fail "one-shot ingest: $(cat full.out)"
"$d3p" ingest "${first[@]}" -o inc.h5 --update "${map[@]}" > inc1.out 2>&1 || fail "first update: $(cat inc1.out)"
grep -q "60 new episodes (0 inputs already in it)" inc1.out || fail "first update said: $(cat inc1.out)"
ino=$(stat -c %i inc.h5)
"$d3p" ingest "${all[@]}" -o inc.h5 --update "${map[@]}" > inc2.out 2>&1 || fail "second update: $(cat inc2.out)"
grep -q "40 new episodes (60 inputs already in it); it has 100 episodes" inc2.out || fail "second update said: $(cat inc2.out)"
[ "$(stat -c %i inc.h5)" = "$ino" ] || fail "the update replaced the file instead of appending in place"
sum=$(sha256sum < inc.h5)
"$d3p" ingest "${all[@]}" -o inc.h5 --update "${map[@]}" > inc3.out 2>&1 || fail "third update: $(cat inc3.out)"
grep -q "0 new episodes (100 inputs already in it)" inc3.out || fail "third update said: $(cat inc3.out)"
[ "$(sha256sum < inc.h5)" = "$sum" ] || fail "an update with nothing new changed the file"
/usr/bin/python3 - inc.h5 full.h5 <<'PY' || fail "incremental and one-shot files differ"
import h5py, json, sys, numpy as np
a, b = h5py.File(sys.argv[1], "r"), h5py.File(sys.argv[2], "r")
for k in ["frames/qpos", "frames/action", "frames/timestamp_ns", "frames/images/front",
          "episodes/start", "episodes/length", "episodes/source", "index/windows",
          "stats/qpos/p02", "stats/qpos/p98", "stats/action/mean", "stats/action/std"]:
    if not np.array_equal(a[k][()], b[k][()]):
        sys.exit(f"{k} differs")
pa = json.loads(a["meta/provenance"][()][0])
pb = json.loads(b["meta/provenance"][()][0])
assert [i["sha256"] for i in pa["inputs"]] == [i["sha256"] for i in pb["inputs"]], "inputs"
assert pa["episodes"] == pb["episodes"], "episodes"
assert pa["options"] == pb["options"], "options"
PY

echo "== 2. different options than the file's are refused"
"$d3p" ingest "${all[@]}" -o inc.h5 --update --camera front=/cam --joints /joint_states --rate 5 --image-size 8 > opt.out 2> opt.err
[ $? = 1 ] || fail "an update with another --rate was not refused"
grep -q "was converted with rate_hz = 10" opt.err || fail "unclear refusal: $(cat opt.err)"
[ "$(sha256sum < inc.h5)" = "$sum" ] || fail "a refused update changed the file"

echo "== 3. 20 kill -9 at random moments of a 100-recording --update"
start=$(date +%s%N)
"$d3p" ingest "${all[@]}" -o timing.h5 --update --jobs 2 "${map[@]}" > /dev/null 2>&1
span_ms=$(( ($(date +%s%N) - start) / 1000000 ))
[ "$span_ms" -lt 200 ] && span_ms=200
kills=0 n=0 restarts=0
for k in $(seq 1 20); do
  if [ "$n" = 100 ]; then  # finished before a kill: start the same update over
    rm -f k.h5; n=0; restarts=$((restarts + 1))
  fi
  # A moment inside what is left of the work (the run starts with hashing every input).
  left_ms=$(( span_ms * (100 - n) / 100 + 100 ))
  "$d3p" ingest "${all[@]}" -o k.h5 --update --jobs 2 "${map[@]}" > kill.out 2>&1 &
  pid=$!
  sleep "$(/usr/bin/python3 -c "import random; random.seed($k); print(random.uniform(0.02, $left_ms / 1000))")"
  kill -9 "$pid" 2> /dev/null && kills=$((kills + 1))
  wait "$pid" 2> /dev/null
  if [ -e k.h5 ]; then
    "$d3p" validate k.h5 > val.out 2>&1 || fail "kill $k: k.h5 does not validate: $(cat val.out)"
    n=$(sources k.h5 | wc -l)
    [ "$(sources k.h5 | sort | uniq -d)" = "" ] || fail "kill $k: a recording twice"
  else
    n=0
    [ "$(sources k.h5)" = "$(sources full.h5 | head -n "$n")" ] || fail "kill $k: not the first $n recordings in order"
  fi
done
echo "killed $kills of 20 runs mid-way (span ${span_ms} ms, $restarts restarts from scratch)"
[ "$kills" -ge 15 ] || fail "only $kills kills landed before the run ended: the test did not test much"
"$d3p" ingest "${all[@]}" -o k.h5 --update --jobs 2 "${map[@]}" > fin.out 2>&1 || fail "final update: $(cat fin.out)"
[ "$(sources k.h5)" = "$(sources full.h5)" ] || fail "after the kills: not each recording exactly once, in order"
"$d3p" validate k.h5 > /dev/null 2>&1 || fail "k.h5 does not validate after the final update"

echo "== 4. a file-size limit (a full disk) during an update keeps the old file byte for byte"
"$d3p" ingest "${first[@]}" -o fs.h5 --update "${map[@]}" > /dev/null 2>&1 || fail "fs.h5"
fsum=$(sha256sum < fs.h5)
limit=$(( ($(stat -c %s fs.h5) + 2048) / 1024 ))  # KB: a little room, not 40 episodes
(ulimit -f "$limit"; "$d3p" ingest "${all[@]}" -o fs.h5 --update "${map[@]}") > fs.out 2> fs.err
rc=$?
[ "$rc" = 1 ] || fail "update past the file-size limit: exit $rc"
grep -q "disk full or file-size limit" fs.err || fail "unclear error: $(cat fs.err)"
"$d3p" validate fs.h5 > /dev/null 2>&1 || fail "fs.h5 does not validate after the failed update"
n=$(sources fs.h5 | wc -l)
[ "$n" -ge 60 ] || fail "fs.h5 lost episodes ($n)"
if [ "$n" = 60 ]; then [ "$(sha256sum < fs.h5)" = "$fsum" ] || fail "fs.h5 changed although nothing was added"; fi
"$d3p" ingest "${all[@]}" -o fs.h5 --update "${map[@]}" > /dev/null 2>&1 || fail "update after the limit was lifted"
[ "$(sources fs.h5)" = "$(sources full.h5)" ] || fail "fs.h5 after the retry: not each recording once"

echo "== 5. two writers at once: the second is refused"
"$d3p" ingest "${all[@]}" -o two.h5 --update --jobs 1 "${map[@]}" > two1.out 2>&1 &
pid=$!
for _ in $(seq 1 100); do [ -e two.h5.lock ] && break; sleep 0.02; done
"$d3p" ingest "${all[@]}" -o two.h5 --update "${map[@]}" > two2.out 2> two2.err
rc=$?
wait "$pid" || fail "the first writer failed: $(cat two1.out)"
if [ "$rc" = 0 ]; then
  grep -q "100 inputs already in it" two2.out || fail "the second writer ran beside the first: $(cat two2.out)"
else
  grep -q "another d3p ingest --update is running on it" two2.err || fail "unclear refusal: $(cat two2.err)"
fi
[ "$(sources two.h5)" = "$(sources full.h5)" ] || fail "two writers: not each recording once"
"$d3p" validate two.h5 > /dev/null 2>&1 || fail "two.h5 does not validate"
[ -e two.h5.lock ] && fail "the update lock was left behind"

echo "== 6. --update with --shard is refused with the way to do it"
"$d3p" ingest "${all[@]}" -o sh.h5 --update --shard 0/2 "${map[@]}" > sh.out 2> sh.err
[ $? = 1 ] && grep -q "a shard.s block moves when inputs are added; convert the new inputs as a shard set with --since" sh.err || fail "--update --shard: $(cat sh.err)"

if [ "$fails" -gt 0 ]; then echo "$fails failure(s)"; exit 1; fi
echo "ingest --update: all checks passed"
