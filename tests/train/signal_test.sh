#!/usr/bin/env bash
# `d3p train` under SIGTERM (a Slurm preemption) and SIGINT (Ctrl-C): the step in flight ends,
# a checkpoint is written, the exit status is 130, and --resume continues from that step.
# The library installs no handler (TrainCallbacks::stop); the CLI's flag is what is tested here.
set -uo pipefail
d3p=$(realpath "$1")
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cd "$work" || exit 1
fail=0
check() { if "${@:2}"; then echo "ok   $1"; else echo "FAIL $1"; fail=1; fi; }
"$d3p" synth -o data.h5 --episodes 2 --min-frames 20 --max-frames 24 --image-size 32 --seed 3 >/dev/null
for sig in TERM INT; do
  out=run_$sig
  "$d3p" train --data data.h5 --preset tiny --steps 100000 --set log_every=1 \
    --set val_split=none --out "$out" >"$out.txt" 2>&1 &
  pid=$!
  for _ in $(seq 1 600); do  # up to 60 s for the first logged step
    [ -s "$out/log.jsonl" ] && break
    sleep 0.1
  done
  if [ ! -s "$out/log.jsonl" ]; then
    echo "FAIL SIG$sig: no step logged in 60 s"; cat "$out.txt"; kill -9 $pid; exit 1
  fi
  kill -s "$sig" $pid
  wait $pid
  rc=$?
  check "SIG$sig: exit status 130 (got $rc)" test $rc -eq 130
  check "SIG$sig: checkpoint written" test -s "$out/checkpoint.pt"
  check "SIG$sig: says how to continue" grep -q -- "--resume" "$out.txt"
  last=$(tail -n 1 "$out/log.jsonl" | python3 -c "import json,sys; print(json.loads(sys.stdin.read())['step'])")
  more=$((last + 2))
  "$d3p" train --data data.h5 --preset tiny --steps $more --set log_every=1 --set val_split=none \
    --out "$out" --resume --json >"$out.resume.json" 2>/dev/null
  check "SIG$sig: resume continues (rc $?)" test -s "$out.resume.json"
  check "SIG$sig: resume trains the rest" python3 -c "
import json, sys
r = json.load(open('$out.resume.json'))
assert not r['interrupted'], r
assert r['steps_done'] >= 2, r
"
done
if [ $fail -eq 0 ]; then echo "train signals: passed"; fi
exit $fail
