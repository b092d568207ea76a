#!/usr/bin/env bash
# Every study shipped in studies/ loads and expands as `study run` would expand it: `d3p study
# plan --json` succeeds and lists systems x tasks x demo counts x training seeds cells, each
# with a run folder and demo file, and no more trainings than cells.
#   study_plan_shipped.sh D3P SOURCE_DIR
set -uo pipefail
d3p=$1 src=$2
py=/usr/bin/python3
n=0
for f in "$src"/studies/*.yaml; do
  out=$("$d3p" study plan "$f" --json) || { echo "FAILED: study plan $f"; exit 1; }
  F="$f" $py -c '
import json, os, sys, yaml
p = json.loads(sys.stdin.read())
s = yaml.safe_load(open(os.environ["F"]))
want = len(s["systems"]) * len(s["tasks"]) * len(s["demos"]) * len(s["train_seeds"])
assert p["cells"] == want == len(p["cell_list"]), (p["cells"], want)
assert 1 <= p["trainings"] <= p["cells"], p["trainings"]
assert all(c["train_dir"].startswith("DIR/runs/") and c["demo_file"].startswith("DIR/demos/")
           for c in p["cell_list"])
print(os.path.basename(os.environ["F"]), p["cells"], "cells,", p["trainings"], "trainings")
' <<< "$out" || { echo "FAILED: plan of $f"; exit 1; }
  n=$((n + 1))
done
[[ $n -ge 4 ]] || { echo "FAILED: only $n studies in $src/studies"; exit 1; }
echo "shipped studies: ok ($n)"
