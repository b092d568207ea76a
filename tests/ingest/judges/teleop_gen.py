"""Generates the teleop-like recording plan with OpenCV's JPEG encoder: 3 s of two cameras at
30 Hz (front: raw rgb8 64x48, wrist: JPEG 80x60) and joints at 500 Hz (7 arm + 2 finger joints).
The frame index is encoded in the pixels: front R = i % 256, G = i // 256, B = 200 exactly;
wrist R = 8 * (i % 32), G = 8 * (i // 32), B = 128 (JPEG, read back within +-4).
Header stamps are the sample times; log times are 2 ms later (recorder latency).
Writes PLAN.json (messages in file order, deliberately not sorted by time) for the writers."""
import base64
import json
import sys

import cv2
import numpy as np

T0 = 1700000000 * 10**9
DUR = 3.0
out = sys.argv[1]
msgs = []


def pos(t):  # joint positions at t seconds after T0: linear, so interpolation is exact
    return [0.1 * j + 0.5 * t for j in range(7)] + [0.01 + 0.001 * t, 0.02 + 0.001 * t]


block = []
for i in range(int(DUR * 30)):
    t = i / 30.0
    front = np.zeros((48, 64, 3), np.uint8)
    front[:] = (i % 256, i // 256, 200)
    msgs.append({"topic": "/cam_front/image_raw", "kind": "image", "stamp_ns": T0 + round(t * 1e9),
                 "width": 64, "height": 48, "rgb": base64.b64encode(front.tobytes()).decode()})
    wrist = np.zeros((60, 80, 3), np.uint8)
    wrist[:] = (128, 8 * (i // 32), 8 * (i % 32))  # BGR for OpenCV
    ok, jpg = cv2.imencode(".jpg", wrist, [cv2.IMWRITE_JPEG_QUALITY, 95])
    msgs.append({"topic": "/cam_wrist/image_raw/compressed", "kind": "jpeg",
                 "stamp_ns": T0 + round((t + 0.005) * 1e9),
                 "jpeg": base64.b64encode(jpg.tobytes()).decode()})
    # Joint messages of this camera period come after the frames: out of log-time order.
    for k in range(round(t * 500), round((t + 1 / 30.0) * 500)):
        tj = k / 500.0
        msgs.append({"topic": "/joint_states", "kind": "joints", "stamp_ns": T0 + round(tj * 1e9),
                     "name": ["j%d" % (j + 1) for j in range(7)] + ["finger_l", "finger_r"],
                     "position": pos(tj)})
for m in msgs:  # as strings: JSON readers in JavaScript hold only 53-bit integers
    m["log_ns"] = str(m["stamp_ns"] + 2000000)
    m["stamp_ns"] = str(m["stamp_ns"])
json.dump({"t0": str(T0), "messages": msgs}, open(out, "w"))
