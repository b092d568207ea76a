#!/usr/bin/python3
"""Benchmark: RLBench folder -> training file, d3p ingest vs a Python baseline, same run.

  /usr/bin/python3 bench/ingest_sim.py BUILD_DIR [EPISODES] [STEPS] [REPEATS]

Writes an RLBench-layout task (EPISODES x STEPS, front_rgb + wrist_rgb 128x128 PNGs,
low_dim_obs.pkl with stand-in Observation objects), then times:
  baseline: python3 pickle.load + cv2.imread/cvtColor per PNG + h5py write of the
            D3P authors' per-episode layout (uncompressed, chunk per frame), one process;
  d3p:      d3p ingest --jobs 1 and --jobs 2 (zstd level 3, stats, window index, sha256).
Prints the median wall time of REPEATS runs of each and the ratios.
"""
import os
import pickle
import shutil
import statistics
import subprocess
import sys
import tempfile
import time

import cv2
import h5py
import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "tests", "ingest", "sim"))
import fixtures  # noqa: E402  (stand-in RLBench classes)


def make_task(root, episodes, steps):
    for e in range(episodes):
        ep = os.path.join(root, "variation0", "episodes", "episode%d" % e)
        for cam in ("front_rgb", "wrist_rgb"):
            os.makedirs(os.path.join(ep, cam))
            for t in range(steps):
                img = cv2.GaussianBlur(fixtures.rgb_frame(e * 2 + (cam == "wrist_rgb"), t, 128, 128), (5, 5), 0)
                cv2.imwrite(os.path.join(ep, cam, "%d.png" % t), img)
        d = fixtures.Demo()
        d._observations = [fixtures.make_obs(t) for t in range(steps)]
        with open(os.path.join(ep, "low_dim_obs.pkl"), "wb") as f:
            pickle.dump(d, f, protocol=4)


def baseline(root, out_dir):
    eps = fixtures.rlbench_episodes(root)
    for i, ep in enumerate(eps):
        with open(os.path.join(ep, "low_dim_obs.pkl"), "rb") as f:
            obs = pickle.load(f)._observations
        with h5py.File(os.path.join(out_dir, "episode_%03d.hdf5" % i), "w") as f:
            for cam in ("front_rgb", "wrist_rgb"):
                imgs = np.stack([cv2.cvtColor(cv2.imread(os.path.join(ep, cam, "%d.png" % t)), cv2.COLOR_BGR2RGB)
                                 for t in range(len(obs))])
                f.create_dataset("observations/images/" + cam, data=imgs, chunks=(1, 128, 128, 3))
            jpos = np.array([o.joint_positions for o in obs], dtype=np.float32)
            grip = np.array([[o.gripper_open] for o in obs], dtype=np.float32)
            f["observations/proprioception/jpos"] = jpos
            f["observations/proprioception/gripper_open"] = grip
            f["actions/jpos"] = jpos
            f["actions/open"] = grip


def timed(fn, repeats):
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def main():
    build = sys.argv[1]
    episodes = int(sys.argv[2]) if len(sys.argv) > 2 else 8
    steps = int(sys.argv[3]) if len(sys.argv) > 3 else 60
    repeats = int(sys.argv[4]) if len(sys.argv) > 4 else 3
    d3p = os.path.join(build, "bin", "d3p")
    work = tempfile.mkdtemp(prefix="d3p-bench-sim-")
    try:
        root = os.path.join(work, "task")
        make_task(root, episodes, steps)
        frames = episodes * steps

        def run_baseline():
            out = os.path.join(work, "baseline")
            shutil.rmtree(out, ignore_errors=True)
            os.makedirs(out)
            baseline(root, out)

        def run_d3p(jobs):
            subprocess.run([d3p, "ingest", root, "-o", os.path.join(work, "out.h5"), "--image-size", "0",
                            "--jobs", str(jobs)], check=True, stdout=subprocess.DEVNULL)

        tb = timed(run_baseline, repeats)
        t1 = timed(lambda: run_d3p(1), repeats)
        t2 = timed(lambda: run_d3p(2), repeats)
        print("RLBench %d episodes x %d steps x 2 cameras 128x128 (%d frames), median of %d" %
              (episodes, steps, frames, repeats))
        print("  python baseline (pickle + cv2 + h5py, uncompressed): %.2f s  (%.0f frames/s)" % (tb, frames / tb))
        print("  d3p ingest --jobs 1 (zstd, stats, index, sha256):   %.2f s  (%.0f frames/s)  %.2fx" %
              (t1, frames / t1, tb / t1))
        print("  d3p ingest --jobs 2:                                 %.2f s  (%.0f frames/s)  %.2fx" %
              (t2, frames / t2, tb / t2))
    finally:
        shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    main()
