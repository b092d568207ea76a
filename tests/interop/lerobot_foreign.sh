#!/usr/bin/env bash
# LeRobot datasets NOT written by d3p (lerobot_fixture.py: parquet by DuckDB, MP4 by PyAV,
# meta by Python), v3.0 and v2.1 layouts, ingested by d3p and compared with what was written.
# Usage: lerobot_foreign.sh D3P BUILD_DIR TEST_SOURCE_DIR NPM_DIR
set -euo pipefail
d3p=$1 build=$2 src=$3 npm=$4
export NODE_PATH=$npm/node_modules HDF5_PLUGIN_PATH=$build/hdf5-plugins
py=/usr/bin/python3
work=$build/interop-lerobot-foreign
rm -rf "$work"
mkdir -p "$work"
for v in v3.0 v2.1; do
  $py "$src/lerobot_fixture.py" make $v "$work/$v" "$work/$v-work" 2>/dev/null
  node "$src/lerobot_duckdb.cjs" write "$work/$v-work/spec.json"
  "$d3p" ingest "$work/$v" -o "$work/$v.h5" --image-size 0 --action command --jobs 2 >/dev/null
  $py "$src/lerobot_fixture.py" check "$work/$v-work" "$work/$v.h5"
done
# mapping flags: a camera picked and renamed by suffix, actions from the next state
"$d3p" ingest "$work/v3.0" -o "$work/mapped.h5" --camera front=wrist --action next --image-size 32 >/dev/null
$py - "$work/mapped.h5" <<'PY'
import sys, h5py, numpy as np
with h5py.File(sys.argv[1], "r") as f:
    cams = [c.decode() if isinstance(c, bytes) else c for c in f["meta/cameras"][:]]
    assert cams == ["front"], cams
    assert f["frames/images/front"].shape[1:] == (32, 32, 3), f["frames/images/front"].shape
    q, a = f["frames/qpos"][:], f["frames/action"][:]
    assert np.array_equal(a[:11], q[1:12]) and np.array_equal(a[11], q[11]), "next-state actions"
PY
echo "lerobot_foreign: ok"
