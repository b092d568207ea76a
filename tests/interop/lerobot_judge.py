"""Judges of the LeRobot interop, run under /usr/bin/python3 (Debian's h5py, numpy, PyAV).

  lerobot_judge.py roundtrip A.h5 B.h5 MIN_PSNR
      B (A -> d3p convert -> d3p ingest) keeps A's qpos / action bit-exact, the episode
      boundaries and fps, and every camera frame within the codec's loss: PSNR >= MIN_PSNR over
      each camera, and each decoded frame closest to its own source frame among its neighbours.
  lerobot_judge.py judge A.h5 DIR DUCK.json CODEC
      DIR (written by d3p convert from A) judged without d3p: DuckDB's reading of every parquet
      (DUCK.json) equals A read with h5py; meta/info.json and meta/stats.json agree with the data
      and numpy; PyAV decodes every MP4 with one frame per episode frame, pts = index / fps, and
      the episode table's from/to timestamps in step with the frames.
"""
import json
import os
import sys
from fractions import Fraction

import av
import h5py
import numpy as np


def load_d3p(path):
    with h5py.File(path, "r") as f:
        cams = [c.decode() if isinstance(c, bytes) else c for c in f["meta/cameras"][:]]
        return {
            "fps": float(f.attrs["fps"]),
            "start": f["episodes/start"][:],
            "length": f["episodes/length"][:],
            "success": f["episodes/success"][:],
            "source": [s.decode() if isinstance(s, bytes) else s for s in f["episodes/source"][:]],
            "qpos": f["frames/qpos"][:],
            "action": f["frames/action"][:],
            "ts": f["frames/timestamp_ns"][:],
            "cams": cams,
            "images": {c: f["frames/images/" + c][:] for c in cams},
        }


def psnr(mse):
    return 99.0 if mse == 0 else 10 * np.log10(255.0 ** 2 / mse)


def check_images(orig, dec, min_psnr, what):
    """orig, dec: [N, H, W, 3] uint8 of one camera, frames in the same order."""
    assert orig.shape == dec.shape, (what, orig.shape, dec.shape)
    o = orig.astype(np.float64)
    d = dec.astype(np.float64)
    mse = ((o - d) ** 2).mean(axis=(1, 2, 3))
    total = psnr(mse.mean())
    assert total >= min_psnr, "%s: PSNR %.2f dB < %.1f" % (what, total, min_psnr)
    n = len(o)
    # every frame at its own index: the sequence shifted by one or two frames matches worse ...
    for k in (1, 2):
        late = ((d[k:] - o[:-k]) ** 2).mean()   # decoded t against source t - k
        early = ((d[:-k] - o[k:]) ** 2).mean()  # decoded t against source t + k
        assert late > mse[k:].mean() and early > mse[:-k].mean(), (
            "%s: frames shifted by %d match better (%.2f, %.2f)" % (what, k, late, early))
    # ... and each decoded frame is closer to its own source frame than to any neighbour that
    # differs from it by more than twice the coding error
    for t in range(n):
        for j in (t - 2, t - 1, t + 1, t + 2):
            if 0 <= j < n and ((o[j] - o[t]) ** 2).mean() > 2 * mse[t]:
                other = ((o[j] - d[t]) ** 2).mean()
                assert mse[t] < other, "%s: decoded frame %d is closer to source frame %d (%.2f < %.2f)" % (
                    what, t, j, other, mse[t])
    return total


def roundtrip(a_path, b_path, min_psnr):
    a, b = load_d3p(a_path), load_d3p(b_path)
    assert a["fps"] == b["fps"], (a["fps"], b["fps"])
    assert np.array_equal(a["start"], b["start"]) and np.array_equal(a["length"], b["length"]), (
        a["length"], b["length"])
    assert a["qpos"].dtype == b["qpos"].dtype == np.float32
    assert np.array_equal(a["qpos"].view(np.uint32), b["qpos"].view(np.uint32)), "qpos not bit-exact"
    assert np.array_equal(a["action"].view(np.uint32), b["action"].view(np.uint32)), "action not bit-exact"
    assert a["cams"] == b["cams"], (a["cams"], b["cams"])
    if np.all(a["success"] >= 0):  # next.success written and read back
        assert np.array_equal(a["success"], b["success"]), (a["success"], b["success"])
    # timestamps: frame_index / fps in ns, exactly (float32 seconds snapped to the fps grid)
    for s, n in zip(b["start"], b["length"]):
        want = np.round(np.arange(n) * 1e9 / b["fps"]).astype(np.int64)
        assert np.array_equal(b["ts"][s:s + n], want), b["ts"][s:s + n][:4]
    out = {}
    for c in a["cams"]:
        out[c] = check_images(a["images"][c], b["images"][c], min_psnr, c)
    for src in b["source"]:
        assert "#episode_" in src and "[task: " in src, src
    print("roundtrip: %d episodes, %d frames bit-exact, PSNR %s" % (
        len(a["length"]), len(a["qpos"]), ", ".join("%s %.1f dB" % kv for kv in out.items())))


