#!/usr/bin/env bash
# Loader benchmark: d3p's window reader at 1 and 2 threads vs the bare read+decompress bound
# (same run, inside `d3p bench loader`) vs a plain h5py reader of the same windows.
# Usage: bench/loader.sh [BUILD_DIR] [EPISODES]      (writes BUILD_DIR/bench/)
set -euo pipefail
build=${1:-build}
episodes=${2:-40}
d3p="$build/bin/d3p"
out="$build/bench"
mkdir -p "$out"
data="$out/loader_128.h5"
[ -f "$data" ] || "$d3p" synth -o "$data" --episodes "$episodes" --min-frames 90 --max-frames 110 \
  --image-size 128 --seed 7 >/dev/null
"$d3p" info "$data" | sed -n '1,4p;9p'
one=$("$d3p" bench loader "$data" --threads 1 --windows 3000 --repeats 5 --json --ids-out "$out/ids.txt")
two=$("$d3p" bench loader "$data" --threads 2 --windows 3000 --repeats 5 --json)
peer=$(HDF5_PLUGIN_PATH="$build/hdf5-plugins" /usr/bin/python3 "$(dirname "$0")/peers/h5py_reader.py" \
  "$data" "$out/ids.txt" 5)
/usr/bin/python3 - "$one" "$two" "$peer" <<'PY'
import json, sys
one, two, peer = (json.loads(a) for a in sys.argv[1:4])
print("windows/s (median of 5):")
print("  d3p, 1 thread      %8.0f   (bound %8.0f, ratio %.2f)" % (one["windows_per_s"], one["bound_windows_per_s"], one["ratio_to_bound"]))
print("  d3p, 2 threads     %8.0f   (bound %8.0f, ratio %.2f)" % (two["windows_per_s"], two["bound_windows_per_s"], two["ratio_to_bound"]))
print("  h5py, 1 thread     %8.0f" % peer["windows_per_s"])
print("  d3p 1 thread / h5py      %.1fx" % (one["windows_per_s"] / peer["windows_per_s"]))
print("  d3p 2 threads / 1 thread %.2fx" % (two["windows_per_s"] / one["windows_per_s"]))
PY
