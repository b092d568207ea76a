"""Judge: reads a d3p dataset made from the teleop recording with h5py and checks that every
frame holds the camera frames and joint values of its tick (plan in teleop_gen.py).
Usage: check_teleop.py DATASET.h5 PLAN.json EPISODES [REPORT.json]"""
import json
import sys

import h5py
import numpy as np

path, plan_path, episodes = sys.argv[1], sys.argv[2], int(sys.argv[3])
plan = json.load(open(plan_path))
T0 = int(plan["t0"])
front_stamps = sorted(int(m["stamp_ns"]) for m in plan["messages"] if m["kind"] == "image")
wrist_stamps = sorted(int(m["stamp_ns"]) for m in plan["messages"] if m["kind"] == "jpeg")


def fail(msg):
    sys.exit("%s: %s" % (path, msg))


def latest(stamps, tick):
    i = int(np.searchsorted(np.array(stamps, dtype=np.int64), tick, side="right")) - 1
    if i < 0:
        fail("tick %d precedes every frame" % tick)
    return i


with h5py.File(path, "r") as f:
    ts = f["/frames/timestamp_ns"][:]
    front = f["/frames/images/front"]
    wrist = f["/frames/images/wrist"]
    qpos = f["/frames/qpos"][:]
    action = f["/frames/action"][:]
    starts, lengths = f["/episodes/start"][:], f["/episodes/length"][:]
    if len(starts) != episodes:
        fail("%d episodes, expected %d" % (len(starts), episodes))
    names = [n.decode() if isinstance(n, bytes) else n for n in f["/meta/joint_names"][:]] \
        if "joint_names" in f["/meta"] else None
    for s, n in zip(starts, lengths):
        if n != 30:
            fail("episode at %d has %d frames, expected 30 (ticks 5 ms .. 2.967 s at 10 Hz)" % (s, n))
        if ts[s] != T0 + 5000000:
            fail("first tick %d, expected %d (the latest first stamp)" % (ts[s], T0 + 5000000))
        if not np.all(np.diff(ts[s:s + n]) == 100000000):
            fail("ticks are not 100 ms apart")
    for k in range(len(ts)):
        tick = int(ts[k])
        i = latest(front_stamps, tick)
        px = front[k]
        want = np.array([i % 256, i // 256, 200], np.uint8)
        if not np.all(px == want):
            fail("frame %d (tick %d): front shows %s, expected camera frame %d %s" %
                 (k, tick, px[0, 0], i, want))
        j = latest(wrist_stamps, tick)
        w = wrist[k].astype(int)
        got = int(round(w[..., 0].mean() / 8)) + 32 * int(round(w[..., 1].mean() / 8))
        if got != j or abs(w[..., 2].mean() - 128) > 4 or w.reshape(-1, 3).std(axis=0).max() > 3:
            fail("frame %d (tick %d): wrist shows frame %d (mean %s), expected %d" %
                 (k, tick, got, w.mean(axis=(0, 1)), j))
        t = (tick - T0) / 1e9
        want_q = [0.1 * a + 0.5 * t for a in range(7)] + [0.03 + 0.002 * t]
        if not np.allclose(qpos[k], want_q, atol=2e-6):
            fail("frame %d: qpos %s, expected %s" % (k, qpos[k], want_q))
    if not np.array_equal(action, qpos):
        fail("actions are not the observed joint states (the D3P convention)")
    if names is not None and names != ["j%d" % a for a in range(1, 8)] + ["gripper"]:
        fail("joint names %s" % names)
if len(sys.argv) > 4:
    rep = json.load(open(sys.argv[4]))
    streams = {s["stream"]: s for s in rep["episodes"][0]["streams"]}
    if abs(streams["/joint_states"]["rate_hz"] - 500) > 1 or abs(streams["/cam_front/image_raw"]["rate_hz"] - 30) > 0.1:
        fail("report rates %s" % streams)
    if any(s["dropped_ticks"] for s in streams.values()):
        fail("report shows dropped ticks: %s" % streams)
    if streams["/cam_front/image_raw"]["max_skew_s"] > 1 / 30.0:
        fail("camera skew above one frame period")
print("%s: %d frames hold the camera frames and joint values of their ticks" % (path, len(ts)))
