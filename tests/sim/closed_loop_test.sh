#!/usr/bin/env bash
# Issue 15, CI size: a tiny D3P policy trained for a few minutes on scripted open_drawer demos
# beats the do-nothing controller closed loop on unseen scenes: its tool comes within 15% of the
# hold baseline's distance of the handle (measured: 2.6-2.8 cm against 44.2 cm; an untrained,
# flailing policy comes to 11.8 cm), and it succeeds no less often. Under the success rule before
# issue 30 success alone proved nothing here: the flailing policy knocked the drawer open in 20/20
# scenes (docs/closed_loop.md); the drawer now has to be pulled by its grasped handle (docs/sim.md).
# Usage: closed_loop_test.sh D3P WORK_DIR
set -euo pipefail
d3p=$1 work=$2
rm -rf "$work" && mkdir -p "$work" && cd "$work"
"$d3p" sim demos --task open_drawer -n 20 --seed 0 --image-size 64 -o demos.h5 > /dev/null
"$d3p" split demos.h5 --val 0.1 --seed 0 > /dev/null
"$d3p" train --data demos.h5 --preset tiny_sim --steps 2000 --set workers=1 --set threads=1 \
  --out run > train.txt 2>&1 || { cat train.txt; exit 1; }
"$d3p" export run -o bundle > /dev/null
"$d3p" sim eval bundle --task open_drawer -n 6 --threads 1 --json > policy.json 2> /dev/null
"$d3p" sim eval --baseline hold --task open_drawer -n 6 --json > hold.json 2> /dev/null
/usr/bin/python3 - <<'PY'
import json, sys
p, h = json.load(open("policy.json")), json.load(open("hold.json"))
def mean(d, k): return sum(r[k] for r in d["runs"]) / len(d["runs"])
pc, hc = mean(p, "closest_m"), mean(h, "closest_m")
pp, hp = mean(p, "progress"), mean(h, "progress")
print(f"policy: {p['successes']}/{p['episodes']} successes, closest {100*pc:.1f} cm, opening {100*pp:.1f} cm")
print(f"hold:   {h['successes']}/{h['episodes']} successes, closest {100*hc:.1f} cm, opening {100*hp:.1f} cm")
ok = True
if h["successes"] != 0: print("FAIL: the hold baseline succeeded"); ok = False
if not pc < 0.15 * hc: print("FAIL: the policy came no nearer the handle than 15% of the hold distance"); ok = False
if pp < hp - 0.005: print("FAIL: the policy left the drawer more closed than holding still"); ok = False
if p["successes"] < h["successes"]: print("FAIL: fewer successes than holding still"); ok = False
sys.exit(0 if ok else 1)
PY
