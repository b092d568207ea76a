#!/usr/bin/python3
"""Start-up cost of d3p commands: a baseline binary beside this build, in the same run.

  bench/startup.py OLD_D3P NEW_D3P [--runs 15]

Times `--version`, `info` on a small dataset, `lint` on it, `ingest` of a small LeRobot
dataset (made here by the new build: synth, then convert --to lerobot) and `train --help`
(a LibTorch command through the hand-off), alternating old and new runs. Prints, per command,
the median wall time (ms) and the median peak resident memory (MB) of each, and the ratio.
Peak memory is the process's own (wait4's ru_maxrss): after an exec it is the executable that
ran the command.
"""
import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time


def run_once(argv):
    t0 = time.perf_counter()
    p = subprocess.Popen(argv, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    _, status, usage = os.wait4(p.pid, 0)
    wall = time.perf_counter() - t0
    err = p.stderr.read().decode(errors="replace")
    p.stderr.close()
    if os.waitstatus_to_exitcode(status) != 0:
        sys.exit(f"error: `{' '.join(argv)}` failed: {err.strip()}")
    return wall * 1e3, usage.ru_maxrss / 1024.0


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("old")
    ap.add_argument("new")
    ap.add_argument("--runs", type=int, default=15)
    a = ap.parse_args()
    tmp = tempfile.mkdtemp(prefix="d3p-startup-")
    ds = os.path.join(tmp, "small.h5")
    le = os.path.join(tmp, "lerobot")
    subprocess.run([a.new, "synth", "-o", ds, "--episodes", "2", "--image-size", "64", "--seed", "1"],
                   check=True, stdout=subprocess.DEVNULL)
    subprocess.run([a.new, "convert", ds, "--to", "lerobot", "-o", le], check=True,
                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    out = os.path.join(tmp, "out.h5")
    cases = [
        ("--version", ["--version"]),
        ("info small.h5", ["info", ds]),
        ("lint small.h5", ["lint", ds]),
        ("ingest lerobot (2 episodes)", ["ingest", le, "-o", out]),
        ("train --help", ["train", "--help"]),
    ]
    print(f"{a.runs} runs each, alternating; old = {a.old}, new = {a.new}")
    print(f"{'command':30s} {'old ms':>8s} {'new ms':>8s} {'ratio':>6s}   {'old MB':>7s} {'new MB':>7s}")
    for label, args in cases:
        res = {"old": ([], []), "new": ([], [])}
        for _ in range(a.runs):
            for key, binary in (("old", a.old), ("new", a.new)):
                if os.path.exists(out):
                    os.remove(out)
                ms, mb = run_once([binary] + args)
                res[key][0].append(ms)
                res[key][1].append(mb)
        om, nm = statistics.median(res["old"][0]), statistics.median(res["new"][0])
        print(f"{label:30s} {om:8.1f} {nm:8.1f} {om / nm:5.1f}x   "
              f"{statistics.median(res['old'][1]):7.1f} {statistics.median(res['new'][1]):7.1f}")


if __name__ == "__main__":
    main()
