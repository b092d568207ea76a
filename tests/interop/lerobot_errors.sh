#!/usr/bin/env bash
# Damaged LeRobot inputs and refused conversions: exactly one `error:` line on stderr, exit 1,
# and no output file (nor a .partial); --overwrite; SIGINT during a conversion (exit 130, the
# old folder kept, no partial).
# Usage: lerobot_errors.sh D3P BUILD_DIR TEST_SOURCE_DIR NPM_DIR
set -uo pipefail
d3p=$1 build=$2 src=$3 npm=$4
export NODE_PATH=$npm/node_modules
py=/usr/bin/python3
work=$build/interop-lerobot-errors
rm -rf "$work"
mkdir -p "$work"
cd "$work"
fail=0
# expect_error NAME OUTPUT PATTERN CMD...: exit 1, one stderr line "error: ...PATTERN...", no OUTPUT
expect_error() {
  local name=$1 out=$2 pattern=$3
  shift 3
  "$@" >/dev/null 2>err.txt
  local rc=$?
  local lines
  lines=$(wc -l < err.txt)
  if [ $rc -ne 1 ] || [ "$lines" -ne 1 ] || ! grep -q "^error: .*$pattern" err.txt || \
     [ -e "$out" ] || [ -e "$out.partial" ]; then
    echo "FAIL $name: rc=$rc, $lines stderr lines, output $( [ -e "$out" ] && echo exists || echo absent):"
    cat err.txt
    fail=1
  else
    echo "ok   $name: $(cat err.txt)"
  fi
}
"$d3p" synth -o a.h5 --episodes 2 --min-frames 8 --max-frames 10 --image-size 64 >/dev/null
"$d3p" convert a.h5 --to lerobot -o good --codec h264 >/dev/null || exit 1
fresh() { rm -rf "$1"; cp -r good "$1"; }

fresh no_info; rm no_info/meta/info.json
expect_error "missing meta/info.json" x1.h5 "no meta/info.json" "$d3p" ingest no_info -o x1.h5
fresh no_state
$py - no_state/meta/info.json <<'PY'
import json, sys
p = sys.argv[1]; j = json.load(open(p)); del j["features"]["observation.state"]; json.dump(j, open(p, "w"))
PY
expect_error "missing state feature" x2.h5 "observation.state" "$d3p" ingest no_state -o x2.h5
expect_error "missing camera feature" x3.h5 "observation.images.side" \
  "$d3p" ingest good -o x3.h5 --camera side=observation.images.side
fresh bad_version
sed -i 's/"v3.0"/"v1.6"/' bad_version/meta/info.json
expect_error "unsupported version" x4.h5 "v1.6" "$d3p" ingest bad_version -o x4.h5
fresh trunc_parquet
f=trunc_parquet/data/chunk-000/file-000.parquet; head -c $(( $(stat -c %s $f) / 2 )) $f > t && mv t $f
expect_error "truncated data parquet" x5.h5 "file-000.parquet" "$d3p" ingest trunc_parquet -o x5.h5 --strict
fresh trunc_meta
f=trunc_meta/meta/episodes/chunk-000/file-000.parquet; head -c 100 $f > t && mv t $f
expect_error "truncated episode table" x6.h5 "meta/episodes/chunk-000/file-000.parquet" "$d3p" ingest trunc_meta -o x6.h5
fresh trunc_mp4
f=trunc_mp4/videos/observation.images.front/chunk-000/file-000.mp4; head -c $(( $(stat -c %s $f) / 2 )) $f > t && mv t $f
expect_error "truncated mp4" x7.h5 "file-000.mp4" "$d3p" ingest trunc_mp4 -o x7.h5 --strict
fresh no_mp4
rm no_mp4/videos/observation.images.wrist/chunk-000/file-000.mp4
expect_error "missing mp4" x8.h5 "no such video file" "$d3p" ingest no_mp4 -o x8.h5 --strict
# Issue 33 item 13: an MP4 whose avcC box is zeroed makes FFmpeg log "... unspecified pixel
# format\nConsider increasing the value for the 'analyzeduration' ...": one line all the same.
fresh bad_avcc
$py - bad_avcc/videos/observation.images.front/chunk-000/file-000.mp4 <<'PY'
import sys
p = sys.argv[1]; b = bytearray(open(p, "rb").read()); i = b.index(b"avcC") + 4
b[i:i + 20] = bytes(20); open(p, "wb").write(b)
PY
expect_error "damaged avcC (FFmpeg's two-line log)" x8b.h5 \
  "observation.images.front/chunk-000/file-000.mp4: .*FFmpeg: .*Consider increasing" \
  "$d3p" ingest bad_avcc -o x8b.h5 --strict
