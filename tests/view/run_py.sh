#!/usr/bin/env bash
# Runs one Python view test with Debian's python3 in a fresh BUILD/test-work/view/NAME folder
# (screenshots stay there), h5py decoding d3p's zstd chunks through the build's filter plugin.
# Usage: run_py.sh NAME_test.py D3P BUILD
set -euo pipefail
script=$1 d3p=$2 build=$3
work="$build/test-work/view/$(basename "$script" .py)"
rm -rf "$work" && mkdir -p "$work"
export HDF5_PLUGIN_PATH="$build/hdf5-plugins"
cd "$(dirname "$0")"
exec /usr/bin/python3 "$script" "$d3p" "$work"
