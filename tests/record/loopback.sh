#!/usr/bin/env bash
# End-to-end over DDS on loopback: `d3p replay-dds` and `d3p record` as two processes, Cyclone
# bound to lo with multicast off (peer 127.0.0.1) on a domain of their own. The teleop recording
# and a control recording are written by independent writers (@mcap/core +
# @foxglove/rosmsg2-serialization); h5py and @mcap/core judge what d3p wrote.
# Usage: loopback.sh D3P TEST_SOURCE_DIR NPM_DIR WORK_DIR HDF5_PLUGIN_DIR DOMAIN
set -euo pipefail
abs() { (cd "$(dirname "$1")" && echo "$PWD/$(basename "$1")"); }
d3p=$(abs "$1") src=$(abs "$2") npm=$(abs "$3") work=$4 dom=$6
export HDF5_PLUGIN_PATH=$(abs "$5")
export NODE_PATH=$npm/node_modules
export CYCLONEDDS_URI='<General><Interfaces><NetworkInterface name="lo"/></Interfaces><AllowMulticast>false</AllowMulticast></General><Discovery><ParticipantIndex>auto</ParticipantIndex><MaxAutoParticipantIndex>20</MaxAutoParticipantIndex><Peers><Peer address="127.0.0.1"/></Peers></Discovery>'
unset ROS_DOMAIN_ID
j=$src/../ingest/judges
py=/usr/bin/python3
rm -rf "$work"; mkdir -p "$work"; cd "$work"
pids=()
cleanup() { for p in "${pids[@]}"; do kill -9 "$p" 2>/dev/null || true; done; }
trap cleanup EXIT
fail() { echo "FAIL: $*"; for f in *.err; do echo "--- $f"; tail -20 "$f"; done; exit 1; }

$py "$j/teleop_gen.py" plan.json
node "$j/teleop_ros2.cjs" plan.json teleop.mcap zstd
node "$src/control_gen.cjs" plan.json control.mcap
map=(--camera front=/cam_front/image_raw --camera wrist=/cam_wrist/image_raw/compressed
     --joints /joint_states --gripper-joints finger_l,finger_r --rate 10 --image-size 32)
"$d3p" ingest teleop.mcap -o ref.h5 "${map[@]}"

echo "== 1. record (--duration, --raw) of a replay equals d3p ingest of the recording"
"$d3p" record -o rec.h5 "${map[@]}" --domain "$dom" --duration 8 --wait-topics 20 --no-keys \
  --raw raw.mcap --report rec1.json > rec1.out 2> rec1.err &
pids+=($!); rp=$!
"$d3p" replay-dds teleop.mcap --domain "$dom" --wait 20 --json > replay1.json 2> replay1.err
wait "$rp" || fail "record exited $?"
$py "$src/same_dataset.py" rec.h5 ref.h5 || fail "recorded dataset differs from d3p ingest"
$py "$j/check_teleop.py" rec.h5 plan.json 1 || fail "check_teleop"
"$d3p" ingest raw.mcap -o raw.h5 "${map[@]}"
$py "$src/same_dataset.py" rec.h5 raw.h5 || fail "raw MCAP does not ingest to the same dataset"
node "$src/read_mcap.cjs" raw.mcap > counts.json
$py - <<'PY'
import json
c = json.load(open("counts.json")); r = json.load(open("rec1.json")); p = json.load(open("replay1.json"))
want = {"/cam_front/image_raw": 90, "/cam_wrist/image_raw/compressed": 90, "/joint_states": 1500}
assert c == want, ("@mcap/core counts", c)
assert p["published"] == 1680 and p["malformed"] == 0, p
t = {x["topic"]: x for x in r["topics"]}
assert all(t[k]["recorded"] == v and t[k]["reliability"] == "reliable" for k, v in want.items()), t
assert r["episodes"][0]["dataset_episode"] == 0 and r["episodes"][0]["frames"] == 30, r["episodes"]
print("raw.mcap: @mcap/core reads", c)
PY

