#!/usr/bin/env bash
# `d3p study` with a distilled system (D3P-CM, issue 16): a two-system study whose second
# system distills the first. The student's cell reuses the teacher's run (trained once, in
# the teacher system's own run folder), its config is the teacher's plus tiny_cm, its bundle
# is a 3-step student, and both cells report.
#   study_distill_test.sh D3P WORKDIR
set -uo pipefail
d3p=$1 work=$2
py=/usr/bin/python3
rm -rf "$work" && mkdir -p "$work" && cd "$work" || exit 1
fail() { echo "FAILED: $*"; for f in "$work"/out/cells/*/cell.log; do echo "== $f"; tail -20 "$f"; done; exit 1; }

cat > cm.yaml <<'EOF2'
name: distill
systems:
  - {name: d3p, label: D3P, preset: tiny}
  - {name: d3p_cm, label: "D3P-CM", preset: tiny_cm, distill: d3p,
     set: {steps: 6, batch_size: 4, warmup_steps: 1, log_every: 1, checkpoint_every: 1000}}
tasks: [push_button]
train_seeds: [0]
demos: [3]
image_size: 32
train: {steps: 10, batch_size: 4, log_every: 5, checkpoint_every: 1000, val_every: 1000,
        warmup_steps: 2, lr: 1.0e-3}
eval: {episodes: 1, seed: 1000, init: [fixed]}
EOF2

sed 's/distill: d3p,/distill: nobody,/' cm.yaml > bad.yaml
out=$("$d3p" study run bad.yaml -o bad 2>&1); rc=$?
[[ $rc == 1 && $out == error:*"systems[1].distill: no earlier system named 'nobody'"* ]] ||
  fail "unknown teacher: exit $rc: $out"
sed 's/preset: tiny_cm/preset: tiny/' cm.yaml > bad.yaml
out=$("$d3p" study run bad.yaml -o bad 2>&1); rc=$?
[[ $rc == 1 && $out == *"needs a student preset"* ]] || fail "no student preset: exit $rc: $out"

# The student's cell first: it trains the teacher's run itself, which the teacher's cell reuses.
mkdir -p out && cp cm.yaml out/study.yaml
"$d3p" study cell out --index 1 --threads 1 > cell1.log 2>&1 || fail "student cell: $(tail -5 cell1.log)"
"$d3p" study run cm.yaml -o out --jobs 1 --threads 1 > run.txt 2> run.err || fail "study run: $(cat run.err)"
grep -q "2/2 cells done" run.txt || fail "report: $(cat run.txt)"
$py - <<'EOF2' || fail "cells"
import json, os, yaml
d = json.load(open("out/cells/d3p-push_button-n3-s0/cell.json"))
s = json.load(open("out/cells/d3p_cm-push_button-n3-s0/cell.json"))
assert d["train_dir"] != s["train_dir"], (d["train_dir"], s["train_dir"])
cfg = yaml.safe_load(open(s["train_dir"] + "/run/config.yaml"))
assert cfg["teacher"] == d["train_dir"] + "/run", cfg["teacher"]
assert cfg["student_down_dims"] == [32, 64, 128] and cfg["steps"] == 6, cfg
teacher = yaml.safe_load(open(d["train_dir"] + "/run/config.yaml"))
for k in ("resnet_width", "feature_dim", "down_dims", "image_size", "lr"):
    if k != "lr":
        assert cfg[k] == teacher[k], k
# The teacher trained once: its train.json says so, and its log has each step once.
t = json.load(open(d["train_dir"] + "/train.json"))
assert t["steps"] == 10 and t["steps_this_run"] == 10, t
steps = [json.loads(l)["step"] for l in open(d["train_dir"] + "/run/log.jsonl") if l.strip()]
assert steps == sorted(set(steps)), steps
b = json.load(open(s["train_dir"] + "/bundle/bundle.json"))
assert b["prediction"] == "sample" and b["sampling_steps"] == 3, b
assert s["eval"]["fixed"]["episodes"] == 1
print("distilled study: ok; query ms D3P", round(d["mean_query_ms"], 2), "D3P-CM",
      round(s["mean_query_ms"], 2))
EOF2
echo "study distill: ok"
