#!/usr/bin/env bash
# `d3p ingest` / `d3p topics` / `d3p merge` / `d3p record` against the hostile invocations of
# issue 21, on recordings this script writes: one `error:` line and exit 1 (or exit 130 with a
# message on SIGINT), nothing lost, nothing left behind, no hang.
# Usage: cli_hardening.sh D3P WRITE_TELEOP WORK_DIR
set -uo pipefail
abs() { (cd "$(dirname "$1")" && echo "$PWD/$(basename "$1")"); }
d3p=$(abs "$1") gen=$(abs "$2") work=$3
rm -rf "$work"; mkdir -p "$work"; cd "$work"
fails=0
fail() { echo "FAIL: $*"; fails=$((fails + 1)); }
map=(--camera front=/cam --joints /joint_states --rate 10 --image-size 8)
# run NAME EXPECTED_RC NEEDLE CMD...: CMD exits EXPECTED_RC within 20 s and its stderr has NEEDLE.
run() {
  local name=$1 want=$2 needle=$3; shift 3
  timeout 20 "$@" > "$name.out" 2> "$name.err"; local rc=$?
  [ "$rc" = 124 ] && { fail "$name: still running after 20 s"; return; }
  [ "$rc" = "$want" ] || fail "$name: exit $rc, expected $want: $(cat "$name.err")"
  grep -qF -- "$needle" "$name.err" || fail "$name: stderr lacks '$needle': $(cat "$name.err")"
}

"$gen" R.mcap 2 || { echo "cannot write the recording"; exit 1; }
sum=$(sha256sum < R.mcap)

echo "== 1. an output that is an input"
run same 1 "error: R.mcap: the output is the input R.mcap" "$d3p" ingest R.mcap -o R.mcap "${map[@]}"
run same_dot 1 "the output is the input" "$d3p" ingest R.mcap -o ./R.mcap "${map[@]}"
run same_up 1 "the output is the input" "$d3p" ingest R.mcap -o "../$(basename "$PWD")/R.mcap" "${map[@]}"
[ "$(sha256sum < R.mcap)" = "$sum" ] || fail "R.mcap was changed"
"$d3p" ingest R.mcap -o a.h5 "${map[@]}" > /dev/null 2>&1 || fail "ingest R.mcap -o a.h5"
cp a.h5 a_copy.h5
run merge_same 1 "output is also an input" "$d3p" merge a.h5 a_copy.h5 -o ./a.h5
cmp -s a.h5 a_copy.h5 || fail "merge replaced its input"

echo "== 2. a FIFO as input"
mkfifo pipe.mcap
run fifo_ingest 1 "not a regular file (a FIFO)" "$d3p" ingest pipe.mcap -o f.h5 "${map[@]}"
run fifo_topics 1 "not a regular file (a FIFO)" "$d3p" topics pipe.mcap
[ -e f.h5 ] && fail "f.h5 written from a FIFO"

echo "== 4. --rate"
run rate 1 "--rate 1e+07 is out of range" "$d3p" ingest R.mcap -o r.h5 --camera front=/cam --joints /joint_states --rate 1e7

echo "== 7. a map file with a key twice"
printf 'cameras:\n  front: /cam\njoints: /joint_states\njoints: /other\n' > dup.yaml
run map_dup 1 "dup.yaml: key 'joints' is given twice" "$d3p" ingest R.mcap -o m.h5 --map dup.yaml
printf 'cameras:\n  front: /cam\n  front: /cam2\njoints: /joint_states\n' > dup2.yaml
run map_dup_nested 1 "key 'cameras.front' is given twice" "$d3p" ingest R.mcap -o m.h5 --map dup2.yaml
[ -e m.h5 ] && fail "m.h5 written from a bad map"

echo "== 6. d3p record appending with other settings (refused before DDS starts)"
run rec_horizon 1 "--horizon 8 differs from a.h5's 4" "$d3p" record -o a.h5 "${map[@]}" --horizon 8 --no-keys --duration 1 --domain 176
run rec_zstd 1 "--zstd-level 9 differs from a.h5's 3" "$d3p" record -o a.h5 "${map[@]}" --zstd-level 9 --no-keys --duration 1 --domain 176
run rec_raw 1 "is the output" "$d3p" record -o a.h5 "${map[@]}" --raw ./a.h5 --no-keys --duration 1 --domain 176
cmp -s a.h5 a_copy.h5 || fail "record changed a.h5 while refusing"

echo "== 8. SIGINT during ingest"
inputs=()
# 60 hard links of a 600 s recording: ~5 s of work after the binary's start (LibTorch and
# FFmpeg load). The signal comes once s.h5.partial exists (the handler is installed before any
# work; on a loaded machine the start alone can take seconds, so a fixed delay could signal a
# process that has not installed it yet), while ingest converts: it must stop at the next
# message, say so, remove the partial and keep the previous output. (A background job starts
# with SIGINT ignored; d3p installs its handler at start, which is what is tested.)
"$gen" big.mcap 600 || fail "cannot write big.mcap"
for i in $(seq 0 59); do ln big.mcap "in$i.mcap"; inputs+=("in$i.mcap"); done
echo old > s.h5
"$d3p" ingest "${inputs[@]}" -o s.h5 "${map[@]}" > sig.out 2> sig.err &
pid=$!
for _ in $(seq 600); do [ -e s.h5.partial ] && break; kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
sleep 0.5
kill -0 "$pid" 2>/dev/null || fail "ingest finished before the signal: the SIGINT test needs more input"
kill -INT "$pid"
wait "$pid"; rc=$?
[ "$rc" = 130 ] || fail "SIGINT: exit $rc, expected 130: $(cat sig.err)"
grep -q "d3p ingest: interrupted: s.h5 was not written" sig.err || fail "SIGINT: no message: $(cat sig.err)"
[ -e s.h5.partial ] && fail "SIGINT left s.h5.partial"
[ "$(cat s.h5)" = old ] || fail "SIGINT changed the previous s.h5"
rm -f big.mcap in*.mcap

if [ "$fails" -gt 0 ]; then echo "$fails failures"; exit 1; fi
echo "all passed"
