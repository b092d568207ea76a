#!/usr/bin/python3
"""The torchvision baseline of `d3p bench augment`: T_r with torchvision on one core.

Reads the same uint8 images the C++ side augments (a raw file, [count, 4, H, W, 3]: view 0 I_t,
view 0 I_t+h, view 1 I_t, view 1 I_t+h per sample) and, per sample, draws one set of parameters
and applies to its 4 images, as one [4, 3, H, W] batch, the same ops: uint8 -> float [0, 1],
crop/pad by round(side*|p|) px + resize back (bilinear), horizontal flip with p = 0.5, rotation
(bilinear, zero fill), additive Gaussian noise sigma 0.02 (one value per pixel for R, G, B),
multiply by U(0.9, 1.1), clamp to [0, 1]. Prints JSON: samples_per_s (median of repeats).
Run with Debian's /usr/bin/python3 (python3-torch, python3-torchvision).
"""
import argparse
import json
import time

import numpy as np
import torch
import torchvision.transforms.functional as F
from torchvision.transforms import InterpolationMode


def augment(batch_u8, rng, gen):
    """batch_u8: uint8 tensor [4, H, W, 3] -> float [4, 3, H, W], one draw for all 4."""
    n, h, w, _ = batch_u8.shape
    x = batch_u8.permute(0, 3, 1, 2).float().div_(255.0)
    p = rng.uniform(-0.10, 0.10)
    px, py = int(np.round(w * abs(p))), int(np.round(h * abs(p)))
    if p < 0 and px > 0:
        x = F.crop(x, py, px, h - 2 * py, w - 2 * px)
        x = F.resize(x, [h, w], interpolation=InterpolationMode.BILINEAR, antialias=False)
    elif p > 0 and px > 0:
        x = F.pad(x, [px, py, px, py], fill=0)
        x = F.resize(x, [h, w], interpolation=InterpolationMode.BILINEAR, antialias=False)
    if rng.random() < 0.5:
        x = F.hflip(x)
    theta = rng.uniform(-15.0, 15.0)
    # torchvision's positive angle is counter-clockwise; T_r's positive theta is clockwise.
    x = F.rotate(x, -theta, interpolation=InterpolationMode.BILINEAR, fill=0)
    x = x + torch.randn((n, 1, h, w), generator=gen) * 0.02
    x = x * rng.uniform(0.9, 1.1)
    return x.clamp_(0.0, 1.0)


def main():
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--images", required=True, help="raw uint8 file [count, 4, H, W, 3]")
    ap.add_argument("--count", type=int, required=True)
    ap.add_argument("--size", type=int, default=128)
    ap.add_argument("--samples", type=int, default=500)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--seed", type=int, default=0)
    a = ap.parse_args()
    torch.set_num_threads(1)
    raw = np.fromfile(a.images, dtype=np.uint8)
    imgs = torch.from_numpy(raw.reshape(a.count, 4, a.size, a.size, 3))
    rng = np.random.default_rng(a.seed)
    gen = torch.Generator().manual_seed(a.seed)
    for i in range(min(20, a.samples)):  # warm-up
        augment(imgs[i % a.count], rng, gen)
    times = []
    for _ in range(max(1, a.repeats)):
        t0 = time.perf_counter()
        for i in range(a.samples):
            augment(imgs[i % a.count], rng, gen)
        times.append(time.perf_counter() - t0)
    med = sorted(times)[len(times) // 2]
    print(json.dumps({"peer": "torchvision " + __import__("torchvision").__version__,
                      "torch_threads": torch.get_num_threads(),
                      "samples": a.samples, "samples_per_s": a.samples / med}))


if __name__ == "__main__":
    main()
