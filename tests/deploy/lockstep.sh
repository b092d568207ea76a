#!/usr/bin/env bash
# d3p serve + d3p sim robot over DDS on loopback (Cyclone bound to lo, multicast off, a domain of
# their own), with a tiny untrained push_button bundle (docs/deploy.md):
#  1. lockstep reproduces `d3p sim eval` on the same seeds: the same results field by field and
#     the same executed actions (the traces); `d3p record` of the session holds the command
#     stream, decoded by @foxglove/rosmsg2-serialization, equal to the actions the robot ran,
#     and its episodes labelled from /d3p/episode_result;
#  2. clamps: --margin 0 --max-step keep every command inside the training band and the step;
#  3. the enable topic (a Bool written by @foxglove's writer, published by d3p replay-dds) holds
#     the commands back until true;
#  4. a stale observation (the robot killed) stops the commands; SIGTERM: exit 0, the report;
#  5. --dry-run logs the command and publishes none;
#  6. a bundle that does not fit: one `error:` line, no command;
#  7. async inference at --rate with a wall-clock robot: commands while the queries sample
#     (counters, no timing), JointTrajectory commands and the status topic decoded by
#     @foxglove, SIGTERM mid-episode: exit 0, the report.
# Usage: lockstep.sh D3P NPM_DIR WORK_DIR DOMAIN (npm: the ingest judges' @foxglove packages)
set -euo pipefail
src=$(cd "$(dirname "$0")" && pwd)
d3p=$(realpath "$1") dom=$4
NODE_PATH=$(realpath "$2")/node_modules; export NODE_PATH
# Cyclone on the loopback interface only, unicast discovery of 127.0.0.1, as tests/record
unset ROS_DOMAIN_ID
export CYCLONEDDS_URI='<General><Interfaces><NetworkInterface name="lo"/></Interfaces><AllowMulticast>false</AllowMulticast></General><Discovery><ParticipantIndex>auto</ParticipantIndex><MaxAutoParticipantIndex>20</MaxAutoParticipantIndex><Peers><Peer address="127.0.0.1"/></Peers></Discovery>'
work=$3
py=/usr/bin/python3
rm -rf "$work"; mkdir -p "$work"; cd "$work"
pids=()
cleanup() { local p; for p in "${pids[@]}"; do kill -KILL "$p" 2>/dev/null || :; done; }
trap cleanup EXIT
fail() {  # the reason, then the tail of every log
  echo "FAIL: $*"
  local f
  for f in *.err; do echo "--- $f"; tail -n 20 "$f"; done
  exit 1
}
serve=("$d3p" serve bundle --map robot.yaml --domain "$dom" --threads 1 --wait 30)
robot=("$d3p" sim robot --task push_button --image-size 32 --domain "$dom" --wait 30)

"$d3p" sim demos --task push_button -n 2 --seed 0 --image-size 32 -o demos.h5 > /dev/null
"$d3p" train --preset tiny --data demos.h5 --out run --steps 2 --batch-size 2 --set workers=1 \
  --set warmup_steps=1 > train.txt 2>&1 || { cat train.txt; exit 1; }
"$d3p" export run -o bundle > /dev/null
"${robot[@]}" --print-map > robot.yaml

echo "== 1. lockstep over DDS = d3p sim eval, episode for episode and action for action"
"$d3p" sim eval bundle --task push_button -n 2 --seed 1000 --threads 1 --json --trace eval_tr \
  > eval.json 2> eval.err
"$d3p" record -o rec.h5 --map robot.yaml --episode-topic /d3p/episode --episodes 2 --no-keys \
  --action-topic /d3p/command --stamps log --domain "$dom" --raw raw.mcap \
  --result-topic /d3p/episode_result > rec.out 2> rec.err &
pids+=($!); rp=$!
"${serve[@]}" --margin 1e6 --report serve1.json > serve1.out 2> serve1.err &
pids+=($!); sp=$!
# the recorder subscribes to the command topic once it sees serve's writer
for _ in $(seq 300); do grep -q "^subscribed /d3p/command" rec.err && break; sleep 0.1; done
"${robot[@]}" -n 2 --seed 1000 --subscribers 2 --json --trace robot_tr > robot.json 2> robot.err ||
  fail "sim robot exited $?"
