#!/usr/bin/env bash
# End-to-end: a teleop-like recording written by independent writers as MCAP (zstd and lz4
# chunks, @mcap/core), a split .db3 bag (Python sqlite3) and ROS 1 bags (python3-rosbag, lz4 and
# bz2); d3p ingest turns each into a dataset that h5py checks frame by frame.
# Usage: teleop.sh D3P TEST_SOURCE_DIR NPM_DIR WORK_DIR HDF5_PLUGIN_DIR
set -euo pipefail
abs() { (cd "$(dirname "$1")" && echo "$PWD/$(basename "$1")"); }
d3p=$(abs "$1") src=$(abs "$2") npm=$(abs "$3") work=$4
export HDF5_PLUGIN_PATH=$(abs "$5")
export NODE_PATH=$npm/node_modules
j=$src/judges
py=/usr/bin/python3
rm -rf "$work"; mkdir -p "$work"; cd "$work"

$py "$j/teleop_gen.py" plan.json
node "$j/teleop_ros2.cjs" plan.json teleop_zstd.mcap zstd blobs.json
node "$j/teleop_ros2.cjs" plan.json teleop_lz4.mcap lz4
$py "$j/teleop_db3.py" blobs.json teleop_db3
node "$j/zstd_tool.cjs" blobs blobs.json blobs_zstd.json
$py "$j/teleop_db3.py" blobs_zstd.json teleop_db3_msgzstd message
$py "$j/teleop_db3.py" blobs.json teleop_db3_filezstd file
$py "$j/teleop_db3.py" blobs.json teleop_db3_schema1 schema1
for f in teleop_db3_filezstd/*.db3; do node "$j/zstd_tool.cjs" file "$f" "$f.zstd" && rm "$f"; done
$py "$j/teleop_ros1.py" plan.json teleop_lz4.bag lz4
$py "$j/teleop_ros1.py" plan.json teleop_bz2.bag bz2

map=(--camera front=/cam_front/image_raw --camera wrist=/cam_wrist/image_raw/compressed
     --joints /joint_states --gripper-joints finger_l,finger_r --rate 10 --image-size 32)
for rec in teleop_zstd.mcap teleop_lz4.mcap teleop_db3 teleop_db3_msgzstd teleop_db3_filezstd teleop_db3_schema1 \
           teleop_lz4.bag teleop_bz2.bag; do
  "$d3p" ingest "$rec" -o "$rec.h5" "${map[@]}" --report "$rec.report.json"
  $py "$j/check_teleop.py" "$rec.h5" plan.json 1 "$rec.report.json"
done

# d3p topics on each container.
for rec in teleop_zstd.mcap teleop_db3 teleop_bz2.bag; do
  "$d3p" topics "$rec" --json > topics.json
  $py - "$rec" <<'PY'
import json, sys
t = {x["name"]: x for x in json.load(open("topics.json"))["topics"]}
assert t["/joint_states"]["message_count"] == 1500, t
assert t["/cam_front/image_raw"]["message_count"] == 90, t
assert abs(t["/joint_states"]["rate_hz"] - 500) < 1, t
assert t["/cam_wrist/image_raw/compressed"]["type"].endswith("CompressedImage"), t
print(sys.argv[1] + ": d3p topics agrees with the plan")
PY
done

# Many recordings: input order, same bytes for any --jobs, a map file equal to the flags.
all=(teleop_zstd.mcap teleop_db3 teleop_lz4.bag)
"$d3p" ingest "${all[@]}" -o all_j1.h5 "${map[@]}" --jobs 1
"$d3p" ingest "${all[@]}" -o all_j3.h5 "${map[@]}" --jobs 3
cmp all_j1.h5 all_j3.h5
$py "$j/check_teleop.py" all_j1.h5 plan.json 3
cat > map.yaml <<'YAML'
cameras:
  front: /cam_front/image_raw
  wrist: /cam_wrist/image_raw/compressed
joints: /joint_states
gripper_joints: [finger_l, finger_r]
rate: 10
image_size: 32
YAML
"$d3p" ingest "${all[@]}" -o all_map.h5 --map map.yaml --jobs 2
cmp all_j1.h5 all_map.h5
$py - <<'PY'
import h5py, json
with h5py.File("all_j1.h5", "r") as f:
    src = [s.decode() if isinstance(s, bytes) else s for s in f["/episodes/source"][:]]
    assert src == ["teleop_zstd.mcap", "teleop_db3", "teleop_lz4.bag"], src
    p = f["/meta/provenance"][0]
    prov = json.loads(p.decode() if isinstance(p, bytes) else p)
    assert [i["path"] for i in prov["inputs"]] == ["teleop_zstd.mcap", "teleop_db3", "teleop_lz4.bag"], prov
    assert all(len(i["sha256"]) == 64 and i["bytes"] > 0 for i in prov["inputs"]), prov
print("episodes in input order with provenance")
PY

# A bad recording is skipped (and reported), or fails the run under --strict with no output.
printf '\x89MCAP0\r\n\x05garbage' > bad.mcap
"$d3p" ingest teleop_zstd.mcap bad.mcap -o skip.h5 "${map[@]}" 2> skip.err
grep -q "bad.mcap" skip.err
$py "$j/check_teleop.py" skip.h5 plan.json 1
if "$d3p" ingest teleop_zstd.mcap bad.mcap -o strict.h5 "${map[@]}" --strict 2> strict.err; then
  echo "--strict accepted a bad recording"; exit 1
fi
grep -q "^error: .*bad.mcap" strict.err
test ! -e strict.h5 && test ! -e strict.h5.partial
echo "teleop: all checks passed"
