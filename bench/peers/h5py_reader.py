"""The plain h5py window reader that d3p's loader is compared with (bench/loader.sh).

Reads the same windows as `d3p bench loader --ids-out IDS` drew: for each, both frames
(t, t+h) of every camera, q_t, and the two action chunks with zero padding + mask, the way a
straightforward Python Dataset.__getitem__ would. Prints JSON with windows_per_s.
Usage: HDF5_PLUGIN_PATH=build/hdf5-plugins python3 h5py_reader.py FILE IDS [REPEATS]
"""
import json
import sys
import time

import h5py
import numpy as np

path, ids_path = sys.argv[1], sys.argv[2]
repeats = int(sys.argv[3]) if len(sys.argv) > 3 else 3
ids = [int(x) for x in open(ids_path)]

with h5py.File(path, "r") as f:
    cams = [c.decode() if isinstance(c, bytes) else c for c in f["meta/cameras"][:]]
    images = [f["frames/images/" + c] for c in cams]
    qpos = f["frames/qpos"]
    action = f["frames/action"]
    windows = f["index/windows"][:]
    starts = f["episodes/start"][:]
    lengths = f["episodes/length"][:]
    h = int(f["index"].attrs["h"])
    l = int(f["index"].attrs["l"])
    ends = starts + lengths

    def sample(frame, end):
        imgs = [ds[frame] for ds in images]
        q = qpos[frame]
        n = min(l, end - frame)
        chunk = np.zeros((l, action.shape[1]), np.float32)
        chunk[:n] = action[frame:frame + n]
        pad = np.arange(l) >= n
        return imgs, q, chunk, pad

    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for i in ids:
            w = int(windows[i])
            e = int(np.searchsorted(starts, w, side="right") - 1)
            sample(w, ends[e])
            sample(w + h, ends[e])
        times.append(time.perf_counter() - t0)
    t = sorted(times)[len(times) // 2]
    print(json.dumps({"reader": "h5py", "windows": len(ids), "repeats": repeats,
                      "windows_per_s": len(ids) / t}))