# Issue 33 items 7 and 9: meta/info.json that would make the reader allocate what the data cannot
# need, or read outside the dataset folder. set_info DIR KEY JSON_VALUE edits one field.
set_info() {
  $py - "$1/meta/info.json" "$2" "$3" <<'PY'
import json, sys
p, k, v = sys.argv[1:]; j = json.load(open(p)); j[k] = json.loads(v); json.dump(j, open(p, "w"))
PY
}
fresh huge_split; set_info huge_split splits '{"train": "0:200000000"}'
expect_error "split past the episodes" x9.h5 "meta/info.json: splits.train '0:200000000' goes past" \
  "$d3p" ingest huge_split -o x9.h5
fresh huge_pad
set_info huge_pad data_path '"data/chunk-{chunk_index:01000000000d}/file-{file_index:03d}.parquet"'
expect_error "zero-pad width" x10.h5 "meta/info.json: data_path: .*zero-pad width" \
  "$d3p" ingest huge_pad -o x10.h5
# a copy of the data outside the dataset folder: the old reader read it and exited 0
mkdir -p outside && cp -r good/data outside/
fresh escape
set_info escape data_path '"../outside/data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet"'
expect_error "data_path leads outside" x11.h5 "meta/info.json: data_path gives .*leads outside" \
  "$d3p" ingest escape -o x11.h5
fresh absolute; set_info absolute data_path '"/etc/passwd"'
expect_error "absolute data_path" x12.h5 "meta/info.json: data_path gives '/etc/passwd', an absolute" \
  "$d3p" ingest absolute -o x12.h5
fresh linked; rm -r linked/data; ln -s ../outside/data linked/data
expect_error "data/ a symlink out of the dataset" x13.h5 "meta/info.json: data_path .*through a symlink" \
  "$d3p" ingest linked -o x13.h5
fresh vkey; set_info vkey video_path '"../outside/{video_key}.mp4"'
expect_error "video_path leads outside" x14.h5 "meta/info.json: video_path gives .*leads outside" \
  "$d3p" ingest vkey -o x14.h5
# a Hugging Face hub cache snapshot links every file to ../../blobs/: still read
mkdir -p hub/datasets--x/blobs hub/datasets--x/snapshots
cp -r good hub/datasets--x/snapshots/rev
f=hub/datasets--x/snapshots/rev/data/chunk-000/file-000.parquet
mv "$f" hub/datasets--x/blobs/abc && ln -s ../../../../blobs/abc "$f"
"$d3p" ingest hub/datasets--x/snapshots/rev -o hub.h5 >/dev/null 2>err.txt \
  && echo "ok   hub cache snapshot read" || { echo "FAIL hub cache snapshot:"; cat err.txt; fail=1; }
# Issue 33 item 7: an 800-frame episode whose MP4s hold two frames is refused before its pixels
# (800 x 320 x 320 x 3 = 245 MB a camera) are allocated: peak memory near a tiny ingest's.
"$d3p" synth -o long.h5 --episodes 1 --min-frames 800 --max-frames 800 --image-size 320 >/dev/null
"$d3p" synth -o one.h5 --episodes 1 --min-frames 2 --max-frames 2 --image-size 320 >/dev/null
"$d3p" convert long.h5 --to lerobot -o long_lr --codec h264 >/dev/null
"$d3p" convert one.h5 --to lerobot -o one_lr --codec h264 >/dev/null
# the 2-frame MP4s stand in for truncated ones: frames 2 to 799 of the episode are missing
for cam in front wrist; do
  cp one_lr/videos/observation.images.$cam/chunk-000/file-000.mp4 \
     long_lr/videos/observation.images.$cam/chunk-000/file-000.mp4
done
expect_error "800-frame episode, 2-frame MP4" x15.h5 "episode 0 frame 2 .*no frame there" \
  "$d3p" ingest long_lr -o x15.h5 --strict
