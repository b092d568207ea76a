#!/usr/bin/env bash
# The PNG plots d3p writes have axis labels, tick values and a legend: a 10-step tiny training
# run (curves.png), its bundle and `d3p infer --plot` (the Fig. 6-style plot); plot_text_find
# looks for each text as the exact pixels of d3p's bitmap font, and for tick values as a row
# (x axis) or a right-aligned column (y axis). Controls that must not be found show the search
# can fail.
# Usage: png_plots_test.sh D3P PLOT_TEXT_FIND WORK
set -euo pipefail
d3p=$1 find=$2 work=$3
cd "$work"
"$d3p" synth -o x.h5 --episodes 3 --image-size 32 --seed 1 >/dev/null
"$d3p" train --preset tiny --data x.h5 --out run --steps 10 --set log_every=2 >/dev/null
"$d3p" export run -o bundle >/dev/null
"$d3p" infer bundle --data x.h5 --episode 0 --plot fig.png --threads 1 >/dev/null
# curves.png: title, both axis labels, x ticks 0..10 (steps), y ticks (log decades), one legend
# entry per logged loss term.
keys=$(head -1 run/log.jsonl | /usr/bin/python3 -c 'import json,sys; r=json.load(sys.stdin); print(" ".join(k for k in ("loss","diffusion","dko_kvp","dko_fea") if k in r))')
"$find" run/curves.png "training curves" step v:loss row:0,1,2,3,4,5,6,7,8,9,10 col:1,0.1 $keys \
  '!row:10,0' '!v:step' '!no such label'
# The infer plot: per joint a panel with the joint's name as title and y label, "frame" below,
# x ticks every 5 frames, the legend; the test-time loss panel with its log ticks.
"$find" fig.png joint1 v:joint1 v:gripper_open frame row:0,10,20,30,40 recorded \
  "executed, visual" "test-time loss per query" v:loss '!v:frame' '!nothing here'
"$find" fig.png col:10,1 >/dev/null || "$find" fig.png col:1,0.1
echo "png plots: passed"
