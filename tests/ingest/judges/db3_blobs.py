"""Judge helper: extracts every message of a rosbag2 .db3 with Python's sqlite3 module as JSON
([{topic, type, log_time_ns, hex}]) for read_ros2.cjs to decode."""
import json
import sqlite3
import sys

db = sqlite3.connect("file:%s?immutable=1" % sys.argv[1], uri=True)
rows = db.execute("SELECT t.name, t.type, m.timestamp, m.data FROM messages m "
                  "JOIN topics t ON t.id = m.topic_id ORDER BY m.timestamp, m.id")
json.dump([{"topic": n, "type": ty, "log_time_ns": str(ts), "hex": bytes(d).hex()}
           for n, ty, ts, d in rows], sys.stdout)
