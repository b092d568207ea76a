#!/usr/bin/env bash
# `d3p train` as a user runs it, for what an adversarial pass broke (issue 21): bad or huge flag
# values are errors naming the key (never the default), a key given twice in a config is an
# error naming key and file, --preset is a name and never a path, the presets are in the binary
# (a copy without the source tree still has them), and a damaged or truncated checkpoint stops
# --resume with one line naming the file.
# Usage: cli_test.sh D3P_BIN SOURCE_DIR
set -uo pipefail
d3p=$(realpath "$1")
src=$(realpath "$2")
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cd "$work" || exit 1
py=/usr/bin/python3
fail=0
ok() { echo "ok   $*"; }
bad() { echo "FAIL $*"; fail=1; }
# expect_error PATTERN CMD...: status 1, one 'error: ' line matching PATTERN, nothing else on
# stderr but the trainer's "model: N parameters" line.
expect_error() {
  local pattern=$1; shift
  "$@" >out.txt 2>err.txt
  local rc=$?
  if [ $rc -ne 1 ]; then bad "$* returned $rc (expected 1): $(cat err.txt)"; return; fi
  if ! grep -q "^error: .*$pattern" err.txt; then bad "$*: stderr $(cat err.txt)"; return; fi
  if [ "$(grep -c '^error: ' err.txt)" -ne 1 ] || grep -qv -e '^error: ' -e '^model: ' err.txt; then
    bad "$*: more than one error line: $(cat err.txt)"; return
  fi
  ok "$* -> $(cat err.txt)"
}
"$d3p" synth -o data.h5 --episodes 3 --min-frames 20 --max-frames 24 --image-size 64 --seed 3 \
  >/dev/null || { echo "FAIL synth"; exit 1; }
t=("$d3p" train --preset tiny --data data.h5 --out run --set workers=1)

# Issue 33 item 12: a file whose index says h = -3 (validate reports it) is refused by train,
# one line naming the file, not trained on.
cp data.h5 bad_h.h5
$py - bad_h.h5 <<'PY'
import h5py, numpy as np, sys
with h5py.File(sys.argv[1], "r+") as f:
    f["index"].attrs.modify("h", np.int32(-3))
PY
expect_error "bad_h.h5.*h is -3" "$d3p" train --preset tiny --data bad_h.h5 --out run_bad_h \
  --set workers=1 --steps 2 --batch-size 2

# Negative or zero flags: errors naming the key, not the preset's values.
expect_error "config key 'steps': must be > 0, got -1$" "${t[@]}" --steps -1
expect_error "config key 'steps': must be > 0, got 0$" "${t[@]}" --steps 0
expect_error "config key 'batch_size': must be > 0, got -4$" "${t[@]}" --batch-size -4
expect_error "--seed -1: config key 'seed' must be >= 0" "${t[@]}" --seed -1
expect_error "config key 'steps'" "$d3p" train --preset tiny --count-params --steps -1
# No sanity bound before.
expect_error "config key 'image_size': must be <= 1024, got 1000000" "${t[@]}" \
  --set image_size=1000000
expect_error "config key 'batch_size': must be <= 4096" "${t[@]}" --batch-size 100000000
[ ! -e run ] && ok "nothing written by the refused runs" || bad "a refused run wrote run/"

# A key given twice.
printf 'preset: tiny\nsteps: 3\npreset: paper\n' > twice.yaml
expect_error "twice.yaml: key 'preset' is given twice" "$d3p" train --config twice.yaml --count-params
printf 'preset: tiny\nlr: 0.1\nsteps: 3\nlr: 0.2\n' > twice.yaml
expect_error "twice.yaml: key 'lr' is given twice" "$d3p" train --config twice.yaml --count-params

# --preset is a name.
for p in ../configs/tiny "$src/configs/tiny" /etc/passwd tiny/..; do
  expect_error "preset '$p': not a preset name" "$d3p" train --preset "$p" --count-params
done
printf 'preset: ../../configs/tiny\n' > path.yaml
expect_error "path.yaml: key 'preset': preset '../../configs/tiny': not a preset name" \
  "$d3p" train --config path.yaml --count-params

