"""Judge: compares two message dumps (JSON lines) as multisets keyed by topic, log time and
sha256; decoded fields present in the reference must equal ours. Exit 1 on any difference."""
import json
import sys


def load(path):
    out = []
    with open(path) as f:
        for line in f:
            m = json.loads(line)
            m["log_time_ns"] = int(m["log_time_ns"])
            out.append(m)
    out.sort(key=lambda m: (m["topic"], m["log_time_ns"], m["sha256"]))
    return out


def norm(v):
    if isinstance(v, str) and v.isdigit():
        return int(v)
    if isinstance(v, list):
        return [norm(x) for x in v]
    if isinstance(v, dict):
        return {k: norm(x) for k, x in v.items()}
    return v


ours, theirs = load(sys.argv[1]), load(sys.argv[2])
label = sys.argv[3] if len(sys.argv) > 3 else sys.argv[2]
if len(ours) != len(theirs):
    sys.exit("%s: %d messages read by d3p, %d by the reference" % (label, len(ours), len(theirs)))
decoded = 0
for a, b in zip(ours, theirs):
    for k in ("topic", "type", "log_time_ns", "sha256", "size"):
        if a[k] != b[k]:
            sys.exit("%s: %s differs: d3p %r, reference %r" % (label, k, a[k], b[k]))
    if "decoded" in b:
        if "decoded" not in a:
            sys.exit("%s: %s at %d: reference decoded it, d3p did not (%s)" %
                     (label, a["topic"], a["log_time_ns"], a.get("error")))
        for k, v in b["decoded"].items():
            if norm(a["decoded"].get(k)) != norm(v):
                sys.exit("%s: %s at %d: field %s: d3p %r, reference %r" %
                         (label, a["topic"], a["log_time_ns"], k, a["decoded"].get(k), v))
        decoded += 1
print("%s: %d messages identical, %d decoded and equal" % (label, len(ours), decoded))
