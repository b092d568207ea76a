"""Judge: reads a ROS 1 bag with Debian's python3-rosbag and prints one JSON line per message
(topic, type, log time, sha256 of the raw bytes; decoded fields for JointState / Image /
CompressedImage / Float64MultiArray via genpy's dynamic message classes)."""
import hashlib
import json
import sys

import rosbag

KNOWN = {"sensor_msgs/Image", "sensor_msgs/CompressedImage", "sensor_msgs/JointState",
         "std_msgs/Float64MultiArray"}


def stamp(h):
    return str(h.stamp.secs * 1000000000 + h.stamp.nsecs)


def decoded(t, m):
    if t == "sensor_msgs/Image":
        d = bytes(m.data)
        return {"stamp_ns": stamp(m.header), "height": m.height, "width": m.width,
                "encoding": m.encoding, "is_bigendian": int(m.is_bigendian), "step": m.step,
                "data_len": len(d), "data_sha256": hashlib.sha256(d).hexdigest()}
    if t == "sensor_msgs/CompressedImage":
        d = bytes(m.data)
        return {"stamp_ns": stamp(m.header), "format": m.format, "data_len": len(d),
                "data_sha256": hashlib.sha256(d).hexdigest()}
    if t == "sensor_msgs/JointState":
        return {"stamp_ns": stamp(m.header), "name": list(m.name), "position": list(m.position),
                "velocity": list(m.velocity), "effort": list(m.effort)}
    return {"data": list(m.data)}


with rosbag.Bag(sys.argv[1]) as bag:
    for topic, raw, t in bag.read_messages(raw=True):
        datatype, data, md5, pos, pytype = raw
        line = {"topic": topic, "type": datatype, "log_time_ns": str(t.to_nsec()),
                "sha256": hashlib.sha256(data).hexdigest(), "size": len(data)}
        if datatype in KNOWN:
            msg = pytype()
            msg.deserialize(data)
            line["decoded"] = decoded(datatype, msg)
        print(json.dumps(line))