kill -TERM "$sp"; wait "$sp" || fail "serve exited $? after SIGTERM"
wait "$rp" || fail "record exited $?"
node "$src/../ingest/judges/read_ros2.cjs" mcap raw.mcap > raw.jsonl
# the recorder labels each episode from /d3p/episode_result (untrained: both failed)
"$d3p" info rec.h5 | grep -q "success *0 succeeded, 2 failed, 0 unknown" ||
  fail "the recorded episodes are not labelled failed: $("$d3p" info rec.h5 | grep success)"
$py - <<'PY'
import glob, json
e, r = json.load(open("eval.json")), json.load(open("robot.json"))
assert r["runs"] == e["runs"], (r["runs"], e["runs"])
assert [r[k] for k in ("task", "init", "episodes", "successes", "image_size")] == \
       [e[k] for k in ("task", "init", "episodes", "successes", "image_size")], (r, e)
acts = []
for f in sorted(glob.glob("eval_tr/*.json")):
    a = [s["action"] for s in json.load(open(f))["trace"]]
    b = [s["action"] for s in json.load(open(f.replace("eval_tr", "robot_tr")))["trace"]]
    assert a == b, f + ": the executed actions differ"
    acts += b
s = json.load(open("serve1.json"))
assert s["published"] == len(acts) and s["episodes"] == 2 and s["clamped"] == 0, s
assert s["latency_ms"]["p99"] >= s["latency_ms"]["p50"] > 0, s
cmds = [json.loads(l)["decoded"]["data"] for l in open("raw.jsonl") if '"/d3p/command"' in l]
assert cmds == acts, ("the command stream (@foxglove) differs", len(cmds), len(acts))
print(f"lockstep: {len(acts)} actions identical to sim eval, {e['successes']}/{e['episodes']} "
      f"successes both; @foxglove decodes the {len(cmds)} commands; latency p50 "
      f"{s['latency_ms']['p50']:.2f} ms p99 {s['latency_ms']['p99']:.1f} ms")
PY

echo "== 2. clamps: the training band (--margin 0) and --max-step"
"${serve[@]}" --margin 0 --max-step 0.05 --report serve2.json > serve2.out 2> serve2.err &
pids+=($!); sp=$!
"${robot[@]}" -n 1 --seed 1000 --trace clamp_tr > /dev/null 2> robot2.err || fail "sim robot exited $?"
kill -TERM "$sp"; wait "$sp" || fail "serve exited $?"
$py - <<'PY'
import json
b = json.load(open("bundle/bundle.json"))["normalization"]["action"]
acts = [s["action"] for s in json.load(open("clamp_tr/episode0_seed1000.json"))["trace"]]
eps = 1e-5
for t, a in enumerate(acts):
    for d, v in enumerate(a):
        c, r = b["center"][d], b["range"][d]
        assert c - r / 2 - eps <= v <= c + r / 2 + eps, (t, d, v, c, r)
        if t: assert abs(v - acts[t - 1][d]) <= 0.05 + eps, (t, d, v, acts[t - 1][d])
s = json.load(open("serve2.json"))
assert s["clamped"] > 0 and s["published"] == len(acts), s
print(f"clamps: {s['clamped']} values clamped, every command in the band and within 0.05 per tick")
PY