peak() {  # peak RSS (KB) of CMD...
  $py -c 'import resource, subprocess, sys
subprocess.run(sys.argv[1:], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
print(resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss)' "$@"
}
base_kb=$(peak "$d3p" ingest good -o peak0.h5)
long_kb=$(peak "$d3p" ingest long_lr -o peak1.h5 --strict)
if [ "$long_kb" -gt $(( base_kb + 150000 )) ]; then
  echo "FAIL 2-frame MP4: peak $long_kb KB, a tiny ingest $base_kb KB (pixels allocated first)"
  fail=1
else
  echo "ok   2-frame MP4: peak $long_kb KB (a tiny ingest: $base_kb KB)"
fi
# refused conversions leave nothing behind
mkdir -p busy && touch busy/keep
expect_error "non-empty output" busy/none "not empty" "$d3p" convert a.h5 --to lerobot -o busy
[ -f busy/keep ] || { echo "FAIL: busy/ was touched"; fail=1; }
"$d3p" synth -o small.h5 --episodes 1 --min-frames 4 --max-frames 4 --image-size 32 >/dev/null
expect_error "AV1 below 64 px" lr_small "64 px" "$d3p" convert small.h5 --to lerobot -o lr_small
"$d3p" synth -o odd.h5 --episodes 1 --min-frames 4 --max-frames 4 --image-size 65 >/dev/null
expect_error "odd image side" lr_odd "even" "$d3p" convert odd.h5 --to lerobot -o lr_odd --codec h264
expect_error "missing input" lr_none "nope.h5" "$d3p" convert nope.h5 --to lerobot -o lr_none
# Issue 33 item 1: the conversion removes a stale OUT.partial first; an input that is OUT.partial,
# or lies inside an OUT.partial/ folder (also through a symlink), is refused before that: one
# error line naming it, exit 1, the input byte for byte, no OUT.
# expect_kept NAME OUT INPUT CMD...
expect_kept() {
  local name=$1 out=$2 input=$3
  shift 3
  local sum
  sum=$(sha256sum < "$input")
  "$@" >/dev/null 2>err.txt
  local rc=$?
  if [ $rc -ne 1 ] || [ "$(wc -l < err.txt)" -ne 1 ] || ! grep -q "^error: .*partial" err.txt || \
     [ ! -f "$input" ] || [ "$(sha256sum < "$input")" != "$sum" ] || [ -e "$out" ]; then
    echo "FAIL $name: rc=$rc, input $( [ -f "$input" ] && echo kept || echo DELETED):"
    cat err.txt
    fail=1
  else
    echo "ok   $name: $(cat err.txt)"
  fi
}
cp a.h5 keep.partial
expect_kept "input is OUT.partial" keep keep.partial \
  "$d3p" convert keep.partial --to lerobot -o keep --codec h264
mkdir -p nest.partial/sub && cp a.h5 nest.partial/sub/a.h5
expect_kept "input inside OUT.partial/" nest nest.partial/sub/a.h5 \
  "$d3p" convert nest.partial/sub/a.h5 --to lerobot -o nest --codec h264
ln -s nest.partial/sub via
expect_kept "input inside OUT.partial/, through a symlink" nest nest.partial/sub/a.h5 \
  "$d3p" convert via/a.h5 --to lerobot -o nest --codec h264
mkdir -p elsewhere && ln -s ../nest.partial elsewhere/nest.partial
expect_kept "OUT.partial a symlink to the input's folder" elsewhere/nest nest.partial/sub/a.h5 \
  "$d3p" convert nest.partial/sub/a.h5 --to lerobot -o elsewhere/nest --codec h264
# --overwrite replaces a folder atomically
"$d3p" convert a.h5 --to lerobot -o busy --overwrite --codec h264 >/dev/null || fail=1
[ -f busy/meta/info.json ] && [ ! -e busy/keep ] || { echo "FAIL: --overwrite"; fail=1; }
# SIGINT: exit 130, the old folder kept, no partial left
"$d3p" synth -o big.h5 --episodes 4 --min-frames 60 --max-frames 60 --image-size 128 >/dev/null
"$d3p" convert big.h5 --to lerobot -o busy --overwrite 2>/dev/null &
pid=$!
sleep 1
kill -INT $pid
wait $pid
rc=$?
if [ $rc -eq 130 ]; then
  [ -f busy/meta/info.json ] && [ ! -e busy.partial ] || { echo "FAIL: SIGINT left a partial or lost busy/"; fail=1; }
  echo "ok   SIGINT: exit 130, busy/ kept, no busy.partial"
elif [ $rc -ne 0 ]; then
  echo "FAIL: SIGINT: exit $rc"; fail=1
else
  echo "note: the conversion finished before SIGINT; not checked"
fi
[ $fail -eq 0 ] && echo "lerobot_errors: ok"
exit $fail
