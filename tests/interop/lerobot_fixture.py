"""LeRobot datasets NOT written by d3p: parquet by DuckDB (lerobot_duckdb.cjs write), MP4 by
PyAV as LeRobot encodes (libsvtav1 / libx264, yuv420p, g=2, crf=30), meta by Python's json.
Run under /usr/bin/python3.

  lerobot_fixture.py make VERSION DIR WORK
      VERSION v3.0: 3 episodes (12, 17, 9 frames) in two data files and two episode-table files;
      camera top (AV1 64x64) all in one MP4, camera wrist (H.264 80x64) rolled over after
      episode 0 (so its from_timestamp differs from top's); next.success; splits train/val.
      VERSION v2.1: the same episodes, one parquet and one MP4 per camera per episode,
      meta/episodes.jsonl, tasks.jsonl, state names as {"motors": [...]}.
      Writes WORK/spec.json (the tables for DuckDB) and WORK/expected.npz.
  lerobot_fixture.py check WORK OUT.h5
      `d3p ingest DIR -o OUT.h5 --image-size 0 --action command` kept qpos and action
      bit-exact, the episode lengths, fps, success, tasks, splits and state names, and every
      camera frame (PSNR >= 30 dB, each at its own index).
"""
import json
import os
import sys

import av
import h5py
import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from lerobot_judge import check_images  # noqa: E402

FPS = 15
LENGTHS = [12, 17, 9]
TASKS = ["pick the cube", "place it"]
EP_TASK = [0, 1, 0]
SUCCESS = [1, 0, 1]
CAMS = {"top": (64, 64, "libsvtav1"), "wrist": (64, 80, "libx264")}  # H, W, encoder
DQ, DA = 6, 5
MOTORS = ["waist", "shoulder", "elbow", "wrist_flex", "wrist_roll", "gripper"]


def frames(cam, e, n):
    h, w, _ = CAMS[cam]
    y, x = np.mgrid[0:h, 0:w]
    out = np.zeros((n, h, w, 3), np.uint8)
    for t in range(n):
        img = np.stack([x * 2 + e * 30, y * 2 + t * 3, (x + y) + (cam == "wrist") * 60], -1)  # smooth
        cy, cx = 10 + (t * 3 + e * 7) % (h - 24), 8 + (t * 5 + e * 11) % (w - 24)
        img[cy:cy + 14, cx:cx + 14] = (250, 40 + 20 * e, 30)
        out[t] = img.astype(np.uint8)
    return out


def encode(path, imgs, encoder):
    os.makedirs(os.path.dirname(path), exist_ok=True)
    box = av.open(path, "w")
    st = box.add_stream(encoder, rate=FPS)
    st.width, st.height = imgs.shape[2], imgs.shape[1]
    st.pix_fmt = "yuv420p"
    st.options = {"g": "2", "crf": "30"}
    for img in imgs:
        for pkt in st.encode(av.VideoFrame.from_ndarray(img, format="rgb24")):
            box.mux(pkt)
    for pkt in st.encode():
        box.mux(pkt)
    box.close()


def fl(x):
    return [float(v) for v in np.asarray(x, np.float32)]