def close(got, want, what, rtol=1e-6, atol=1e-7):
    got = np.asarray(got, dtype=np.float64)
    want = np.asarray(want, dtype=np.float64)
    assert got.shape == want.shape, (what, got.shape, want.shape)
    assert np.allclose(got, want, rtol=rtol, atol=atol), (what, got, want)


def judge(a_path, root, duck_path, codec):
    a = load_d3p(a_path)
    duck = json.load(open(duck_path))
    info = json.load(open(os.path.join(root, "meta/info.json")))
    stats = json.load(open(os.path.join(root, "meta/stats.json")))
    E, N, fps = len(a["length"]), len(a["qpos"]), a["fps"]
    keys = ["observation.images." + c for c in a["cams"]]
    # info.json
    assert info["codebase_version"] == "v3.0"
    assert info["fps"] == fps and info["total_episodes"] == E and info["total_frames"] == N
    assert info["total_tasks"] == 1
    assert info["chunks_size"] == 1000
    assert info["data_path"] == "data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet"
    assert info["video_path"] == "videos/{video_key}/chunk-{chunk_index:03d}/file-{file_index:03d}.mp4"
    assert info["splits"] == {"train": "0:%d" % E}
    feats = info["features"]
    assert feats["observation.state"]["dtype"] == "float32"
    assert feats["observation.state"]["shape"] == [a["qpos"].shape[1]]
    assert feats["action"]["shape"] == [a["action"].shape[1]]
    for c, k in zip(a["cams"], keys):
        h, w = a["images"][c].shape[1:3]
        f = feats[k]
        assert f["dtype"] == "video" and f["shape"] == [h, w, 3], f
        assert f["names"] == ["height", "width", "channels"]
        vi = f["info"]
        assert vi["video.codec"] == codec and vi["video.pix_fmt"] == "yuv420p", vi
        assert vi["video.fps"] == fps and vi["video.height"] == h and vi["video.width"] == w
    for k in ("timestamp", "frame_index", "episode_index", "index", "task_index"):
        assert k in feats, k
    # data files, as DuckDB reads them, in file order
    data_files = sorted(p for p in duck if p.startswith("data/"))
    assert data_files, list(duck)
    cols = {}
    for p in data_files:
        for k, v in duck[p]["columns"].items():
            cols.setdefault(k, []).extend(v)
    for p in data_files:
        assert set(duck[p]["columns"]) >= {"timestamp", "frame_index", "episode_index", "index",
                                           "task_index", "observation.state", "action"}, p
    state = np.array(cols["observation.state"], dtype=np.float64)
    action = np.array(cols["action"], dtype=np.float64)
    assert np.array_equal(state.astype(np.float32), a["qpos"]) and np.array_equal(state, a["qpos"].astype(np.float64))
    assert np.array_equal(action, a["action"].astype(np.float64))
    assert cols["index"] == list(range(N))
    ep = np.array(cols["episode_index"])
    fi = np.array(cols["frame_index"])
    for e in range(E):
        s, n = a["start"][e], a["length"][e]
        assert np.all(ep[s:s + n] == e) and np.array_equal(fi[s:s + n], np.arange(n))
    ts = np.array(cols["timestamp"], dtype=np.float64)
    assert np.array_equal(ts, (fi / fps).astype(np.float32).astype(np.float64)), "timestamp != frame_index / fps"
    assert set(cols["task_index"]) == {0}
    # tasks
    tasks = duck["meta/tasks.parquet"]["columns"]
    assert tasks["task_index"] == [0] and len(tasks["task"]) == 1, tasks
    # the episode table
    eps = duck["meta/episodes/chunk-000/file-000.parquet"]["columns"]
    assert eps["episode_index"] == list(range(E))
    assert eps["length"] == [int(x) for x in a["length"]]
    assert eps["dataset_from_index"] == [int(x) for x in a["start"]]
    assert eps["dataset_to_index"] == [int(s + n) for s, n in zip(a["start"], a["length"])]
    assert all(t == tasks["task"] for t in eps["tasks"]), eps["tasks"]
    for e in range(E):  # each episode's rows are in the data file it names
        p = "data/chunk-%03d/file-%03d.parquet" % (eps["data/chunk_index"][e], eps["data/file_index"][e])
        assert e in duck[p]["columns"]["episode_index"], (e, p)
    for name, x in (("observation.state", a["qpos"]), ("action", a["action"])):
        for e in range(E):
            s, n = a["start"][e], a["length"][e]
            close(eps["stats/%s/mean" % name][e], x[s:s + n].astype(np.float64).mean(axis=0), name)
            close(eps["stats/%s/max" % name][e], x[s:s + n].max(axis=0), name)
    # the videos: PyAV
    video_files = 0
    for c, k in zip(a["cams"], keys):
        by_file = {}
        for e in range(E):
            f = (eps["videos/%s/chunk_index" % k][e], eps["videos/%s/file_index" % k][e])
            by_file.setdefault(f, []).append(e)
        for (chunk, fidx), members in sorted(by_file.items()):
            path = os.path.join(root, "videos", k, "chunk-%03d" % chunk, "file-%03d.mp4" % fidx)
            with av.open(path) as box:
                st = box.streams.video[0]
                assert st.codec_context.name in ({"av1": ("libdav1d", "av1", "libaom-av1"), "h264": ("h264",),
                                                  "hevc": ("hevc",)}[codec]), st.codec_context.name
                assert st.codec_context.pix_fmt == "yuv420p", st.codec_context.pix_fmt
                pts = [fr.pts * st.time_base for fr in box.decode(st)]
            want = sum(int(a["length"][e]) for e in members)
            assert len(pts) == want, (path, len(pts), want)
            assert pts == [Fraction(i) / Fraction(fps).limit_denominator(1000) for i in range(want)], path
            before = 0
            for e in members:  # consecutive, from/to in step with the frames
                n = int(a["length"][e])
                close(eps["videos/%s/from_timestamp" % k][e], before / fps, "from", atol=1e-9)
                close(eps["videos/%s/to_timestamp" % k][e], (before + n) / fps, "to", atol=1e-9)
                before += n
            video_files += 1
    # stats.json against numpy
    for name, x in (("observation.state", a["qpos"]), ("action", a["action"])):
        s = stats[name]
        x64 = x.astype(np.float64)
        close(s["min"], x.min(axis=0), name + " min")
        close(s["max"], x.max(axis=0), name + " max")
        close(s["mean"], x64.mean(axis=0), name + " mean")
        close(s["std"], x64.std(axis=0), name + " std")
        assert s["count"] == [N], s["count"]
        for q, key in ((0.01, "q01"), (0.10, "q10"), (0.50, "q50"), (0.90, "q90"), (0.99, "q99")):
            close(s[key], np.quantile(x64, q, axis=0), name + " " + key)
    S = min(100, N)
    idx = sorted({k * (N - 1) // (S - 1) for k in range(S)}) if S > 1 else [0]
    for c, k in zip(a["cams"], keys):
        px = a["images"][c][idx].reshape(-1, 3).astype(np.float64) / 255.0
        s = stats[k]
        assert np.asarray(s["mean"]).shape == (3, 1, 1), np.asarray(s["mean"]).shape
        close(np.asarray(s["mean"]).ravel(), px.mean(axis=0), k + " mean")
        close(np.asarray(s["std"]).ravel(), px.std(axis=0), k + " std")
        close(np.asarray(s["min"]).ravel(), px.min(axis=0), k + " min")
        close(np.asarray(s["max"]).ravel(), px.max(axis=0), k + " max")
        for q, key in ((0.01, "q01"), (0.10, "q10"), (0.50, "q50"), (0.90, "q90"), (0.99, "q99")):
            close(np.asarray(s[key]).ravel(), np.quantile(px, q, axis=0), k + " " + key)
        assert s["count"] == [len(idx)], s["count"]
    print("judge: %s: %d data files, %d videos, %d episodes, %d frames agree with DuckDB, PyAV, numpy" % (
        root, len(data_files), video_files, E, N))


if __name__ == "__main__":
    mode = sys.argv[1]
    if mode == "roundtrip":
        roundtrip(sys.argv[2], sys.argv[3], float(sys.argv[4]))
    elif mode == "judge":
        judge(sys.argv[2], sys.argv[3], sys.argv[4], sys.argv[5])
    else:
        sys.exit("usage: lerobot_judge.py roundtrip|judge ...")
