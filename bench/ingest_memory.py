"""Memory check for d3p ingest: writes an MCAP of about SIZE_GB (unchunked, CDR by hand), then
runs `d3p ingest` on it under /usr/bin/time and prints the peak RSS.

  ingest_memory.py D3P WORKDIR [SIZE_GB] [--jpeg] [--rate HZ]

Default: raw 640x480 rgb8 frames at 30 Hz on one camera.  --jpeg: two cameras of 640x480 JPEG
frames at 30 Hz (python3-opencv encodes 64 distinct noisy frames per camera, reused in turn),
the shape of `d3p bench ingest`.  Joints (JointState) at 100 Hz.  The recording is deleted
afterwards; the dataset is kept in WORKDIR and its size printed.

--baseline: also ingest the same recording with D3P_INGEST_WHOLE_EPISODES=1 (each episode read
whole, then written, as before the streaming writer) into big-whole.h5, and compare the two
datasets' stored chunks and rows (h5py)."""
import os
import struct
import subprocess
import sys

args = [a for a in sys.argv[1:] if not a.startswith("--")]
jpeg = "--jpeg" in sys.argv
rate = "10"
if "--rate" in sys.argv:
    rate = sys.argv[sys.argv.index("--rate") + 1]
    args.remove(rate)
d3p, work = args[0], args[1]
size_gb = float(args[2]) if len(args) > 2 else 2.0
os.makedirs(work, exist_ok=True)
path = os.path.join(work, "big.mcap")
W, H = 640, 480
T0 = 1700000000 * 10**9


def rec(op, body):
    return struct.pack("<BQ", op, len(body)) + body


def s(x):
    return struct.pack("<I", len(x)) + x


def cdr_str(x):
    b = x.encode() + b"\0"
    return struct.pack("<I", len(b)) + b


def pad(buf, a):
    return buf + b"\0" * ((-(len(buf) - 4)) % a)