# The presets live in the binary: a copy whose compiled-in source path leads nowhere (every
# occurrence of the source folder's path replaced by a same-length missing one) has them.
elsewhere=$(mktemp -d /tmp/d3p_copy.XXXXXX)
trap 'rm -rf "$work" "$elsewhere"' EXIT
# (d3p hands `train` to d3p-all beside it: the three executables travel together.)
$py - "$(dirname "$d3p")" "$elsewhere" "$src" "$2" <<'PY'
import os, sys
for name in ("d3p", "d3p-io", "d3p-all"):
    data = open(os.path.join(sys.argv[1], name), 'rb').read()
    for s in {sys.argv[3], sys.argv[4].rstrip('/')}:
        b = s.encode()
        data = data.replace(b, b'/' + b'z' * (len(b) - 1))
    out = os.path.join(sys.argv[2], name)
    open(out, 'wb').write(data)
    os.chmod(out, 0o755)
PY
[ -d "/$(printf 'z%.0s' $(seq 2 ${#src}))" ] && bad "the replacement path exists"
if (cd / && "$elsewhere/d3p" train --count-params --preset tiny > "$work/copy.txt" 2>&1) &&
   grep -q "^total: " "$work/copy.txt"; then
  ok "a copied binary without the source tree loads --preset tiny"
else
  bad "copied binary: $(cat "$work/copy.txt")"
fi
(cd / && "$elsewhere/d3p" train --help) | grep -q "tiny_dp_star" &&
  ok "its --help lists the presets" || bad "copied binary's --help lists no presets"
# The same with the source tree really out of reach (a private mount namespace), where allowed.
mkdir -p "$elsewhere/plain" && cp "$(dirname "$d3p")"/{d3p,d3p-io,d3p-all} "$elsewhere/plain/"
if unshare -rm true 2>/dev/null; then
  if unshare -rm bash -c "mount -t tmpfs none '$src' && cd / &&
       '$elsewhere/plain/d3p' train --count-params --preset tiny" > "$work/ns.txt" 2>&1 &&
     grep -q "^total: " "$work/ns.txt"; then
    ok "with $src hidden (tmpfs over it), --preset tiny loads"
  else
    bad "with $src hidden: $(cat "$work/ns.txt")"
  fi
else
  echo "skip (no user namespaces): the hidden-source-tree run"
fi

# Damaged checkpoints: one flipped byte in a tensor record, then a truncated file.
"${t[@]}" --steps 2 --batch-size 2 --set warmup_steps=1 --set schedule_steps=4 --set val_split=none >/dev/null 2>&1 ||
  bad "training 2 steps"
cp run/checkpoint.pt good.pt
$py - run/checkpoint.pt <<'PY'
import sys, zipfile
path = sys.argv[1]
with zipfile.ZipFile(path) as z:
    info = max((i for i in z.infolist() if '/data/' in i.filename), key=lambda i: i.file_size)
    assert info.compress_type == zipfile.ZIP_STORED, info
with open(path, 'r+b') as f:
    f.seek(info.header_offset + 26)
    n, m = int.from_bytes(f.read(2), 'little'), int.from_bytes(f.read(2), 'little')
    at = info.header_offset + 30 + n + m + info.file_size // 2
    f.seek(at); b = f.read(1); f.seek(at); f.write(bytes([b[0] ^ 0x5A]))
print(info.filename)
PY
expect_error "run/checkpoint.pt: not a readable d3p checkpoint (truncated or corrupt): member '.*': CRC-32 does not match" \
  "${t[@]}" --steps 4 --batch-size 2 --set warmup_steps=1 --set schedule_steps=4 --set val_split=none --resume
expect_error "checkpoint.pt: not a readable d3p checkpoint.*CRC-32" "$d3p" export run -o bundle
$py -c "import os; p = 'run/checkpoint.pt'; open(p, 'wb').write(open('good.pt', 'rb').read()[: os.path.getsize('good.pt') // 2])"
expect_error "run/checkpoint.pt: not a readable d3p checkpoint (truncated or corrupt)" \
  "${t[@]}" --steps 4 --batch-size 2 --set warmup_steps=1 --set schedule_steps=4 --set val_split=none --resume
expect_error "run/checkpoint.pt: not a readable d3p checkpoint (truncated or corrupt)" \
  "$d3p" export run -o bundle
cp good.pt run/checkpoint.pt
"${t[@]}" --steps 3 --batch-size 2 --set warmup_steps=1 --set schedule_steps=4 --set val_split=none --resume \
  >/dev/null 2>&1 && ok "the intact checkpoint resumes" || bad "the intact checkpoint resumes"
[ $fail -eq 0 ] && echo "train cli: all passed"
exit $fail
