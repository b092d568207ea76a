"""Judge of `d3p sim demos`: the same seeds written as a d3p dataset (read with h5py) and as
RLBench folders (PNGs read with OpenCV, low_dim_obs.pkl unpickled by Python's pickle with
stand-in classes registered under RLBench's module paths) must hold the same demos.
Usage: demos_judge.py D3P WORKDIR"""
import json
import os
import pickle
import subprocess
import sys
import types

import cv2
import h5py
import numpy as np

d3p, work = sys.argv[1:3]
h5 = os.path.join(work, "demos.h5")
rl = os.path.join(work, "rlbench")
common = ["--task", "push_button", "-n", "3", "--seed", "5", "--image-size", "48",
          "--init", "random", "--json"]


def run(args):
    p = subprocess.run([d3p] + args, capture_output=True, text=True)
    assert p.returncode == 0, (args, p.stdout, p.stderr)
    return p.stdout


summary = json.loads(run(["sim", "demos"] + common + ["-o", h5]))
assert summary["episodes_written"] == 3 and summary["successes"] == 3, summary
rl_summary = json.loads(run(["sim", "demos"] + common + ["--rlbench-dir", rl]))
assert rl_summary["lengths"] == summary["lengths"], (rl_summary, summary)

# The dataset, through h5py.
with h5py.File(h5, "r") as f:
    assert f.attrs["format"] == "d3p-dataset"
    assert float(f.attrs["fps"]) == 10.0, f.attrs["fps"]
    start = f["episodes/start"][:]
    length = f["episodes/length"][:]
    assert list(length) == summary["lengths"], (length, summary)
    assert list(f["episodes/success"][:]) == [1, 1, 1]
    qpos = f["frames/qpos"][:]
    action = f["frames/action"][:]
    front = f["frames/images/front"][:]
    wrist = f["frames/images/wrist"][:]
    n = int(length.sum())
    assert qpos.shape == (n, 8) and action.shape == (n, 8), (qpos.shape, action.shape)
    assert front.shape == (n, 48, 48, 3) and wrist.shape == (n, 48, 48, 3)
    assert set(np.unique(qpos[:, 7])) <= {0.0, 1.0} and set(np.unique(action[:, 7])) <= {0.0, 1.0}
    assert front.std() > 10 and wrist.std() > 10  # real renders, not blank frames
    ts = f["frames/timestamp_ns"][:]
    for s, l in zip(start, length):
        assert (np.diff(ts[s:s + l]) == 100_000_000).all()

# RLBench's classes, as stand-ins (the unpickler looks them up by module path).
for mod, cls in [("rlbench", None), ("rlbench.backend", None),
                 ("rlbench.backend.observation", "Observation"), ("rlbench.demo", "Demo")]:
    m = types.ModuleType(mod)
    if cls:
        setattr(m, cls, type(cls, (object,), {"__module__": mod}))
    sys.modules[mod] = m

episodes = os.path.join(rl, "variation0", "episodes")
assert sorted(os.listdir(episodes)) == ["episode0", "episode1", "episode2"], os.listdir(episodes)
for e in range(3):
    d = os.path.join(episodes, "episode%d" % e)
    s, l = int(start[e]), int(length[e])
    for cam, frames in [("front_rgb", front), ("wrist_rgb", wrist)]:
        names = sorted(os.listdir(os.path.join(d, cam)), key=lambda x: int(x.split(".")[0]))
        assert names == ["%d.png" % k for k in range(l)], (cam, names[:3], l)
        for k in range(l):
            img = cv2.imread(os.path.join(d, cam, "%d.png" % k), cv2.IMREAD_UNCHANGED)
            assert img is not None and img.shape == (48, 48, 3)
            assert np.array_equal(img[:, :, ::-1], frames[s + k]), (e, cam, k)
    with open(os.path.join(d, "low_dim_obs.pkl"), "rb") as fh:
        demo = pickle.load(fh)
    assert type(demo).__module__ == "rlbench.demo" and type(demo).__name__ == "Demo"
    obs = demo._observations
    assert isinstance(obs, list) and len(obs) == l, (len(obs), l)
    for k, o in enumerate(obs):
        assert type(o).__module__ == "rlbench.backend.observation"
        assert o.front_rgb is None and o.wrist_rgb is None
        jp = o.joint_positions
        assert isinstance(jp, np.ndarray) and jp.dtype == np.float64 and jp.shape == (7,)
        assert np.array_equal(jp.astype(np.float32), qpos[s + k, :7]), (e, k)
        assert isinstance(o.gripper_open, float) and o.gripper_open == qpos[s + k, 7]
        g = o.gripper_joint_positions
        assert g.dtype == np.float64 and g.shape == (2,) and (g >= -0.002).all() and (g <= 0.041).all()
        assert o.joint_velocities.shape == (7,) and o.gripper_pose.shape == (7,)
        assert abs(np.linalg.norm(o.gripper_pose[3:]) - 1) < 1e-4  # unit quaternion
        # RLBench's convention: observation k+1 holds the action applied at k; the dataset's
        # rows are those commands (--actions commanded).
        jpa = o.misc["joint_position_action"]
        assert jpa.dtype == np.float64 and jpa.shape == (8,)
        if k > 0:
            assert np.array_equal(jpa.astype(np.float32), action[s + k - 1]), (e, k)

# The RLBench folders go through d3p's RLBench ingest path and give back the same demos.
ingested = os.path.join(work, "ingested.h5")
run(["ingest", rl, "-o", ingested, "--format", "rlbench", "--image-size", "0",
     "--action", "command"])
with h5py.File(ingested, "r") as f:
    assert list(f["episodes/length"][:]) == list(length)
    assert np.array_equal(f["frames/qpos"][:], qpos)
    assert np.array_equal(f["frames/images/front_rgb"][:], front)
    got = f["frames/action"][:]
    for s, l in zip(start, length):  # RLBench keeps no command after the last observation
        assert np.array_equal(got[s:s + l - 1], action[s:s + l - 1])

# The CLI contract: info and validate accept the file; bad flags fail with one error line.
info = json.loads(run(["info", h5, "--json"]))
run(["validate", h5])
p = subprocess.run([d3p, "sim", "demos", "--task", "stack_wine", "-o", h5], capture_output=True,
                   text=True)
assert p.returncode == 1 and p.stderr.startswith("error:"), p.stderr
p = subprocess.run([d3p, "sim", "demos", "--task", "push_button", "-n", "1", "--rlbench-dir", rl],
                   capture_output=True, text=True)
assert p.returncode == 1 and "already holds episode" in p.stderr, p.stderr  # refuses to mix into old episodes
print("sim demos judge: ok (%d frames, lengths %s)" % (n, summary["lengths"]))
