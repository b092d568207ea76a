#!/usr/bin/env python3
"""Summarises `d3p sim eval --trace DIR` traces, one line per episode plus totals.

Usage: trace_summary.py DIR [DIR ...]

Per episode: success, steps, closest approach of the tool point to the target (cm), the number
of plan jumps (a query whose first executed row is more than 0.3 rad from the current joints on
some joint), the mean tracking error |commanded - reached| one step later (mrad), the share of
executed rows from the visual branch, the mean age of executed rows (queries since sampled), and
the first step the gripper command closes. Standard library only (any python3).
"""
import glob
import json
import math
import os
import sys


def summarise(path):
    d = json.load(open(path))
    trace, queries = d["trace"], d["queries"]
    target = d.get("target")
    closest = None
    if target:
        closest = min(math.dist(s["tool"][:3], target) for s in trace) if trace else None
    jumps = 0
    for s in trace:
        if s["query"] and s["t"] > 0:
            if max(abs(a - q) for a, q in zip(s["action"][:7], s["qpos"][:7])) > 0.3:
                jumps += 1
    track = []
    for prev, cur in zip(trace, trace[1:]):
        track.append(max(abs(a - q) for a, q in zip(prev["action"][:7], cur["qpos"][:7])))
    visual = rows = 0
    ages = []
    qi = {q["step"]: q for q in queries}
    for s in trace:
        q = qi.get(s["t"] - s["row"])
        if q and "branch" in q:
            rows += 1
            visual += q["branch"][s["row"]] == 0
            ages.append(q["age"][s["row"]])
    close = next((s["t"] for s in trace if s["action"][7] < 0.5), None)
    return {
        "file": os.path.basename(path), "seed": d["seed"], "success": d["success"],
        "steps": d["steps"], "closest_cm": None if closest is None else 100 * closest,
        "jumps": jumps, "track_mrad": 1000 * sum(track) / max(1, len(track)),
        "visual_share": visual / rows if rows else None,
        "mean_age": sum(ages) / len(ages) if ages else None, "close_step": close,
    }


def main():
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    files = []
    for d in sys.argv[1:]:
        files += sorted(glob.glob(os.path.join(d, "episode*_seed*.json")),
                        key=lambda p: int(os.path.basename(p)[7:].split("_")[0]))
    if not files:
        sys.exit("trace_summary: no episode*_seed*.json traces in " + " ".join(sys.argv[1:]))
    rows = [summarise(f) for f in files]
    fmt = lambda v, f: "-" if v is None else f % v
    print("seed  ok  steps closest_cm jumps track_mrad visual_share mean_age close_step")
    for r in rows:
        print("%4d %3s %6d %10s %5d %10.1f %12s %8s %10s" % (
            r["seed"], "yes" if r["success"] else "no", r["steps"], fmt(r["closest_cm"], "%.1f"),
            r["jumps"], r["track_mrad"], fmt(r["visual_share"], "%.2f"), fmt(r["mean_age"], "%.2f"),
            fmt(r["close_step"], "%d")))
    n = len(rows)
    ok = sum(r["success"] for r in rows)
    cl = [r["closest_cm"] for r in rows if r["closest_cm"] is not None]
    print("total: %d/%d successes, mean closest %.1f cm, %.1f jumps/episode" % (
        ok, n, sum(cl) / max(1, len(cl)), sum(r["jumps"] for r in rows) / n))


if __name__ == "__main__":
    main()