def make(version, root, work):
    os.makedirs(os.path.join(root, "meta"), exist_ok=True)
    os.makedirs(work, exist_ok=True)
    rng = np.random.default_rng(7)
    E = len(LENGTHS)
    qpos = [rng.normal(size=(n, DQ)).astype(np.float32) for n in LENGTHS]
    qpos[1][3, 2] = np.float32(1e-30)  # a tiny value, kept bit-exact
    action = [rng.normal(size=(n, DA)).astype(np.float32) * 3 for n in LENGTHS]
    imgs = {c: [frames(c, e, n) for e, n in enumerate(LENGTHS)] for c in CAMS}
    starts = np.concatenate([[0], np.cumsum(LENGTHS)[:-1]]).astype(int)
    spec = []

    def table(path, columns, rows):
        jl = os.path.join(work, "t%d.jsonl" % len(spec))
        with open(jl, "w") as f:
            for r in rows:
                f.write(json.dumps(r) + "\n")
        spec.append({"path": os.path.join(root, path), "jsonl": jl, "columns": columns})

    data_cols = {"timestamp": "FLOAT", "frame_index": "BIGINT", "episode_index": "BIGINT",
                 "index": "BIGINT", "task_index": "BIGINT", "observation.state": "FLOAT[]",
                 "action": "FLOAT[]", "next.reward": "FLOAT", "next.done": "BOOLEAN",
                 "next.success": "BOOLEAN"}

    def data_rows(e):
        return [{"timestamp": float(np.float32(t / FPS)), "frame_index": t, "episode_index": e,
                 "index": int(starts[e] + t), "task_index": EP_TASK[e], "observation.state": fl(qpos[e][t]),
                 "action": fl(action[e][t]), "next.reward": 0.0, "next.done": t == LENGTHS[e] - 1,
                 "next.success": bool(SUCCESS[e] and t == LENGTHS[e] - 1)} for t in range(LENGTHS[e])]

    features = {
        "observation.state": {"dtype": "float32", "shape": [DQ],
                              "names": {"motors": MOTORS} if version == "v2.1" else MOTORS},
        "action": {"dtype": "float32", "shape": [DA], "names": None},
    }
    for c, (h, w, enc) in CAMS.items():
        vi = {"video.fps": FPS, "video.height": h, "video.width": w, "video.channels": 3,
              "video.codec": "av1" if enc == "libsvtav1" else "h264", "video.pix_fmt": "yuv420p",
              "video.is_depth_map": False, "has_audio": False}
        features["observation.images." + c] = {"dtype": "video", "shape": [h, w, 3],
                                               "names": ["height", "width", "channel"],
                                               ("info" if version == "v3.0" else "video_info"): vi}
    for k in ("frame_index", "episode_index", "index", "task_index"):
        features[k] = {"dtype": "int64", "shape": [1], "names": None}
    features["timestamp"] = {"dtype": "float32", "shape": [1], "names": None}
    for k in ("next.done", "next.success"):
        features[k] = {"dtype": "bool", "shape": [1], "names": None}
    features["next.reward"] = {"dtype": "float32", "shape": [1], "names": None}
    info = {"codebase_version": version, "robot_type": "koch", "total_episodes": E,
            "total_frames": int(sum(LENGTHS)), "total_tasks": len(TASKS), "chunks_size": 1000,
            "fps": FPS, "splits": {"train": "0:2", "val": "2:3"}, "features": features}
    if version == "v3.0":
        info.update({"data_files_size_in_mb": 100, "video_files_size_in_mb": 500,
                     "data_path": "data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet",
                     "video_path": "videos/{video_key}/chunk-{chunk_index:03d}/file-{file_index:03d}.mp4"})
        data_file = [0, 0, 1]
        for f in (0, 1):
            rows = [r for e in range(E) if data_file[e] == f for r in data_rows(e)]
            table("data/chunk-000/file-%03d.parquet" % f, data_cols, rows)
        video_file = {"top": [0, 0, 0], "wrist": [0, 1, 1]}
        ep_cols = {"episode_index": "BIGINT", "tasks": "VARCHAR[]", "length": "BIGINT",
                   "data/chunk_index": "BIGINT", "data/file_index": "BIGINT",
                   "dataset_from_index": "BIGINT", "dataset_to_index": "BIGINT",
                   # per-episode stats as LeRobot stores them; an image's are [3, 1, 1] lists
                   "stats/observation.state/mean": "DOUBLE[]",
                   "stats/observation.images.top/mean": "DOUBLE[][][]",
                   "meta/episodes/chunk_index": "BIGINT", "meta/episodes/file_index": "BIGINT"}
        ep_rows = []
        spans = {}
        for c, (h, w, enc) in CAMS.items():
            k = "observation.images." + c
            for col in ("chunk_index", "file_index"):
                ep_cols["videos/%s/%s" % (k, col)] = "BIGINT"
            for col in ("from_timestamp", "to_timestamp"):
                ep_cols["videos/%s/%s" % (k, col)] = "DOUBLE"
            for f in sorted(set(video_file[c])):
                members = [e for e in range(E) if video_file[c][e] == f]
                encode(os.path.join(root, "videos", k, "chunk-000", "file-%03d.mp4" % f),
                       np.concatenate([imgs[c][e] for e in members]), enc)
                before = 0
                for e in members:
                    spans[(c, e)] = (f, before / FPS, (before + LENGTHS[e]) / FPS)
                    before += LENGTHS[e]
        for e in range(E):
            r = {"episode_index": e, "tasks": [TASKS[EP_TASK[e]]], "length": LENGTHS[e],
                 "data/chunk_index": 0, "data/file_index": data_file[e],
                 "dataset_from_index": int(starts[e]), "dataset_to_index": int(starts[e] + LENGTHS[e]),
                 "stats/observation.state/mean": [float(v) for v in qpos[e].astype(np.float64).mean(axis=0)],
                 "stats/observation.images.top/mean": [[[float(v)]] for v in imgs["top"][e].mean(axis=(0, 1, 2)) / 255],
                 "meta/episodes/chunk_index": 0, "meta/episodes/file_index": 0 if e < 2 else 1}
            for c in CAMS:
                k = "observation.images." + c
                f, a, b = spans[(c, e)]
                r.update({"videos/%s/chunk_index" % k: 0, "videos/%s/file_index" % k: f,
                          "videos/%s/from_timestamp" % k: a, "videos/%s/to_timestamp" % k: b})
            ep_rows.append(r)
        table("meta/episodes/chunk-000/file-000.parquet", ep_cols, ep_rows[:2])
        table("meta/episodes/chunk-000/file-001.parquet", ep_cols, ep_rows[2:])
        table("meta/tasks.parquet", {"task_index": "BIGINT", "task": "VARCHAR"},
              [{"task_index": i, "task": t} for i, t in enumerate(TASKS)])
    else:
        info.update({"total_chunks": 1, "total_videos": E * len(CAMS),
                     "data_path": "data/chunk-{episode_chunk:03d}/episode_{episode_index:06d}.parquet",
                     "video_path": "videos/chunk-{episode_chunk:03d}/{video_key}/episode_{episode_index:06d}.mp4"})
        for e in range(E):
            table("data/chunk-000/episode_%06d.parquet" % e, data_cols, data_rows(e))
            for c, (h, w, enc) in CAMS.items():
                encode(os.path.join(root, "videos/chunk-000/observation.images.%s/episode_%06d.mp4" % (c, e)),
                       imgs[c][e], enc)
        with open(os.path.join(root, "meta/episodes.jsonl"), "w") as f:
            for e in range(E):
                f.write(json.dumps({"episode_index": e, "tasks": [TASKS[EP_TASK[e]]], "length": LENGTHS[e]}) + "\n")
        with open(os.path.join(root, "meta/tasks.jsonl"), "w") as f:
            for i, t in enumerate(TASKS):
                f.write(json.dumps({"task_index": i, "task": t}) + "\n")
    with open(os.path.join(root, "meta/info.json"), "w") as f:
        json.dump(info, f, indent=4)
    with open(os.path.join(work, "spec.json"), "w") as f:
        json.dump(spec, f)
    np.savez(os.path.join(work, "expected.npz"), qpos=np.concatenate(qpos), action=np.concatenate(action),
             **{"img_" + c: np.concatenate(imgs[c]) for c in CAMS})