echo "== 2. SIGKILL mid-episode loses only that episode"
"$d3p" record -o rec.h5 "${map[@]}" --domain "$dom" --no-keys > rec2.out 2> rec2.err &
pids+=($!); rp=$!
"$d3p" replay-dds teleop.mcap --domain "$dom" --wait 20 --loop > replay2.out 2> replay2.err &
pids+=($!); pp=$!
for _ in $(seq 100); do grep -q "^subscribed /joint_states" rec2.err && break; sleep 0.1; done
sleep 1.5
kill -9 "$rp"; wait "$rp" 2>/dev/null || true
kill -INT "$pp"; wait "$pp" || true
"$d3p" validate rec.h5 > /dev/null || fail "rec.h5 invalid after SIGKILL"
$py "$src/same_dataset.py" rec.h5 ref.h5 || fail "SIGKILL changed the earlier episodes"
spool=$(ls rec.h5.rec-*.mcap.partial | head -1)
"$d3p" ingest "$spool" -o spool.h5 "${map[@]}" 2> spool.err || fail "the killed episode's spool is unreadable"
grep -Eq "Footer|truncated" spool.err || fail "ingest of the spool gave no truncation warning"
rm -f rec.h5.rec-*.mcap.partial

echo "== 3. SIGINT ends the episode cleanly: it is written (appended); the map file of d3p ingest"
cat > map.yaml <<'YAML'
cameras:
  front: /cam_front/image_raw
  wrist: /cam_wrist/image_raw/compressed
joints: /joint_states
gripper_joints: [finger_l, finger_r]
rate: 10
image_size: 32
YAML
"$d3p" record -o rec.h5 --map map.yaml --domain "$dom" --no-keys --wait-topics 20 > rec3.out 2> rec3.err &
pids+=($!); rp=$!
"$d3p" replay-dds teleop.mcap --domain "$dom" --wait 20 > replay3.out 2> replay3.err
kill -INT "$rp"; wait "$rp" || fail "record after SIGINT exited $?"
$py "$j/check_teleop.py" rec.h5 plan.json 2 || fail "appended episode"

echo "== 4. --episode-topic start/stop; a malformed image is reported and recording goes on"
"$d3p" record -o ctl.h5 "${map[@]}" --domain "$dom" --episode-topic /episode --episodes 1 \
  --report rec4.json > rec4.out 2> rec4.err &
pids+=($!); rp=$!
"$d3p" replay-dds control.mcap --domain "$dom" --wait 20 --topic /episode --topic /cam_front/image_raw \
  > replay4a.out 2> replay4a.err &
pids+=($!); pa=$!
"$d3p" replay-dds teleop.mcap --domain "$dom" --wait 20 > replay4b.out 2> replay4b.err
wait "$pa"; wait "$rp" || fail "record with --episode-topic exited $?"
$py - <<'PY'
import json, h5py
r = json.load(open("rec4.json"))
with h5py.File("ctl.h5", "r") as f:
    n = f["/episodes/length"][:]
assert len(n) == 1 and 3 <= n[0] <= 24, n  # about 0.6 .. 2.2 s of a 3 s replay at 10 Hz
msgs = [i["message"] for i in r["issues"] if i["where"] == "/cam_front/image_raw"]
assert any("skipped" in m for m in msgs), r["issues"]
print("ctl.h5: one episode of %d frames between start and stop; malformed image reported: %s" % (n[0], msgs[0][:90]))
PY

echo "== 5. a mapped topic published with an unsupported type is reported, recording goes on"
"$d3p" record -o bad.h5 "${map[@]}" --camera extra=/chatter --domain "$dom" --duration 3 --no-keys \
  > rec5.out 2> rec5.err &
pids+=($!); rp=$!
"$d3p" replay-dds control.mcap --domain "$dom" --wait 2 --topic /chatter > replay5.out 2> replay5.err || true
st=0; wait "$rp" || st=$?
[ "$st" = 1 ] || fail "record with an unusable camera topic exited $st (expected 1: nothing written)"
grep -q "offers type 'std_msgs::msg::dds_::String_', which the camera extra topic cannot take" rec5.err \
  || fail "unknown type not reported"
grep -q "episode 0 stopped" rec5.err || fail "recording did not go on"
grep -qE "^error: bad.h5: none of the [0-9]+ recorded episodes was written: " rec5.err \
  || fail "exit 1 without an error: line"
[ ! -e bad.h5 ] || fail "bad.h5 written"
echo "== 6. keys on a terminal: space starts, Enter stops, q quits"
$py "$src/keys.py" "$d3p" "$dom" keys.h5 teleop.mcap "${map[@]}" || fail "keys"
$py "$src/same_dataset.py" keys.h5 ref.h5 || fail "key-controlled episode differs from d3p ingest"
echo "record loopback: all checks passed"
