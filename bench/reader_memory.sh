#!/usr/bin/env bash
# Reader memory does not grow with the dataset: writes a large synthetic dataset (default
# ~5 GB on disk) and reports the peak RSS of `d3p info`, `d3p bench loader` (2 threads) and
# `d3p validate --skip-images` on it, beside the same on a small file.
# Usage: bench/reader_memory.sh [BUILD_DIR] [EPISODES]    (760 episodes of ~100 frames ~ 5 GB)
set -euo pipefail
build=${1:-build}
episodes=${2:-760}
d3p="$build/bin/d3p"
out="$build/bench"
mkdir -p "$out"
big="$out/memory_big.h5"
small="$out/memory_small.h5"
[ -f "$big" ] || "$d3p" synth -o "$big" --episodes "$episodes" --min-frames 90 --max-frames 110 \
  --image-size 128 --seed 11 >/dev/null
[ -f "$small" ] || "$d3p" synth -o "$small" --episodes 8 --min-frames 90 --max-frames 110 \
  --image-size 128 --seed 11 >/dev/null
rss() {  # peak RSS in MB of a command
  /usr/bin/time -f "%M" "$@" 2>&1 >/dev/null | tail -n 1 | awk '{printf "%.1f", $1 / 1024}'
}
for f in "$small" "$big"; do
  echo "$(basename "$f"): $(du -h "$f" | cut -f1) on disk"
  echo "  info                    peak RSS $(rss "$d3p" info "$f") MB"
  echo "  bench loader, 2 threads peak RSS $(rss "$d3p" bench loader "$f" --threads 2 --windows 20000 --repeats 1) MB"
  echo "  validate --skip-images  peak RSS $(rss "$d3p" validate "$f" --skip-images) MB"
done
