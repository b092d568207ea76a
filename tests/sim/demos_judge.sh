#!/usr/bin/env bash
# Runs the Python judge of `d3p sim demos` with d3p's zstd filter plugin on HDF5_PLUGIN_PATH.
set -euo pipefail
d3p=$1 build=$2
work="$build/test-work/sim-demos"
rm -rf "$work"
mkdir -p "$work"
HDF5_PLUGIN_PATH="$build/hdf5-plugins" /usr/bin/python3 "$(dirname "$0")/demos_judge.py" "$d3p" "$work"
