#!/usr/bin/python3
"""The figures of docs/python.md: `import d3p` against what a Python user would otherwise write.

1. d3p.Loader (the C++ loader: frame cache, T_r, `--workers` C++ threads) windows/s, against a
   plain h5py + torchvision map-style Dataset (bench/peers/h5py_reader.py's window reads,
   bench/peers/torchvision_augment.py's T_r, the same normalisation) under a
   torch DataLoader with the same number of worker processes, the same batch size.
2. d3p.Dataset (raw windows, no resize or T_r) under the same DataLoader.
3. d3p.Policy.act: Python wall time per query against the C++ runtime's own total_ms.
Prints one JSON document. Needs: PYTHONPATH=<build>/python, HDF5_PLUGIN_PATH=<build>/hdf5-plugins.
Usage: bench/python_loader.py --d3p build/bin/d3p [--workers 2] [--windows 400] [--queries 20]
"""
import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

import h5py
import numpy as np
import torch

import d3p

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "peers"))
from torchvision_augment import augment  # noqa: E402  (the T_r of `d3p bench augment`'s peer)


class H5pyWindows(torch.utils.data.Dataset):
    """The h5py + torchvision Dataset a user writes: window i's two frames of every camera,
    qpos and action chunks (zero padding + mask), normalised, T_r of the 2V images."""

    def __init__(self, path, norm):
        self.path, self.norm, self.f = path, norm, None
        with h5py.File(path, "r") as f:
            self.windows = f["index/windows"][:]
            self.starts, lengths = f["episodes/start"][:], f["episodes/length"][:]
            self.ends = self.starts + lengths
            self.h, self.l = int(f["index"].attrs["h"]), int(f["index"].attrs["l"])
            self.cams = [c.decode() if isinstance(c, bytes) else c for c in f["meta/cameras"][:]]

    def __len__(self):
        return len(self.windows)

    def __getitem__(self, i):
        if self.f is None:  # one handle per worker process
            self.f = h5py.File(self.path, "r")
            self.rng = np.random.default_rng(os.getpid())
            self.gen = torch.Generator().manual_seed(os.getpid())
        w = int(self.windows[i])
        end = self.ends[int(np.searchsorted(self.starts, w, side="right") - 1)]
        imgs, q, a, pad = [], [], [], []
        for frame in (w, w + self.h):
            imgs += [self.f["frames/images/" + c][frame] for c in self.cams]
            n = min(self.l, end - frame)
            chunk = np.zeros((self.l, self.f["frames/action"].shape[1]), np.float32)
            chunk[:n] = self.f["frames/action"][frame:frame + n]
            q.append((self.f["frames/qpos"][frame] - self.norm["qpos"]["center"])
                     / self.norm["qpos"]["range"])
            a.append((chunk - self.norm["action"]["center"]) / self.norm["action"]["range"])
            pad.append(np.arange(self.l) >= n)
        x = torch.from_numpy(np.stack(imgs))
        return {"images": x.permute(0, 3, 1, 2).float() / 255, "aug": augment(x, self.rng, self.gen),
                "qpos": np.stack(q), "action": np.stack(a), "pad": np.stack(pad)}


def windows_per_s(batches, count):
    t0, seen = time.perf_counter(), 0
    for b in batches:
        seen += len(b["qpos"])
        if seen >= count:
            break
    return seen / (time.perf_counter() - t0)


def main():
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--d3p", required=True, help="the d3p binary (makes the data and bundle)")
    ap.add_argument("--data", help="a d3p dataset (default: d3p synth, 8 episodes, 96 px)")
    ap.add_argument("--bundle", help="a bundle (default: d3p train --preset tiny + export)")
    for name, default in (("workers", 2), ("batch", 8), ("windows", 400), ("queries", 20)):
        ap.add_argument("--" + name, type=int, default=default)
    a = ap.parse_args()
    torch.set_num_threads(1)
    tmp = tempfile.mkdtemp(prefix="d3p_python_bench_")
    run = lambda *args: subprocess.run([a.d3p, *args], check=True, capture_output=True)
    data = a.data or os.path.join(tmp, "data.h5")
    if not a.data:
        run("synth", "-o", data, "--episodes", "8", "--min-frames", "60", "--max-frames", "80",
            "--image-size", "96")
    size = d3p.info(data)["cameras"][0]["height"]
    steps = -(-a.windows // a.batch)
    ds = d3p.Dataset(data, split=None)
    norm = ds.normalizer()
    out = {"workers": a.workers, "batch": a.batch, "windows": steps * a.batch, "image_size": size}
    loader = d3p.Loader(data, batch_size=a.batch, threads=a.workers, steps=steps + 2,
                        image_size=size, seed=1)
    next(loader), next(loader)  # warm: threads started, first batches built
    out["d3p_loader_windows_per_s"] = windows_per_s(loader, steps * a.batch)
    dl = lambda dataset: torch.utils.data.DataLoader(
        dataset, batch_size=a.batch, shuffle=True, num_workers=a.workers,
        persistent_workers=True, generator=torch.Generator().manual_seed(1))
    peer = iter(dl(H5pyWindows(data, norm)))
    next(peer)
    out["h5py_torchvision_windows_per_s"] = windows_per_s(peer, steps * a.batch)
    raw = iter(dl(ds))
    next(raw)
    out["d3p_dataset_dataloader_windows_per_s"] = windows_per_s(raw, steps * a.batch)
    out["loader_vs_h5py"] = out["d3p_loader_windows_per_s"] / out["h5py_torchvision_windows_per_s"]
    bundle = a.bundle
    if not bundle:
        bundle = os.path.join(tmp, "bundle")
        run("train", "--preset", "tiny", "--data", data, "--out", os.path.join(tmp, "run"),
            "--steps", "2", "--batch-size", "2", "--set", "workers=1", "--set", "warmup_steps=1")
        run("export", os.path.join(tmp, "run"), "-o", bundle)
    policy = d3p.Policy(bundle, seed=0)
    cams = policy.info["cameras"]
    qpos = ds.qpos
    wall, inside = [], []
    for i in range(a.queries + 2):
        images = {c: ds.image(c, i) for c in cams}
        t0 = time.perf_counter()
        r = policy.act(images, qpos[i])
        if i >= 2:  # warm-up queries left out
            wall.append((time.perf_counter() - t0) * 1e3)
            inside.append(r["timings"]["total_ms"])
    out["act_wall_ms"] = float(np.median(wall))
    out["act_cpp_total_ms"] = float(np.median(inside))
    out["act_overhead"] = out["act_wall_ms"] / out["act_cpp_total_ms"] - 1
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
