"""Writes the teleop plan as a ROS 1 bag with Debian's python3-rosbag (message classes made by
genpy from the .msg text). Usage: teleop_ros1.py PLAN.json OUT.bag none|bz2|lz4"""
import base64
import json
import sys

import genpy.dynamic
import rosbag
import rospy

SEP = "\n" + "=" * 80 + "\nMSG: std_msgs/Header\nuint32 seq\ntime stamp\nstring frame_id\n"
DEFS = {
    "image": ("sensor_msgs/Image", "std_msgs/Header header\nuint32 height\nuint32 width\n"
              "string encoding\nuint8 is_bigendian\nuint32 step\nuint8[] data\n" + SEP),
    "jpeg": ("sensor_msgs/CompressedImage", "std_msgs/Header header\nstring format\nuint8[] data\n" + SEP),
    "joints": ("sensor_msgs/JointState", "std_msgs/Header header\nstring[] name\nfloat64[] position\n"
               "float64[] velocity\nfloat64[] effort\n" + SEP),
}
cls = {k: genpy.dynamic.generate_dynamic(t, text)[t] for k, (t, text) in DEFS.items()}
plan = json.load(open(sys.argv[1]))
with rosbag.Bag(sys.argv[2], "w", compression=sys.argv[3], chunk_threshold=64 * 1024) as bag:
    for m in plan["messages"]:
        m["stamp_ns"], m["log_ns"] = int(m["stamp_ns"]), int(m["log_ns"])
        msg = cls[m["kind"]]()
        msg.header.stamp = rospy.Time(m["stamp_ns"] // 10**9, m["stamp_ns"] % 10**9)
        msg.header.frame_id = "f"
        if m["kind"] == "image":
            msg.height, msg.width, msg.encoding, msg.step = m["height"], m["width"], "rgb8", m["width"] * 3
            msg.data = base64.b64decode(m["rgb"])
        elif m["kind"] == "jpeg":
            msg.format = "jpeg"
            msg.data = base64.b64decode(m["jpeg"])
        else:
            msg.name, msg.position = m["name"], m["position"]
        bag.write(m["topic"], msg, rospy.Time(m["log_ns"] // 10**9, m["log_ns"] % 10**9))