def check(work, out):
    x = np.load(os.path.join(work, "expected.npz"))
    with h5py.File(out, "r") as f:
        assert float(f.attrs["fps"]) == FPS, f.attrs["fps"]
        assert list(f["episodes/length"][:]) == LENGTHS, f["episodes/length"][:]
        assert list(f["episodes/success"][:]) == SUCCESS, f["episodes/success"][:]
        assert np.array_equal(f["frames/qpos"][:].view(np.uint32), x["qpos"].view(np.uint32)), "qpos"
        assert np.array_equal(f["frames/action"][:].view(np.uint32), x["action"].view(np.uint32)), "action"
        src = [s.decode() if isinstance(s, bytes) else s for s in f["episodes/source"][:]]
        for e, s in enumerate(src):
            assert s.endswith("#episode_%d [task: %s]" % (e, TASKS[EP_TASK[e]])), s
        names = [s.decode() if isinstance(s, bytes) else s for s in f["meta/joint_names"][:]]
        assert names == MOTORS, names
        assert list(f["splits/train"][:]) == [0, 1] and list(f["splits/val"][:]) == [2]
        cams = [c.decode() if isinstance(c, bytes) else c for c in f["meta/cameras"][:]]
        assert cams == list(CAMS), cams
        ts = f["frames/timestamp_ns"][:]
        starts = np.concatenate([[0], np.cumsum(LENGTHS)[:-1]])
        for s, n in zip(starts, LENGTHS):  # float32 seconds snapped to the fps grid
            assert np.array_equal(ts[s:s + n], np.round(np.arange(n) * 1e9 / FPS).astype(np.int64)), ts[s:s + n]
        out_psnr = {c: check_images(x["img_" + c], f["frames/images/" + c][:], 30, c) for c in CAMS}
    print("fixture check: %s: %s" % (out, ", ".join("%s %.1f dB" % kv for kv in out_psnr.items())))


if __name__ == "__main__":
    if sys.argv[1] == "make":
        make(sys.argv[2], sys.argv[3], sys.argv[4])
    elif sys.argv[1] == "check":
        check(sys.argv[2], sys.argv[3])
    else:
        sys.exit(__doc__)
