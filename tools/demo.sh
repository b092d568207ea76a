#!/usr/bin/env bash
# The main job on built-in sample data, end to end:
#   MuJoCo scripted demos -> dataset -> split/info/validate -> train (tiny preset, CPU) ->
#   export -> open-loop replay with a plot -> closed-loop evaluation in the simulator.
# Usage: tools/demo.sh BUILD_DIR [STEPS]   (run by `make demo`; STEPS defaults to 4000)
set -euo pipefail
build=${1:-build}
steps=${2:-${DEMO_STEPS:-4000}}
d3p="$build/bin/d3p"
out="$build/demo"
rm -rf "$out" && mkdir -p "$out"
step() { echo; echo "== $*"; }

step "d3p sim demos: 40 scripted open_drawer demos, cameras front + wrist at 64x64"
"$d3p" sim demos --task open_drawer -n 40 --seed 0 --image-size 64 -o "$out/demos.h5"
step "d3p split / info / validate"
"$d3p" split "$out/demos.h5" --val 0.15 --seed 0
"$d3p" info "$out/demos.h5" | sed -n '1,10p'
"$d3p" validate "$out/demos.h5"
if ! "$d3p" train --help >/dev/null 2>&1; then
  echo "demo: this build has no trainer (D3P_WITH_TORCH=OFF); stopping after the dataset."
  exit 0
fi
step "d3p train: tiny_sim D3P preset (docs/closed_loop.md), $steps steps on the CPU"
"$d3p" train --data "$out/demos.h5" --preset tiny_sim --steps "$steps" --out "$out/run"
step "d3p export"
"$d3p" export "$out/run" -o "$out/bundle"
step "d3p infer: open-loop replay of validation episode 0"
val=$(/usr/bin/python3 -c "
import json, subprocess, sys
info = json.loads(subprocess.run(['$d3p', 'info', '$out/demos.h5', '--json'], check=True, capture_output=True, text=True).stdout)
print((info['splits'].get('val') or [0])[0])")
"$d3p" infer "$out/bundle" --data "$out/demos.h5" --episode "$val" --plot "$out/infer.png" | tail -n 12
step "d3p sim eval: 6 unseen scenes, closed loop, against the do-nothing baseline"
"$d3p" sim eval "$out/bundle" --task open_drawer -n 6 --video "$out/eval"
"$d3p" sim eval --baseline hold --task open_drawer -n 6 | sed 's/^/baseline: /'
echo
echo "demo: read success next to the closest approach. Success counts only a drawer pulled open"
echo "      by its grasped handle (a knocked-open drawer does not count: random actions pass 0/40)."
echo "      An untrained policy stays ~12 cm from the handle; a trained one comes within ~2-3 cm."
echo "      Success grows with training steps: this short demo training may well open none of"
echo "      these 6 scenes. A longer run: 100 demos and the preset's 8000 steps (~27 min on 2 cores)"
echo "      opened the drawer in 38/40 unseen scenes and pressed the button in 40/40 under the"
echo "      old, looser success rules (docs/results.md; not yet re-measured under the new ones):"
echo "      $d3p sim demos --task open_drawer -n 100 --image-size 64 -o d.h5 && $d3p split d.h5 --val 0.1"
echo "      $d3p train --data d.h5 --preset tiny_sim --out run && $d3p export run -o b && $d3p sim eval b -n 40"
echo "demo: done. Dataset $out/demos.h5, run $out/run (curves.png), bundle $out/bundle,"
echo "      replay plot $out/infer.png, evaluation strips in $out/eval/"
