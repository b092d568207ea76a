#!/usr/bin/env bash
# A sharded --update (issue 19): `d3p ingest ALL --since BASE --shard I/N -o new_I.h5` on every
# task, then `d3p merge new_*.h5 --into BASE`, must leave BASE holding what `d3p ingest ALL
# --update -o BASE` gives (every dataset and the provenance, judged by h5py), with more shards
# than new recordings (empty blocks write no file); a stale or incomplete set is refused and
# BASE left byte for byte.
# Usage: sharded_update_test.sh D3P WRITE_TELEOP WORK_DIR HDF5_PLUGIN_DIR
set -uo pipefail
abs() { (cd "$(dirname "$1")" && echo "$PWD/$(basename "$1")"); }
d3p=$(abs "$1") gen=$(abs "$2") work=$3
export HDF5_PLUGIN_PATH=$(abs "$4")
rm -rf "$work"; mkdir -p "$work/recs"; cd "$work"
fails=0
fail() { echo "FAIL: $*"; fails=$((fails + 1)); }
map=(--camera front=/cam --joints /joint_states --rate 10 --image-size 8)

for i in 0 1 2 3 4 5 6 7; do "$gen" "recs/r$i.mcap" 1 || { echo "cannot write recordings"; exit 1; }; done
all=(recs/r*.mcap)
old=("${all[@]:0:4}")
"$d3p" ingest "${old[@]}" -o base.h5 "${map[@]}" > base.out 2>&1 || fail "base ingest: $(cat base.out)"
cp base.h5 seq.h5

echo "== sequential reference: --update"
"$d3p" ingest "${all[@]}" -o seq.h5 --update "${map[@]}" > seq.out 2>&1 || fail "--update: $(cat seq.out)"

echo "== 6 shards for 4 new recordings: 2 blocks empty"
written=0
for i in 0 1 2 3 4 5; do
  "$d3p" ingest "${all[@]}" --since base.h5 --shard "$i/6" -o "new_$i.h5" "${map[@]}" > "s$i.out" 2>&1 ||
    fail "shard $i: $(cat s$i.out)"
  [ -f "new_$i.h5" ] && written=$((written + 1))
done
[ "$written" = 4 ] || fail "$written shard files written, expected 4"
grep -l "not written: nothing new to convert in block" s*.out > /dev/null || fail "an empty block said: $(cat s*.out)"
ls new_*.h5 > shards.txt

echo "== a set missing a shard is refused, base untouched"
sum=$(sha256sum < base.h5)
if "$d3p" merge $(head -3 shards.txt) --into base.h5 > m0.out 2>&1; then fail "an incomplete set was merged"; fi
grep -q "incomplete shard set" m0.out || fail "incomplete set said: $(cat m0.out)"
[ "$(sha256sum < base.h5)" = "$sum" ] || fail "a refused merge changed base.h5"

echo "== merge --into appends the set in place"
ino=$(stat -c %i base.h5)
"$d3p" merge $(cat shards.txt) --into base.h5 > m1.out 2>&1 || fail "merge --into: $(cat m1.out)"
grep -q "4 episodes appended" m1.out || fail "merge --into said: $(cat m1.out)"
[ "$(stat -c %i base.h5)" = "$ino" ] || fail "merge --into replaced the file"
"$d3p" validate base.h5 > v.out 2>&1 || fail "validate: $(cat v.out)"
/usr/bin/python3 - base.h5 seq.h5 <<'PY' || fail "base.h5 differs from the sequential --update"
import h5py, json, sys
import numpy as np
a, b = h5py.File(sys.argv[1], "r"), h5py.File(sys.argv[2], "r")
names = []
a.visit(lambda n: names.append(n) if isinstance(a[n], h5py.Dataset) else None)
other = []
b.visit(lambda n: other.append(n) if isinstance(b[n], h5py.Dataset) else None)
assert sorted(names) == sorted(other), (names, other)
for n in names:
    if n == "meta/provenance":
        text = lambda v: (v.flat[0] if isinstance(v, np.ndarray) else v)
        pa, pb = json.loads(text(a[n][()])), json.loads(text(b[n][()]))
        assert pa == pb, (pa, pb)
    else:
        assert np.array_equal(a[n][()], b[n][()]), n
print("base.h5 == the sequential --update: %d datasets" % len(names))
PY

echo "== the same set again: base changed since, refused"
sum=$(sha256sum < base.h5)
if "$d3p" merge $(cat shards.txt) --into base.h5 > m2.out 2>&1; then fail "a stale set was merged twice"; fi
grep -q "has changed since" m2.out || fail "stale set said: $(cat m2.out)"
[ "$(sha256sum < base.h5)" = "$sum" ] || fail "a refused merge changed base.h5"

echo "== nothing new: no shard writes a file"
"$d3p" ingest "${all[@]}" --since base.h5 --shard 0/2 -o none.h5 "${map[@]}" > n.out 2>&1 || fail "up to date: $(cat n.out)"
[ ! -e none.h5 ] || fail "an up-to-date --since wrote a file"
grep -q "8 inputs already in base.h5" n.out || fail "up to date said: $(cat n.out)"

echo "== --update --shard points to --since"
if "$d3p" ingest "${all[@]}" -o base.h5 --update --shard 0/2 "${map[@]}" > u.out 2>&1; then fail "--update --shard ran"; fi
grep -q -- "--since" u.out || fail "--update --shard said: $(cat u.out)"

[ "$fails" = 0 ] && echo "sharded update: all checks passed"
exit "$fails"
