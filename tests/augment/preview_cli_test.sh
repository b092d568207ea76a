#!/usr/bin/env bash
# d3p augment-preview end to end: same seed, same bytes; another seed, other bytes; and the
# original tiles in the PNG (read by OpenCV's Python binding) equal the frames h5py reads from
# the dataset (through the zstd filter plugin). Usage: preview_cli_test.sh D3P BUILD_DIR
set -euo pipefail
d3p=$1
build=$2
tmp=$(mktemp -d "$build/augment-cli-XXXXXX")
trap 'rm -rf "$tmp"' EXIT
"$d3p" synth -o "$tmp/s.h5" --episodes 2 --image-size 32 >/dev/null
"$d3p" augment-preview "$tmp/s.h5" -o "$tmp/a.png" --seed 4 --windows 3 >/dev/null
"$d3p" augment-preview "$tmp/s.h5" -o "$tmp/b.png" --seed 4 --windows 3 >/dev/null
"$d3p" augment-preview "$tmp/s.h5" -o "$tmp/c.png" --seed 5 --windows 3 --json >"$tmp/c.json"
cmp "$tmp/a.png" "$tmp/b.png"
if cmp -s "$tmp/a.png" "$tmp/c.png"; then echo "FAIL: seeds 4 and 5 gave the same PNG"; exit 1; fi
[ ! -e "$tmp/a.png.partial" ]
# Bad input: one line "error: ..." naming the file, status 1, no output file.
if "$d3p" augment-preview "$tmp/missing.h5" -o "$tmp/x.png" 2>"$tmp/err"; then exit 1; fi
grep -q "^error: .*missing.h5" "$tmp/err"
[ ! -e "$tmp/x.png" ]
HDF5_PLUGIN_PATH="$build/hdf5-plugins" /usr/bin/python3 - "$tmp" <<'PY'
import json, sys
import cv2, h5py, numpy as np
tmp = sys.argv[1]
grid = cv2.cvtColor(cv2.imread(tmp + "/a.png", cv2.IMREAD_COLOR), cv2.COLOR_BGR2RGB)
n, gap, views, rows = 32, 2, 2, 3
view_gap = 3 * gap + 2
assert grid.shape == (rows * (n + gap) + gap, views * (4 * n + 3 * gap) + view_gap + 2 * gap, 3), grid.shape
with h5py.File(tmp + "/s.h5", "r") as f:
    starts = f["index/windows"][:]
    h = int(f["index"].attrs["h"])
    cams = [c.decode() if isinstance(c, bytes) else c for c in f["meta/cameras"][()]]
    m = len(starts)
    ids = [r * (m - 1) // (rows - 1) for r in range(rows)]
    for r, wid in enumerate(ids):
        top = gap + r * (n + gap)
        for v, cam in enumerate(cams[:views]):
            left = gap + v * (4 * n + 3 * gap + view_gap)
            imgs = f["frames/images/" + cam]
            now, ahead = imgs[starts[wid]], imgs[starts[wid] + h]
            assert np.array_equal(grid[top:top + n, left:left + n], now), (r, cam)
            left2 = left + n + gap
            assert np.array_equal(grid[top:top + n, left2:left2 + n], ahead), (r, cam)
            aug = grid[top:top + n, left + 2 * (n + gap):left + 2 * (n + gap) + n]
            assert not np.array_equal(aug, now), (r, cam)
c = json.load(open(tmp + "/c.json"))
assert c["seed"] == 5 and len(c["draws"]) == rows * views, c
print("augment-preview: PNG tiles match h5py frames")
PY
echo "augment preview cli: 1 passed"
