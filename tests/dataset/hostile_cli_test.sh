#!/usr/bin/env bash
# Hostile inputs and failing writes against the dataset commands (issue 21): an output that is an
# input by another spelling, FIFOs and devices as inputs, writes that hit the file-size limit.
# Every case must end with exit 1, one `error: ` line, no crash, no hang, nothing half-written.
set -uo pipefail
d3p=$1 build=$2
work="$build/test-work/dataset-hostile"
rm -rf "$work" && mkdir -p "$work" && cd "$work" || exit 1
pass=0 fail=0
check() {  # check NAME COMMAND...: the command must succeed
  local name=$1; shift
  if "$@"; then pass=$((pass + 1)); else fail=$((fail + 1)); echo "FAILED: $name"; fi
}
# fails_with NAME PATTERN COMMAND...: exit 1 within 20 s, stderr one line "error: ...PATTERN"
fails_with() {
  local name=$1 pattern=$2; shift 2
  timeout 20 "$@" >out.txt 2>err.txt </dev/null; local rc=$?
  local lines; lines=$(wc -l <err.txt)
  if [ $rc -eq 1 ] && [ "$lines" -eq 1 ] && grep -qE "^error: .*$pattern" err.txt; then
    pass=$((pass + 1))
  else
    fail=$((fail + 1)); echo "FAILED: $name (rc=$rc, stderr:)"; cat err.txt
  fi
}

check "synth a" "$d3p" synth -o a.h5 --episodes 2 --image-size 16 --seed 1
check "synth b" "$d3p" synth -o b.h5 --episodes 2 --image-size 16 --seed 2
cp a.h5 a.orig && mkdir -p sub

# 1. The output is an input under another name: refused, the input untouched.
fails_with "merge -o ./a.h5" "a.h5" "$d3p" merge a.h5 b.h5 -o ./a.h5
fails_with "merge -o dir/../a.h5" "a.h5" "$d3p" merge b.h5 a.h5 -o "$work/sub/../a.h5"
ln a.h5 hard.h5
fails_with "merge -o hard link" "hard.h5" "$d3p" merge a.h5 b.h5 -o hard.h5
ln -s a.h5 soft.h5
fails_with "merge -o symlink" "a.h5" "$d3p" merge soft.h5 b.h5 -o a.h5
check "input untouched" cmp -s a.h5 a.orig
check "no partial" test ! -e a.h5.partial

# 2. Non-regular inputs: refused at once, never opened (a FIFO would block forever).
mkfifo fifo.h5
fails_with "info fifo" "fifo.h5: not a regular file \(a FIFO\)" "$d3p" info fifo.h5
fails_with "validate fifo" "fifo.h5: not a regular file \(a FIFO\)" "$d3p" validate fifo.h5
fails_with "stats fifo" "fifo.h5: not a regular file \(a FIFO\)" "$d3p" stats fifo.h5
fails_with "merge fifo" "fifo.h5: not a regular file \(a FIFO\)" "$d3p" merge a.h5 fifo.h5 -o m.h5
fails_with "info device" "/dev/zero: not a regular file" "$d3p" info /dev/zero
check "no merge output" test ! -e m.h5

# 8. A write past the file-size limit (64 KB): one error line, exit 1, no crash, no partial.
fails_with "synth past ulimit -f" "x.h5" bash -c "ulimit -f 64; exec '$d3p' synth -o x.h5 --episodes 4"
check "synth: no output" test ! -e x.h5
check "synth: no partial" test ! -e x.h5.partial
fails_with "merge past ulimit -f" "m.h5" bash -c "ulimit -f 64; exec '$d3p' merge a.h5 b.h5 -o m.h5"
check "merge: no output" test ! -e m.h5
check "merge: no partial" test ! -e m.h5.partial
# ... also when the limit is hit late (in the tables and stats written at the end).
size=$(( $(stat -c %s a.orig) / 1024 ))
for k in 1 2 4 8; do
  fails_with "synth, limit $((size - k)) KB" "x.h5" \
    bash -c "ulimit -f $((size - k)); exec '$d3p' synth -o x.h5 --episodes 2 --image-size 16 --seed 1"
  check "synth, limit $((size - k)) KB: no partial" test ! -e x.h5.partial
done

# ... and in split, which writes the splits in place through the journal: the refused write is
# reported as such (not as a corrupt file later), and the dataset is untouched byte for byte.
fails_with "split past ulimit -f" "a.h5: .*disk full or file-size limit" \
  bash -c "ulimit -f $((size / 2)); exec '$d3p' split a.h5 --val 0.5 --seed 0"
check "split: input untouched" cmp -s a.h5 a.orig
check "split: no partial" test ! -e a.h5.partial

# 9. Out of memory (an episode of 400 1024x1024 frames under a 1.5 GB address-space limit): one
# error line naming the run, not `error: std::bad_alloc` or an abort from a worker thread.
fails_with "synth out of memory" "out of memory running \`d3p synth -o big.h5" \
  bash -c "ulimit -v 1500000; exec '$d3p' synth -o big.h5 --episodes 2 --image-size 1024 --min-frames 400 --max-frames 400"
check "out of memory: no partial" test ! -e big.h5.partial

echo "$pass passed, $fail failed"
[ "$fail" -eq 0 ]
