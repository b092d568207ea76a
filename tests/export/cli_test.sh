#!/usr/bin/env bash
# d3p export / d3p infer / d3p bench infer as a user runs them: bundle files, JSON documents,
# the Fig. 6-like PNG (read back with OpenCV), and clear one-line errors with status 1.
# Usage: cli_test.sh D3P_BIN WORK_DIR HDF5_PLUGIN_DIR
set -euo pipefail
d3p=$1 work=$2/case
export HDF5_PLUGIN_PATH=$3  # h5py reads the zstd-compressed streams through d3p's filter plugin
rm -rf "$work" && mkdir -p "$work" && cd "$work"
py=/usr/bin/python3
fail() { echo "FAIL: $*"; exit 1; }
"$d3p" synth -o data.h5 --episodes 3 --min-frames 20 --max-frames 24 --image-size 64 >/dev/null
"$d3p" train --preset tiny --data data.h5 --out run --steps 2 --batch-size 2 \
  --set workers=1 --set warmup_steps=1 >/dev/null
"$d3p" export run -o bundle --json > export.json
$py - <<'PY'
import json, os
e = json.load(open('export.json'))
assert e['horizon'] == 4 and e['chunk'] == 16 and e['diffusion_steps'] == 30, e
assert e['cameras'] == ['front', 'wrist'] and e['system'] == 'dual', e
assert set(e['files']) == {'bundle.json', 'config.yaml', 'weights.safetensors'}, e['files']
b = json.load(open('bundle/bundle.json'))
assert b['format'] == 'd3p-bundle' and b['format_version'] == 1
assert len(b['normalization']['action']['center']) == 8
assert b['provenance']['train_step'] == 2 and b['provenance']['dataset_fingerprint']
assert not os.path.exists('bundle.partial')
print('export: ok')
PY
"$d3p" infer bundle --data data.h5 --episode 1 --json --plot fig.png > infer.json
$py - <<'PY'
import json, cv2, h5py
j = json.load(open('infer.json'))
with h5py.File('data.h5', 'r') as f:
    start, length = int(f['/episodes/start'][1]), int(f['/episodes/length'][1])
    rec = f['/frames/action'][start:start + length]
assert j['frames'] == length and len(j['predicted']) == length, (j['frames'], length)
assert abs(max(abs(a - b) for r, s in zip(j['recorded'], rec) for a, b in zip(r, s))) < 1e-6
assert len(j['rmse']) == 8 and all(v >= 0 for v in j['rmse'])
assert j['queries'] == (length + 3) // 4 and len(j['test_losses']) == j['queries']
assert all(len(q) == 2 and q[0] > 0 and q[1] > 0 for q in j['test_losses'])
assert set(j['branch']) <= {0, 1} and j['executed_from_visual'] + j['executed_from_fused'] == length
img = cv2.imread('fig.png')
assert img is not None and img.shape[0] > 300 and img.shape[1] > 600, None if img is None else img.shape
assert (img < 250).any(axis=2).mean() > 0.01  # something is drawn
print('infer: ok,', j['queries'], 'queries, median', round(j['median_timing']['total_ms'], 1), 'ms')
PY
"$d3p" infer bundle --data data.h5 --episode 0 --branches fused --aggregation newest --steps 10 \
  --json > fused.json
$py -c "import json; j = json.load(open('fused.json')); assert set(j['branch']) == {1} and j['sampled_branches'] == [1], j['branch']"
"$d3p" infer bundle --data data.h5 --episode 0 > summary.txt
grep -q "mean test-time loss, fused branch" summary.txt || fail "text summary: $(cat summary.txt)"
"$d3p" bench infer --presets tiny --queries 1 --warmup 0 --levers --json > bench.json
$py -c "
import json; j = json.load(open('bench.json'))['presets'][0]
for side in ('batched', 'sequential', 'bf16', 'threads_all'):
    t = j[side]
    assert all(t[k] >= 0 for k in ('encoder_ms', 'dko_ms', 'fusion_ms', 'sampling_ms', 'test_loss_ms', 'aggregation_ms'))
    assert t['total_ms'] >= t['sampling_ms'] > 0
assert j['ratio'] > 0 and j['sampling_steps'] == 30
# FLOPs from the layer shapes, the ceiling of the same run, the fraction (issue 34)
parts = j['query_parts_gflop']
assert abs(sum(parts.values()) - j['query_gflop']) < 1e-9 and parts['sampling'] > 0, parts
assert j['gflops_per_s'] > 0 and 0 < j['fraction_of_fp32_bound'], j
c = j['ceiling']
assert c['gemm_fp32'] > 0 and c['conv_fp32'] > 0 and c['threads'] >= 1 and c['conv_shape'], c
assert j['bf16_max_abs_diff'] >= 0 and j['threads_all_n'] >= 1, j
"
# Errors: one line 'error: ...' naming the problem, status 1.
expect_error() {  # expect_error PATTERN CMD...
  local pattern=$1; shift
  set +e; "$@" >out.txt 2>err.txt; local rc=$?; set -e
  [ $rc -eq 1 ] || fail "$* returned $rc"
  grep -q "^error: .*$pattern" err.txt || fail "$*: stderr $(cat err.txt)"
}
expect_error "no checkpoint" "$d3p" export nothere -o b2
expect_error "episode 7 does not exist" "$d3p" infer bundle --data data.h5 --episode 7
cp -r bundle broken
$py -c "import os; p = 'broken/weights.safetensors'; os.truncate(p, os.path.getsize(p) // 3)"
expect_error "weights.safetensors.*truncated" "$d3p" infer broken --data data.h5
$py -c "
import json; p = 'broken/bundle.json'; j = json.load(open(p)); j['format_version'] = 9; json.dump(j, open(p, 'w'))"
expect_error "format_version 9" "$d3p" infer broken --data data.h5
expect_error "aggregation 'newest' needs one branch" "$d3p" infer bundle --data data.h5 --aggregation newest
# Issue 21: negative flags are errors, not the defaults; the output is never the run.
expect_error "sampling_steps (--steps) -3: must be >= 0" "$d3p" infer bundle --data data.h5 --steps -3
expect_error "horizon (--horizon) -1" "$d3p" infer bundle --data data.h5 --horizon -1
expect_error "smooth_window (--smooth-window) -5" "$d3p" infer bundle --data data.h5 --smooth-window -5
expect_error "seed" "$d3p" infer bundle --data data.h5 --seed -1
expect_error "is (or holds) the run being exported" "$d3p" export run -o run
expect_error "is (or holds) the run being exported" "$d3p" export run -o ./run/checkpoint.pt
expect_error "is (or holds) the run being exported" "$d3p" export run/checkpoint.pt -o run/
[ -s run/checkpoint.pt ] || fail "the run's checkpoint is gone"
echo "export cli: all passed"
