#!/usr/bin/env bash
# `d3p study run --slurm` through the real local Slurm (slurm/local.sh, started by the ctest
# fixture of tests/cluster): a two-cell study becomes one array job (a task per cell) and a
# report job with afterany; both cells write cell.json, the report job writes report.json
# and report.md; a second --slurm submission of the finished study submits the report alone;
# a cell task requeued mid-training (`scontrol requeue`) saves on SIGTERM and its next run
# resumes from that checkpoint (every log row once); the report job waits for it.
#   study_slurm_test.sh D3P SOURCE_DIR WORKDIR
set -uo pipefail
d3p=$1 src=$2 work=$3
eval "$("$src/slurm/local.sh" env)"
rm -rf "$work" && mkdir -p "$work" && cd "$work" || exit 1
fail() { echo "FAILED: $*"; for f in "$work"/out/slurm/*.log; do echo "== $f"; tail -20 "$f"; done; exit 1; }
source "$src/tests/cluster/slurm_lib.sh"  # queued, wait_gone
cat > s.yaml <<'EOF2'
name: slurm_two
systems:
  - {name: d3p, preset: tiny}
  - {name: dp_star, preset: tiny_dp_star}
tasks: [push_button]
train_seeds: [0]
demos: [2]
image_size: 32
train: {steps: 4, batch_size: 2, val_every: 1000, warmup_steps: 1}
eval: {episodes: 1, init: [fixed], sampling_steps: 2}
EOF2
"$d3p" study run s.yaml -o out --slurm > ids.txt 2> submit.err || fail "submit: $(cat submit.err)"
[[ $(wc -l < ids.txt) == 2 ]] || fail "expected an array id and a report id: $(cat ids.txt)"
array=$(sed -n 1p ids.txt) report=$(sed -n 2p ids.txt)
grep -q "afterany:$array" <(scontrol show job "$report" 2>/dev/null) ||
  echo "note: report job $report already left the queue"
wait_gone "$report" 400
[[ $(ls out/cells/*/cell.json 2>/dev/null | wc -l) == 2 ]] || fail "cells without cell.json"
[[ -f out/report.json && -f out/report.md ]] || fail "no report from the report job"
/usr/bin/python3 -c "
import json, sys
r = json.load(open('out/report.json'))
assert r['progress']['done'] == 2, r['progress']
" || fail "report.json"
ls out/slurm/cell-"$array"_0.log out/slurm/cell-"$array"_1.log >/dev/null || fail "array task logs"
"$d3p" study run s.yaml -o out --slurm > ids2.txt 2> submit2.err || fail "resubmit"
[[ $(wc -l < ids2.txt) == 1 ]] || fail "a finished study submitted cells: $(cat ids2.txt)"
wait_gone "$(cat ids2.txt)" 120
echo "slurm study: array $array (2 cells) + report $report: ok"

cat > rq.yaml <<'EOF2'
name: slurm_requeue
systems:
  - {name: d3p, preset: tiny}
tasks: [push_button]
train_seeds: [0]
demos: [2]
image_size: 32
train: {steps: 60, batch_size: 2, val_every: 1000, warmup_steps: 1, checkpoint_every: 5,
        log_every: 1}
eval: {episodes: 1, init: [fixed], sampling_steps: 2}
EOF2
"$d3p" study run rq.yaml -o rq --slurm > rq_ids.txt 2> rq.err || fail "submit rq: $(cat rq.err)"
rq_array=$(sed -n 1p rq_ids.txt) rq_report=$(sed -n 2p rq_ids.txt)
for _ in $(seq 1500); do
  compgen -G "rq/runs/*/run/checkpoint.pt" > /dev/null && break
  queued "$rq_array" || fail "array $rq_array ended before a checkpoint"
  sleep 0.2
done
scontrol requeue "${rq_array}_0" || fail "scontrol requeue"
# Slurm holds a requeued job about 2 minutes (Reason=BeginTime); release it in 2 s. Not
# at once: a launch within the second of the requeue is refused ("Job credential
# revoked") and the task ends for good, exit 1.
for _ in $(seq 100); do
  squeue -h -j "${rq_array}_0" -o %T 2>/dev/null | grep -q PENDING && break
  sleep 0.2
done
scontrol update jobid="${rq_array}_0" starttime=now+2 || fail "scontrol update starttime"
wait_gone "$rq_report" 400
/usr/bin/python3 -c "
import json
r = json.load(open('rq/report.json'))
assert r['progress']['done'] == 1, r['progress']
" || fail "the report job did not wait for the requeued cell: $(cat rq/slurm/report-*.log)"
log=$(ls rq/slurm/cell-"$rq_array"_0.log)
grep -q "restart 1" "$log" || fail "the requeued task did not run again: $(tail -5 "$log")"
grep -q "resuming" "$log" || fail "the requeued cell did not resume: $(tail -5 "$log")"
[[ -f rq/cells/d3p-push_button-n2-s0/cell.json ]] || fail "requeued cell without cell.json"
/usr/bin/python3 -c "
import json, glob
(run,) = glob.glob('rq/runs/*/run/log.jsonl')
steps = [json.loads(l)['step'] for l in open(run) if l.strip()]
assert steps == list(range(1, 61)), steps
" || fail "log rows after the requeue"
echo "slurm study requeue: $(grep -o 'checkpoint.pt at step [0-9]*' "$log" | head -2 | tail -1), resumed: ok"
