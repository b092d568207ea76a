"""Writes the teleop CDR blobs as a rosbag2 sqlite3 bag split over two files (schema 3 tables,
metadata.yaml version 5), with Python's sqlite3 module.
Usage: teleop_db3.py BLOBS.json DIR [none|message|file|schema1]  (message: the blobs are zstd frames;
file: the .db3 files are zstd-compressed afterwards, listed as NAME.db3.zstd)"""
import json
import os
import sqlite3
import sys

blobs = json.load(open(sys.argv[1]))
d = sys.argv[2]
mode = sys.argv[3] if len(sys.argv) > 3 else "none"
os.makedirs(d, exist_ok=True)
half = len(blobs) // 2
names = ["teleop_0.db3", "teleop_1.db3"]
types = {}
for b in blobs:
    types.setdefault(b["topic"], b["type"])
for f, part in zip(names, (blobs[:half], blobs[half:])):
    path = os.path.join(d, f)
    if os.path.exists(path):
        os.remove(path)
    db = sqlite3.connect(path)
    if mode == "schema1":  # Dashing/Eloquent tables: no schema table, no QoS column
        db.executescript(
            "CREATE TABLE topics(id INTEGER PRIMARY KEY, name TEXT NOT NULL, type TEXT NOT NULL,"
            " serialization_format TEXT NOT NULL);"
            "CREATE TABLE messages(id INTEGER PRIMARY KEY, topic_id INTEGER NOT NULL,"
            " timestamp INTEGER NOT NULL, data BLOB NOT NULL);")
    else:
        db.executescript(
        "CREATE TABLE schema(schema_version INTEGER PRIMARY KEY, ros_distro TEXT NOT NULL);"
        "INSERT INTO schema VALUES (3, 'humble');"
        "CREATE TABLE metadata(id INTEGER PRIMARY KEY, metadata_version INTEGER NOT NULL, metadata TEXT NOT NULL);"
        "CREATE TABLE topics(id INTEGER PRIMARY KEY, name TEXT NOT NULL, type TEXT NOT NULL,"
        " serialization_format TEXT NOT NULL, offered_qos_profiles TEXT NOT NULL);"
        "CREATE TABLE messages(id INTEGER PRIMARY KEY, topic_id INTEGER NOT NULL,"
        " timestamp INTEGER NOT NULL, data BLOB NOT NULL);")
    ids = {}
    # Topic ids differ between the two files on purpose (reverse order in the second).
    order = sorted(types) if f == names[0] else sorted(types, reverse=True)
    for i, t in enumerate(order):
        ids[t] = i + 1
        if mode == "schema1":
            db.execute("INSERT INTO topics VALUES (?,?,?,?)", (i + 1, t, types[t], "cdr"))
        else:
            db.execute("INSERT INTO topics VALUES (?,?,?,?,?)", (i + 1, t, types[t], "cdr", ""))
    for b in part:
        db.execute("INSERT INTO messages(topic_id, timestamp, data) VALUES (?,?,?)",
                   (ids[b["topic"]], int(b["log_ns"]), bytes.fromhex(b["hex"])))
    db.commit()
    db.close()
with open(os.path.join(d, "metadata.yaml"), "w") as y:
    y.write("rosbag2_bagfile_information:\n  version: 5\n  storage_identifier: sqlite3\n"
            "  relative_file_paths:\n  - %s\n  - %s\n  message_count: %d\n"
            "  compression_format: %s\n  compression_mode: %s\n" %
            (names[0] + (".zstd" if mode == "file" else ""), names[1] + (".zstd" if mode == "file" else ""),
             len(blobs), "zstd" if mode in ("message", "file") else "''",
             mode.upper() if mode in ("message", "file") else "''"))