echo "== 3. the enable topic holds the commands back until true"
node "$src/enable_mcap.cjs" enable.mcap /d3p/enable
"${serve[@]}" --enable-topic /d3p/enable --max-age 60 --margin 1e6 --report serve3.json > serve3.out 2> serve3.err &
pids+=($!); sp=$!
"${robot[@]}" -n 1 --seed 1000 --trace enable_tr > /dev/null 2> robot3.err &
pids+=($!); bp=$!
# the first observation reaches serve before the enable does (a loaded machine starts slowly)
for _ in $(seq 300); do grep -q "controller matched" robot3.err && break; sleep 0.1; done
sleep 2
kill -0 "$bp" 2>/dev/null || fail "the robot finished while the commands were disabled"
"$d3p" replay-dds enable.mcap --domain "$dom" --wait 20 > replay.out 2> replay.err
wait "$bp" || fail "sim robot exited $?"
kill -TERM "$sp"; wait "$sp" || fail "serve exited $?"
cmp <($py -c 'import json,sys; print([s["action"] for s in json.load(open(sys.argv[1]))["trace"]])' enable_tr/episode0_seed1000.json) \
    <($py -c 'import json,sys; print([s["action"] for s in json.load(open(sys.argv[1]))["trace"]])' robot_tr/episode0_seed1000.json) ||
  fail "enabled late, the episode differs from the lockstep one"
$py -c 'import json; s = json.load(open("serve3.json")); assert s["disabled"] == 1 and s["published"] > 0, s'
grep -q "commands disabled until true on /d3p/enable" serve3.err || fail "no disabled line"

echo "== 4. a stale observation stops the commands; SIGTERM exits 0 with the report"
"${serve[@]}" --rate 20 --max-age 0.3 --margin 1e6 --report serve4.json > serve4.out 2> serve4.err &
pids+=($!); sp=$!
"${robot[@]}" -n 1 --seed 1000 > /dev/null 2> robot4.err &
pids+=($!); bp=$!
for _ in $(seq 300); do grep -q "controller matched" robot4.err && break; sleep 0.1; done
sleep 2
kill -9 "$bp"; wait "$bp" 2>/dev/null || true
sleep 1
kill -TERM "$sp"; wait "$sp" || fail "serve exited $? after SIGTERM"
grep -q "s old (--max-age 0.3.*): commands stopped" serve4.err || fail "no stale line"
$py -c 'import json; s = json.load(open("serve4.json")); assert s["stale"] > 0 and s["published"] > 0, s'

echo "== 5. --dry-run computes and logs, publishes nothing"
"${serve[@]}" --dry-run --report serve8.json > serve8.out 2> serve8.err &
pids+=($!); sp=$!
if "${robot[@]}" -n 1 --command-timeout 3 > /dev/null 2> robot8.err; then
  fail "the robot got a command from a dry run"
fi
kill -TERM "$sp"; wait "$sp" || fail "serve exited $?"
grep -q "^dry run: tick 1: " serve8.err || fail "no dry-run line"
$py -c 'import json; s = json.load(open("serve8.json")); assert s["published"] == 0 and s["ticks"] == 1, s'

echo "== 6. a bundle that does not fit the topics: one error line, no command"
expect_error() {  # NAME PATTERN: serveN.err has exactly one error line, matching
  [ "$(grep -c '^error:' "$1")" = 1 ] || fail "$1: not one error line"
  grep -q "^error: .*$2" "$1" || fail "$1: error does not say '$2'"
}
"$d3p" sim robot --task push_button --image-size 48 --domain "$dom" --wait 30 -n 1 --command-timeout 4 > /dev/null 2> robot5.err &
pids+=($!); bp=$!
if "${serve[@]}" --report serve5.json > serve5.out 2> serve5.err; then fail "serve took 48 px images"; fi
expect_error serve5.err "images are 48x48; bundle was trained on 32x32"
if wait "$bp"; then fail "the robot got a command from a bundle that does not fit"; fi
grep -q "no command on /d3p/command" robot5.err || fail "robot5: $(tail -1 robot5.err)"
[ ! -e serve5.json ] || fail "a report after an error"
sed 's#^joints: .*#joints: /camera/front/image_raw#' robot.yaml > wrong_type.yaml
"${robot[@]}" -n 1 > /dev/null 2> robot6.err &
pids+=($!); bp=$!
if "$d3p" serve bundle --map wrong_type.yaml --domain "$dom" --wait 15 > serve6.out 2> serve6.err; then
  fail "serve took an Image topic as joints"
