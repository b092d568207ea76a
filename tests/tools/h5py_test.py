"""Judge: Debian's h5py (through d3p's zstd plugin) reads what d3p wrote, and d3p reads what
h5py wrote. Usage: h5py_test.py D3P PATTERN_WRITER WORKDIR"""
import json
import os
import subprocess
import sys

import h5py
import numpy as np

d3p, writer, work = sys.argv[1:4]
os.makedirs(work, exist_ok=True)
path = os.path.join(work, "pattern.h5")
subprocess.run([writer, path, "3"], check=True)

with h5py.File(path, "r") as f:
    assert f.attrs["format"] == "d3p-dataset", f.attrs["format"]
    assert f.attrs["format_version"] == 1
    start = f["episodes/start"][:]
    length = f["episodes/length"][:]
    assert list(length) == [5, 6, 7], length
    sizes = {"cam0": (12, 10), "cam1": (7, 9)}
    for k, cam in enumerate(["cam0", "cam1"]):
        ds = f["frames/images/" + cam]
        fid, flags, opts, name = ds.id.get_create_plist().get_filter(0)
        assert fid == 32015 and opts[0] == 3, (fid, opts, name)
        assert ds.chunks == (1,) + sizes[cam] + (3,), ds.chunks
        pix = ds[:]
        h, w = sizes[cam]
        assert pix.shape == (18, h, w, 3) and pix.dtype == np.uint8
        for e in range(3):
            t = np.arange(length[e])[:, None, None, None]
            y = np.arange(h)[None, :, None, None]
            x = np.arange(w)[None, None, :, None]
            c = np.arange(3)[None, None, None, :]
            want = ((e * 31 + k * 50 + t * 7 + y * 3 + x + c) % 256).astype(np.uint8)
            got = pix[start[e]:start[e] + length[e]]
            assert np.array_equal(got, want), (cam, e)
    qpos = f["frames/qpos"][:]
    action = f["frames/action"][:]
    ts = f["frames/timestamp_ns"][:]
    for e in range(3):
        t = np.arange(length[e], dtype=np.float32)[:, None]
        rows = slice(start[e], start[e] + length[e])
        assert np.array_equal(qpos[rows], (e * 100 + t + np.arange(3, dtype=np.float32) / np.float32(10)).astype(np.float32)), e
        assert np.array_equal(action[rows], (-(e * 100 + t) - np.arange(2, dtype=np.float32) / np.float32(10)).astype(np.float32)), e
        assert np.array_equal(ts[rows], e * 10**9 + np.arange(length[e]) * 10**8)
    # Stats against numpy's own percentile.
    for stream, x in (("qpos", qpos), ("action", action)):
        np.testing.assert_allclose(f["stats/%s/p02" % stream][:], np.percentile(x, 2, axis=0), rtol=1e-6)
        np.testing.assert_allclose(f["stats/%s/p98" % stream][:], np.percentile(x, 98, axis=0), rtol=1e-6)
        np.testing.assert_allclose(f["stats/%s/mean" % stream][:], x.mean(axis=0), rtol=1e-6)
        np.testing.assert_allclose(f["stats/%s/std" % stream][:], x.std(axis=0), rtol=1e-5)
    # Windows: every t with t + h inside its episode.
    h = f["index"].attrs["h"]
    want = [s + t for s, n in zip(start, length) for t in range(n - h)]
    assert list(f["index/windows"][:]) == want

# The other direction: h5py writes a d3p-layout file with zstd (compression=32015) and d3p
# validates and reads it.
other = os.path.join(work, "from_h5py.h5")
rng = np.random.default_rng(0)
imgs = rng.integers(0, 256, size=(9, 8, 6, 3), dtype=np.uint8)
q = rng.normal(size=(9, 4)).astype(np.float32)
a = rng.normal(size=(9, 4)).astype(np.float32)
with h5py.File(other, "w") as f:
    f.attrs["format"] = "d3p-dataset"
    f.attrs["format_version"] = np.int64(1)
    f.attrs["fps"] = 15.0
    f.attrs["action_kind"] = "joint_position"
    f.attrs["created_by"] = "h5py"
    f.create_dataset("frames/images/top", data=imgs, chunks=(3, 8, 6, 3), compression=32015, compression_opts=(5,))
    f.create_dataset("frames/qpos", data=q)
    f.create_dataset("frames/action", data=a)
    f.create_dataset("frames/timestamp_ns", data=np.arange(9, dtype=np.int64) * 1000)
    f["episodes/start"] = np.array([0, 4], dtype=np.int64)
    f["episodes/length"] = np.array([4, 5], dtype=np.int64)
    f["episodes/source"] = np.array(["x", "y"], dtype=object)
    f["episodes/success"] = np.array([-1, 1], dtype=np.int8)
    g = f.create_group("index")
    g.attrs["h"] = np.int64(1)
    g.attrs["l"] = np.int64(3)
    g.attrs["pad_mode"] = "repeat_last"
    g["windows"] = np.array([0, 1, 2, 4, 5, 6, 7], dtype=np.int64)
    for stream, x in (("qpos", q), ("action", a)):
        for name, v in (("p02", np.percentile(x, 2, axis=0)), ("p98", np.percentile(x, 98, axis=0)),
                        ("min", x.min(0)), ("max", x.max(0)), ("mean", x.mean(0)), ("std", x.std(0))):
            f["stats/%s/%s" % (stream, name)] = v.astype(np.float32)
    f["meta/cameras"] = np.array(["top"], dtype=object)
    f["meta/joint_names"] = np.array([], dtype=h5py.string_dtype())
    f["meta/provenance"] = np.array(["{}"], dtype=object)
r = subprocess.run([d3p, "validate", other], capture_output=True, text=True)
assert r.returncode == 0, r.stdout + r.stderr
info = json.loads(subprocess.run([d3p, "info", other, "--json"], check=True, capture_output=True, text=True).stdout)
assert info["windows"] == 7 and info["cameras"] == [{"name": "top", "height": 8, "width": 6}], info
assert info["pad_mode"] == "repeat_last" and info["qpos_dim"] == 4
# Its images are chunked 3 frames at a time: d3p reads them through HDF5 (not its per-frame
# fast path); merge re-chunks them one zstd chunk per frame, and h5py sees the same pixels.
merged = os.path.join(work, "merged.h5")
subprocess.run([d3p, "merge", other, other, "-o", merged], check=True, capture_output=True)
with h5py.File(merged, "r") as f:
    ds = f["frames/images/top"]
    assert ds.chunks == (1, 8, 6, 3), ds.chunks
    assert np.array_equal(ds[:9], imgs) and np.array_equal(ds[9:], imgs)
    assert np.array_equal(f["frames/qpos"][:9], q)
    assert list(f["episodes/length"][:]) == [4, 5, 4, 5]
print("h5py judge: 3 passed, 0 failed")