def header(t, frame):
    return b"\x00\x01\x00\x00" + struct.pack("<iI", t // 10**9, t % 10**9) + cdr_str(frame)


if jpeg:
    import cv2
    import numpy as np
    rng = np.random.default_rng(0)
    cams = []
    for c in range(2):
        frames = []
        for i in range(64):
            img = rng.integers(0, 256, (H, W, 3), dtype=np.uint8)
            img = cv2.GaussianBlur(img, (5, 5), 1.5)
            cv2.circle(img, ((i * 7 + c * 100) % W, 240), 60, (255, 80 * c, 30), -1)
            ok, enc = cv2.imencode(".jpg", img, [cv2.IMWRITE_JPEG_QUALITY, 85])
            frames.append(enc.tobytes())
        cams.append(frames)
    per_tick = sum(len(f[0]) for f in cams) + 4 * 200
    channels = ((1, b"/cam_front/compressed", b"sensor_msgs/msg/CompressedImage"),
                (2, b"/cam_wrist/compressed", b"sensor_msgs/msg/CompressedImage"),
                (3, b"/joint_states", b"sensor_msgs/msg/JointState"))
    ticks = int(size_gb * 2**30 / per_tick)
    ingest_cams = ["--camera", "front=/cam_front/compressed", "--camera", "wrist=/cam_wrist/compressed"]
else:
    row = bytes(range(256)) * (W * 3 // 256) + bytes(W * 3 % 256)
    pixels = row * H
    channels = ((1, b"/cam", b"sensor_msgs/msg/Image"), (3, b"/joint_states", b"sensor_msgs/msg/JointState"))
    ticks = int(size_gb * 2**30 / (W * H * 3))
    ingest_cams = ["--camera", "cam=/cam"]

with open(path, "wb") as f:
    f.write(b"\x89MCAP0\r\n")
    f.write(rec(1, s(b"ros2") + s(b"ingest_memory.py")))
    for cid, topic, typ in channels:
        f.write(rec(3, struct.pack("<H", cid) + s(typ) + s(b"ros2msg") + s(b"")))
        f.write(rec(4, struct.pack("<HH", cid, cid) + s(topic) + s(b"cdr") + struct.pack("<I", 0)))
    for i in range(ticks):
        t = T0 + i * 10**9 // 30
        if jpeg:
            for c in range(2):
                data = cams[c][i % 64]
                b = pad(header(t, "cam") + cdr_str("jpeg"), 4) + struct.pack("<I", len(data)) + data
                f.write(rec(5, struct.pack("<HIQQ", 1 + c, 0, t, t) + b))
        else:
            b = pad(header(t, "cam"), 4) + struct.pack("<II", H, W) + cdr_str("rgb8") + b"\0"
            b = pad(b, 4) + struct.pack("<II", W * 3, len(pixels)) + pixels
            f.write(rec(5, struct.pack("<HIQQ", 1, 0, t, t) + b))
        for k in range(4):
            tj = t + k * 10**7 - 5 * 10**6
            j = pad(header(tj, "b"), 4) + struct.pack("<I", 2) + cdr_str("a1")
            j = pad(j, 4) + cdr_str("a2")
            j = pad(j, 4) + struct.pack("<I", 2)
            j = pad(j, 8) + struct.pack("<dd", 0.1, 0.2) + struct.pack("<II", 0, 0)
            f.write(rec(5, struct.pack("<HIQQ", 3, 0, tj, tj) + j))
    f.write(rec(0x0F, struct.pack("<I", 0)))
    f.write(rec(2, struct.pack("<QQI", 0, 0, 0)))
    f.write(b"\x89MCAP0\r\n")
print("recording: %s, %.2f GB, %d ticks of %s at 30 Hz, ingest --rate %s" %
      (path, os.path.getsize(path) / 2**30, ticks, "2 JPEG cameras" if jpeg else "1 rgb8 camera", rate))
baseline = "--baseline" in sys.argv


def ingest(out_h5, env_extra):
    env = dict(os.environ, **env_extra)
    out = subprocess.run(["/usr/bin/time", "-f", "peak RSS %M KB, %e s", d3p, "ingest", path, "-o",
                          out_h5] + ingest_cams + ["--joints", "/joint_states", "--rate", rate],
                         capture_output=True, text=True, env=env)
    print(out.stdout.strip())
    print(out.stderr.strip())
    if out.returncode == 0:
        print("dataset: %.0f MB" % (os.path.getsize(out_h5) / 2**20))
    return out.returncode


out_h5 = os.path.join(work, "big.h5")
whole_h5 = os.path.join(work, "big-whole.h5")
try:
    print("== streamed (d3p ingest)")
    rc = ingest(out_h5, {})
    if baseline and rc == 0:
        print("== baseline: whole episodes (D3P_INGEST_WHOLE_EPISODES=1)")
        rc = ingest(whole_h5, {"D3P_INGEST_WHOLE_EPISODES": "1"})
finally:
    os.remove(path)
if baseline and rc == 0:
    import h5py
    import numpy as np
    with h5py.File(out_h5, "r") as a, h5py.File(whole_h5, "r") as b:
        for name in ("frames/qpos", "frames/action", "frames/timestamp_ns", "episodes/length",
                     "index/windows"):
            assert np.array_equal(a[name][()], b[name][()]), name
        for cam in a["frames/images"]:
            da, db = a["frames/images/" + cam], b["frames/images/" + cam]
            assert da.shape == db.shape, cam
            for i in range(da.shape[0]):
                assert da.id.read_direct_chunk((i, 0, 0, 0))[1] == \
                    db.id.read_direct_chunk((i, 0, 0, 0))[1], (cam, i)
    print("the two datasets store the same chunks and rows")
    same = subprocess.run(["cmp", "-s", out_h5, whole_h5]).returncode == 0
    print("and are byte-identical" if same else "(their bytes differ: chunk addresses)")
sys.exit(rc)
