#!/usr/bin/env bash
# The start-up split (tools/main.cc, docs/architecture.md "Start-up"): `d3p` runs the dataset
# commands without loading LibTorch, MuJoCo, OSMesa, FFmpeg or OpenCV and hands every other
# command to d3p-io / d3p-all; what a user sees (stdout, stderr, exit code) is what d3p-all,
# which holds every command, prints for the same command line.
#   startup_test.sh BUILD/bin/d3p BUILD
set -uo pipefail
d3p=$1 build=$2
bin=$(dirname "$d3p")
all="$bin/d3p-all" io="$bin/d3p-io"
work="$build/test-work/startup"
rm -rf "$work" && mkdir -p "$work" && cd "$work" || exit 1
pass=0 fail=0
ok() { pass=$((pass + 1)); }
bad() { fail=$((fail + 1)); echo "FAILED: $*"; }

needed() { readelf -d "$1" | sed -n 's/.*Shared library: \[\(.*\)\]/\1/p'; }
if needed "$d3p" | grep -E 'torch|c10|mujoco|OSMesa|GL|avcodec|avformat|opencv|ddsc|httplib'; then
  bad "d3p links a heavy library (above)"
else ok; fi
if needed "$io" | grep -E 'torch|c10|mujoco|OSMesa'; then bad "d3p-io links LibTorch/MuJoCo (above)"; else ok; fi
needed "$all" | grep -q torch && ok || bad "d3p-all does not link LibTorch"

# same CMD...: `d3p CMD` and `d3p-all CMD` print the same bytes and exit alike.
same() {
  "$d3p" "$@" >a.out 2>a.err; local ra=$?
  "$all" "$@" >b.out 2>b.err; local rb=$?
  # CLI11 names the program by argv[0], which differs: compare with it replaced.
  sed -i "s#$all#D3P#g" b.out b.err; sed -i "s#$d3p#D3P#g" a.out a.err
  # lint's own timing is the one field that may differ between two runs
  sed -i '/"seconds":/d; /"frames_per_s":/d' a.out b.out
  if [ $ra -eq $rb ] && cmp -s a.out b.out && cmp -s a.err b.err; then ok
  else bad "d3p $* differs from d3p-all (rc $ra vs $rb)"; diff a.out b.out | head -5; diff a.err b.err | head -5; fi
}
"$d3p" synth -o s.h5 --episodes 3 --image-size 32 --seed 2 >/dev/null || bad "synth"
same --version
same info s.h5
same info s.h5 --json
same info --help
same stats s.h5 --json
same validate s.h5
same lint s.h5 --json
same lint --help
same filter --help
same info missing.h5
same info s.h5 --no-such-flag
same topics --help
same ingest --help
same train --help
same sim --help
same --help
same no-such-command
same
cp s.h5 t.h5 && "$d3p" split t.h5 --val 0.34 --seed 1 >/dev/null && cp s.h5 u.h5 &&
  "$all" split u.h5 --val 0.34 --seed 1 >/dev/null && cmp -s t.h5 u.h5 && ok || bad "split bytes differ"
"$d3p" synth -o v.h5 --episodes 3 --image-size 32 --seed 2 >/dev/null && cmp -s s.h5 v.h5 && ok ||
  bad "synth bytes differ between runs"

# A command's process is the one exec'd: the pid the caller waits on runs the command, and a
# signal sent to it reaches the command (d3p view stops on SIGTERM with exit 0).
"$d3p" view s.h5 --port 0 >view.out 2>view.err &
pid=$!
for _ in $(seq 50); do grep -q 'http://' view.out view.err 2>/dev/null && break; sleep 0.1; done
comm=$(cat /proc/$pid/comm 2>/dev/null)
[ "$comm" = "d3p-io" ] && ok || bad "d3p view runs as '$comm', not d3p-io"
kill -TERM $pid; wait $pid; rc=$?
[ $rc -eq 0 ] && ok || bad "d3p view after SIGTERM exit $rc: $(cat view.err)"

# A d3p without its siblings says which file is missing, in one line, exit 1.
mkdir -p lone && cp "$d3p" lone/d3p
lone/d3p train --help >lone.out 2>lone.err; rc=$?
if [ $rc -eq 1 ] && [ "$(wc -l <lone.err)" -eq 1 ] && grep -q '^error: cannot start .*lone/d3p-all' lone.err; then ok
else bad "lone d3p: rc $rc, $(cat lone.err)"; fi
lone/d3p info s.h5 >/dev/null && ok || bad "lone d3p cannot run info"

echo "startup: $pass passed, $fail failed"
[ $fail -eq 0 ]
