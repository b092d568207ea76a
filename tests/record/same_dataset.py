"""Judge (h5py): two d3p datasets hold the same training data: every dataset under /frames,
/episodes (length, start, success), /index and /stats equal, and the same root attributes
(fps, horizon, ...), ignoring provenance, creation tool and the episodes' source strings.
Usage: same_dataset.py A.h5 B.h5 [EPISODES_OF_B_TO_MATCH]"""
import sys

import h5py
import numpy as np

a_path, b_path = sys.argv[1], sys.argv[2]
SKIP = {"/episodes/source"}


def items(f):
    out = {}

    def visit(name, obj):
        key = "/" + name
        if isinstance(obj, h5py.Dataset) and key not in SKIP and not key.startswith("/meta"):
            out[key] = obj
    f.visititems(visit)
    return out


with h5py.File(a_path, "r") as a, h5py.File(b_path, "r") as b:
    da, db = items(a), items(b)
    if sorted(da) != sorted(db):
        sys.exit("datasets differ: %s vs %s" % (sorted(da), sorted(db)))
    for k in sorted(da):
        x, y = da[k][()], db[k][()]
        if x.shape != y.shape or not np.array_equal(x, y):
            sys.exit("%s differs between %s and %s (shapes %s, %s)" % (k, a_path, b_path, x.shape, y.shape))
    for key in a.attrs:
        if key in ("created_by",):
            continue
        if key not in b.attrs or not np.array_equal(a.attrs[key], b.attrs[key]):
            sys.exit("root attribute %s differs" % key)
    n = a["/frames/timestamp_ns"].shape[0]
    print("%s == %s: %d frames, %d datasets equal" % (a_path, b_path, n, len(da)))