fi
expect_error serve6.err "topic /camera/front/image_raw is published as sensor_msgs/msg/Image; serve takes sensor_msgs/msg/JointState"
kill -9 "$bp" 2>/dev/null || true
wait "$bp" 2>/dev/null || true
grep -v "wrist" robot.yaml > no_wrist.yaml
if "$d3p" serve bundle --map no_wrist.yaml --domain "$dom" > serve7.out 2> serve7.err; then
  fail "serve ran without the wrist camera"
fi
expect_error serve7.err "bundle needs camera 'wrist', which no_wrist.yaml does not map"
echo "== 7. async: commands at --rate from the aggregated plan while the queries sample;"
echo "   joint_trajectory decoded by @foxglove; the status topic; SIGTERM mid-episode"
# a recorder of the status topic (its episode topic: every message goes to the raw MCAP)
"$d3p" record -o status.h5 --map robot.yaml --episode-topic /d3p/status --no-keys \
  --domain "$dom" --raw status.mcap > rec8.out 2> rec8.err &
pids+=($!); qp=$!
"$d3p" record -o rec7.h5 --map robot.yaml --episode-topic /d3p/episode --episodes 1 --no-keys \
  --action-topic /d3p/command --stamps log --domain "$dom" --raw raw7.mcap > rec7.out 2> rec7.err &
pids+=($!); rp=$!
"${serve[@]}" --rate 20 --inference async --command-type joint_trajectory --margin 1e6 \
  --report serve9.json > serve9.out 2> serve9.err &
pids+=($!); sp=$!
for _ in $(seq 300); do grep -q "^subscribed /d3p/command" rec7.err && break; sleep 0.1; done
"${robot[@]}" -n 2 --seed 1000 --clock wall --rate 20 --command-type joint_trajectory \
  --subscribers 2 > /dev/null 2> robot9.err &
pids+=($!); bp=$!
wait "$rp" || fail "record exited $?"  # the first episode is over, the second runs
sleep 1
kill -TERM "$sp"; wait "$sp" || fail "serve exited $? after SIGTERM in async mode"
kill -INT "$qp"; wait "$qp" || :
kill -9 "$bp" 2>/dev/null || :
wait "$bp" 2>/dev/null || :
node "$src/../ingest/judges/read_ros2.cjs" mcap raw7.mcap > raw7.jsonl
node "$src/strings_mcap.cjs" status.mcap /d3p/status > status.jsonl
$py - <<'PY'
import json
s = json.load(open("serve9.json"))
assert s["inference"] == "async" and s["episodes"] == 2 and s["queries"] >= 2, s
# every command is a tick of the plan, on time or late; the query's own tick always goes out
# from the previous plan while that query samples (async never waits): late >= 1
assert s["on_time"] + s["late"] == s["ticks"] == s["published"] > 0 and s["late"] >= 1, s
assert s["latency_ms"]["p99"] >= s["latency_ms"]["p50"] > 0, s
names = json.load(open("bundle/bundle.json"))["action"]["names"]
cmds = [json.loads(l)["decoded"] for l in open("raw7.jsonl") if '"/d3p/command"' in l]
assert 0 < len(cmds) <= s["published"], (len(cmds), s)
for c in cmds:
    assert c["joint_names"] == names and len(c["points"]) == 1, c
    p = c["points"][0]
    assert len(p["positions"]) == len(names) and p["time_from_start_ns"] == "50000000", p
status = [json.loads(l) for l in open("status.jsonl")]
assert status and all(t["inference"] == "async" for t in status), status
keys = ("queries", "on_time", "late", "skipped", "latency_ms", "clamped")
assert all(k in t for t in status for k in keys), status[-1]
assert status[-1]["published"] <= s["published"], (status[-1], s)
print(f"async: {s['queries']} queries, {s['published']} commands ({s['on_time']} on time, "
      f"{s['late']} late, {s['skipped']} skipped); @foxglove decodes {len(cmds)} "
      f"JointTrajectory commands and {len(status)} status messages")
PY
echo "deploy lockstep: ok"
