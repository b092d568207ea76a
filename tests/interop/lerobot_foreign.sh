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
# Issue 33 items 15 and 16: the defaults (no --action, --image-size 128) keep the recorded
# `action` feature and the 64 px cameras, and say so (d3p info, the note on stderr); an explicit
# --action observed gives a_t = q_t and says the recorded actions were not used; an explicit
# --image-size 128 upscales, with a warning.
fail() { echo "FAIL lerobot_foreign: $*"; exit 1; }
"$d3p" ingest "$work/v3.0" -o "$work/default.h5" >/dev/null 2>"$work/default.err"
$py "$src/lerobot_fixture.py" check "$work/v3.0-work" "$work/default.h5"
grep -q "^note: .*top 64x64, wrist 64x80 kept at their source size" "$work/default.err" \
  || fail "no note about the kept size: $(cat "$work/default.err")"
"$d3p" info "$work/default.h5" | grep -q "^  action .*(lerobot:action; the source's recorded actions, the default" \
  || fail "d3p info: $("$d3p" info "$work/default.h5" | grep '^  action')"
"$d3p" ingest "$work/v3.0" -o "$work/observed.h5" --action observed >/dev/null 2>&1
"$d3p" info "$work/observed.h5" | grep -q "^  action .*a_t = q_t (--action observed); the source's recorded actions (lerobot:action) were not used" \
  || fail "d3p info: $("$d3p" info "$work/observed.h5" | grep '^  action')"
"$d3p" ingest "$work/v3.0" -o "$work/up.h5" --image-size 128 >/dev/null 2>"$work/up.err"
grep -q "^warning: .*upscaled from 64x64 to 128x128" "$work/up.err" || fail "no upscale warning: $(cat "$work/up.err")"
$py - "$work/observed.h5" "$work/up.h5" "$work/v3.0-work/expected.npz" <<'PY'
import sys, h5py, numpy as np
x = np.load(sys.argv[3])
with h5py.File(sys.argv[1], "r") as f:
    q, a = f["frames/qpos"][:], f["frames/action"][:]
    assert np.array_equal(a, q), "--action observed: a_t = q_t"
    assert not np.array_equal(a, x["action"]), "observed rows are not the recorded actions"
with h5py.File(sys.argv[2], "r") as f:
    assert f["frames/images/top"].shape[1:] == (128, 128, 3), f["frames/images/top"].shape
    assert np.array_equal(f["frames/action"][:].view(np.uint32), x["action"].view(np.uint32))
PY
echo "lerobot_foreign: ok"
