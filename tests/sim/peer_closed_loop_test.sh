#!/usr/bin/env bash
# Issue 30, CI size, on a task nobody here wrote: a tiny D3P policy trained for a few minutes on
# 10 scripted Meta-World button-press-topdown demos (the published protocol's demo count; the
# dataset's own cameras corner2 + gripperPOV) beats both honest floors closed loop on unseen
# scenes: its hand comes nearer the button than the do-nothing (hold) and uniform-random
# controllers' closest approach (half of the better one's), and it succeeds no less often than
# either. Measured (main@ab5aad9, loaded 2-core VM, 12 min wall, 4m52s CPU): policy 0/4, closest
# 6.6 cm; hold 0/3, 49.5 cm; random 0/3, 43.5 cm. 1500 steps reach the button, not yet press it:
# the full-length figure (8000 steps, 40 scenes) is in docs/results.md, "Peer benchmarks".
# Usage: peer_closed_loop_test.sh D3P WORK_DIR
set -euo pipefail
d3p=$1 work=$2
task=metaworld/button-press-topdown
rm -rf "$work" && mkdir -p "$work" && cd "$work"
"$d3p" sim demos --task $task -n 10 --seed 0 -o demos.h5 > /dev/null
"$d3p" train --data demos.h5 --preset tiny_sim --steps ${PEER_STEPS:-1500} --set workers=1 \
  --set threads=1 --out run > train.txt 2>&1 || { cat train.txt; exit 1; }
"$d3p" export run -o bundle > /dev/null
"$d3p" sim eval bundle --task $task -n 4 --seed 1000 --threads 1 --json > policy.json 2> /dev/null
"$d3p" sim eval --baseline hold --task $task -n 3 --seed 1000 --json > hold.json 2> /dev/null
"$d3p" sim eval --baseline random --task $task -n 3 --seed 1000 --json > random.json 2> /dev/null
/usr/bin/python3 - <<'PY'
import json, sys
runs = {k: json.load(open(f"{k}.json")) for k in ("policy", "hold", "random")}
def closest(d): return sum(r["closest_m"] for r in d["runs"]) / len(d["runs"])
for k, d in runs.items():
    print(f"{k:7s} {d['successes']}/{d['episodes']} successes, closest approach {100 * closest(d):.1f} cm")
p = runs["policy"]
floor = min(closest(runs["hold"]), closest(runs["random"]))
ok = True
if not closest(p) < 0.5 * floor:
    print("FAIL: the policy came no nearer the button than half the better floor's distance"); ok = False
for k in ("hold", "random"):
    if p["success_rate"] < runs[k]["success_rate"]:
        print(f"FAIL: a lower success rate than the {k} baseline"); ok = False
sys.exit(0 if ok else 1)
PY
