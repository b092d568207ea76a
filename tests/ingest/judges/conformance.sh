#!/usr/bin/env bash
# Conformance against recordings written by others and readers that are not ours.
# Usage: conformance.sh DUMP_TOOL TEST_SOURCE_DIR NPM_DIR WORK_DIR
set -euo pipefail
dump=$1 src=$2 npm=$3 work=$4
data=$src/data
judges=$src/judges
py=/usr/bin/python3
mkdir -p "$work"
export NODE_PATH=$npm/node_modules

# ROS 2 MCAP files: @mcap/core + rosmsg2-serialization.
for f in rosbags-rs/test_bag_mcap/test_bag_mcap.mcap rosbag2/talker_mcap/talker.mcap; do
  name=$(basename "$f" .mcap)
  "$dump" "$data/$f" > "$work/$name.ours"
  node "$judges/read_ros2.cjs" mcap "$data/$f" > "$work/$name.ref"
  $py "$judges/compare.py" "$work/$name.ours" "$work/$name.ref" "$f"
done
# rosbag2 .db3 files: Python sqlite3 extracts the blobs, rosmsg2-serialization decodes them.
for f in rosbags-rs/test_bag_sqlite3/test_bag_sqlite3.db3 rosbag2/talker_sqlite3/talker.db3; do
  name=$(basename "$f" .db3)
  "$dump" "$data/$f" > "$work/$name.ours"
  $py "$judges/db3_blobs.py" "$data/$f" > "$work/$name.json"
  node "$judges/read_ros2.cjs" blobs "$work/$name.json" > "$work/$name.ref"
  $py "$judges/compare.py" "$work/$name.ours" "$work/$name.ref" "$f"
done
# ROS 1 bags: python3-rosbag.
for f in rosbag.js/example-bz2.bag rosbag.js/example-lz4.bag; do
  name=$(basename "$f" .bag)
  "$dump" "$data/$f" > "$work/$name.ours"
  $py "$judges/read_ros1.py" "$data/$f" > "$work/$name.ref"
  $py "$judges/compare.py" "$work/$name.ours" "$work/$name.ref" "$f"
done
echo "conformance: all recordings agree"
