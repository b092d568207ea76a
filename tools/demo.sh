#!/usr/bin/env bash
# The main job on built-in sample data: synthetic episodes -> dataset -> info -> validate.
# Usage: tools/demo.sh BUILD_DIR   (run by `make demo`)
set -euo pipefail
build=${1:-build}
d3p="$build/bin/d3p"
out="$build/demo"
mkdir -p "$out"
echo "== d3p synth: 8 synthetic episodes, cameras front + wrist, 8-d joints"
"$d3p" synth -o "$out/demo.h5" --episodes 8 --image-size 96 --seed 1
echo "== d3p split"
"$d3p" split "$out/demo.h5" --val 0.25 --seed 1
echo "== d3p info"
"$d3p" info "$out/demo.h5"
echo "== d3p validate"
"$d3p" validate "$out/demo.h5"
echo "== d3p bench loader (1 thread)"
"$d3p" bench loader "$out/demo.h5" --threads 1 --windows 1000
echo "demo: done; the dataset is $out/demo.h5"
