#!/usr/bin/env bash
# The main job on built-in sample data, end to end:
#   MuJoCo scripted demos -> dataset -> split/info/validate -> train (tiny preset, CPU) ->
#   export -> open-loop replay with a plot -> closed-loop evaluation in the simulator.
# Usage: tools/demo.sh BUILD_DIR [STEPS]   (run by `make demo`; STEPS defaults to 800)
set -euo pipefail
build=${1:-build}
steps=${2:-${DEMO_STEPS:-800}}
d3p="$build/bin/d3p"
out="$build/demo"
rm -rf "$out" && mkdir -p "$out"
step() { echo; echo "== $*"; }

step "d3p sim demos: 24 scripted push_button demos, cameras front + wrist at 64x64"
"$d3p" sim demos --task push_button -n 24 --seed 0 --image-size 64 -o "$out/demos.h5"
step "d3p split / info / validate"
"$d3p" split "$out/demos.h5" --val 0.15 --seed 0
"$d3p" info "$out/demos.h5" | sed -n '1,10p'
"$d3p" validate "$out/demos.h5"
if ! "$d3p" train --help >/dev/null 2>&1; then
  echo "demo: this build has no trainer (D3P_WITH_TORCH=OFF); stopping after the dataset."
  exit 0
fi
step "d3p train: tiny D3P preset, $steps steps on the CPU (lr 1e-3 for a short run)"
"$d3p" train --data "$out/demos.h5" --preset tiny --steps "$steps" --set lr=1e-3 --out "$out/run"
step "d3p export"
"$d3p" export "$out/run" -o "$out/bundle"
step "d3p infer: open-loop replay of validation episode 0"
val=$(/usr/bin/python3 -c "
import json, subprocess, sys
info = json.loads(subprocess.run(['$d3p', 'info', '$out/demos.h5', '--json'], check=True, capture_output=True, text=True).stdout)
print((info['splits'].get('val') or [0])[0])")
"$d3p" infer "$out/bundle" --data "$out/demos.h5" --episode "$val" --plot "$out/infer.png" | tail -n 12
step "d3p sim eval: 4 unseen scenes, closed loop (K = 10 sampling steps)"
"$d3p" sim eval "$out/bundle" --task push_button -n 4 --sampling-steps 10 --video "$out/eval"
echo
echo "demo: done. Dataset $out/demos.h5, run $out/run (curves.png), bundle $out/bundle,"
echo "      replay plot $out/infer.png, evaluation strips in $out/eval/"
