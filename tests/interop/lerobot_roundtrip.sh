#!/usr/bin/env bash
# LeRobot round trip and its independent judges.
# Usage: lerobot_roundtrip.sh D3P BUILD_DIR TEST_SOURCE_DIR NPM_DIR
#  1. d3p synth (96 px: at 64 px its frames give 29.5 dB at CRF 30, the same as PyAV) -> d3p convert (AV1 defaults; H.264 with --jobs 2 and tiny size thresholds, so
#     that data and video files roll over) -> d3p ingest: qpos / action bit-exact, episode
#     boundaries, fps, images >= 30 dB PSNR with every frame at its own index (h5py).
#     The same for `d3p sim demos` data (MuJoCo renders, success flags -> next.success).
#  2. Each written folder judged without d3p: DuckDB reads every parquet, PyAV decodes every
#     MP4, numpy recomputes stats.json (lerobot_judge.py judge).
set -euo pipefail
d3p=$1 build=$2 src=$3 npm=$4
export NODE_PATH=$npm/node_modules HDF5_PLUGIN_PATH=$build/hdf5-plugins
py=/usr/bin/python3
work=$build/interop-lerobot-roundtrip
rm -rf "$work"
mkdir -p "$work"
cd "$work"
"$d3p" synth -o a.h5 --episodes 3 --min-frames 16 --max-frames 28 --image-size 96 --fps 15 >/dev/null
"$d3p" convert a.h5 --to lerobot -o lr_av1 --psnr --json > av1.json
$py -c "import json,sys; r=json.load(open('av1.json')); assert r['episodes']==3 and r['video_files']==2 and r['data_files']==1, r; assert min(r['psnr_db'].values())>=30, r"
"$d3p" ingest lr_av1 -o b_av1.h5 --image-size 0 --action command >/dev/null
$py "$src/lerobot_judge.py" roundtrip a.h5 b_av1.h5 30
"$d3p" convert a.h5 --to lerobot -o lr_h264 --codec h264 --jobs 2 --data-file-mb 0.004 \
  --video-file-mb 0.004 --json > h264.json
$py -c "import json; r=json.load(open('h264.json')); assert r['data_files']>1 and r['video_files']>2, r"
"$d3p" ingest lr_h264 -o b_h264.h5 --image-size 0 --action command --jobs 2 >/dev/null
$py "$src/lerobot_judge.py" roundtrip a.h5 b_h264.h5 30
for codec in av1 h264; do
  node "$src/lerobot_duckdb.cjs" dump lr_$codec > duck_$codec.json
  $py "$src/lerobot_judge.py" judge a.h5 lr_$codec duck_$codec.json $codec
done
# sim data (MuJoCo renders, success flags): AV1 round trip
"$d3p" sim demos -n 2 --image-size 96 -o sim.h5 >/dev/null
"$d3p" convert sim.h5 --to lerobot -o lr_sim >/dev/null
"$d3p" ingest lr_sim -o sim_back.h5 --image-size 0 --action command >/dev/null
$py "$src/lerobot_judge.py" roundtrip sim.h5 sim_back.h5 30
# the same bytes again: deterministic output
"$d3p" convert a.h5 --to lerobot -o lr_av1_again >/dev/null
diff -r lr_av1 lr_av1_again >/dev/null || { echo "convert is not deterministic"; exit 1; }
echo "lerobot_roundtrip: ok"
