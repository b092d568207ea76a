#!/usr/bin/env bash
# Runs the h5py judge with d3p's zstd filter plugin on HDF5_PLUGIN_PATH.
set -euo pipefail
d3p=$1 build=$2
work="$build/test-work/h5py"
rm -rf "$work"
HDF5_PLUGIN_PATH="$build/hdf5-plugins" /usr/bin/python3 "$(dirname "$0")/h5py_test.py" "$d3p" \
  "$build/bin/pattern_writer" "$work"
