"""Memory check for d3p ingest: writes an MCAP of about SIZE_GB of raw 640x480 rgb8 frames at
30 Hz plus JointState at 100 Hz (CDR by hand, unchunked), then runs `d3p ingest` on it under
/usr/bin/time and prints the peak RSS.  Usage: ingest_memory.py D3P WORKDIR [SIZE_GB]"""
import os
import struct
import subprocess
import sys

d3p, work = sys.argv[1], sys.argv[2]
size_gb = float(sys.argv[3]) if len(sys.argv) > 3 else 2.0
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


frames = int(size_gb * 2**30 / (W * H * 3))
with open(path, "wb") as f:
    f.write(b"\x89MCAP0\r\n")
    f.write(rec(1, s(b"ros2") + s(b"ingest_memory.py")))
    for cid, topic, typ in ((1, b"/cam", b"sensor_msgs/msg/Image"), (2, b"/joint_states", b"sensor_msgs/msg/JointState")):
        f.write(rec(3, struct.pack("<H", cid) + s(typ) + s(b"ros2msg") + s(b"")))
        f.write(rec(4, struct.pack("<HH", cid, cid) + s(topic) + s(b"cdr") + struct.pack("<I", 0)))
    row = bytes(range(256)) * (W * 3 // 256) + bytes(W * 3 % 256)
    pixels = row * H
    for i in range(frames):
        t = T0 + i * 10**9 // 30
        b = b"\x00\x01\x00\x00" + struct.pack("<iI", t // 10**9, t % 10**9) + cdr_str("cam")
        b = pad(b, 4) + struct.pack("<II", H, W) + cdr_str("rgb8") + b"\0"
        b = pad(b, 4) + struct.pack("<II", W * 3, len(pixels)) + pixels
        f.write(rec(5, struct.pack("<HIQQ", 1, 0, t, t) + b))
        for k in range(4):
            tj = t + k * 10**7 - 5 * 10**6
            j = b"\x00\x01\x00\x00" + struct.pack("<iI", tj // 10**9, tj % 10**9) + cdr_str("b")
            j = pad(j, 4) + struct.pack("<I", 2) + cdr_str("a1") + pad(b"", 1)
            j = pad(j, 4) + cdr_str("a2")
            j = pad(j, 4) + struct.pack("<I", 2)
            j = pad(j, 8) + struct.pack("<dd", 0.1, 0.2) + struct.pack("<II", 0, 0)
            f.write(rec(5, struct.pack("<HIQQ", 2, 0, tj, tj) + j))
    f.write(rec(0x0F, struct.pack("<I", 0)))
    f.write(rec(2, struct.pack("<QQI", 0, 0, 0)))
    f.write(b"\x89MCAP0\r\n")
print("recording: %s, %.2f GB, %d frames" % (path, os.path.getsize(path) / 2**30, frames))
out = subprocess.run(["/usr/bin/time", "-f", "peak RSS %M KB, %e s", d3p, "ingest", path, "-o",
                      os.path.join(work, "big.h5"), "--camera", "cam=/cam", "--joints",
                      "/joint_states", "--rate", "10"], capture_output=True, text=True)
print(out.stdout.strip())
print(out.stderr.strip())
sys.exit(out.returncode)
