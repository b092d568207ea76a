#!/usr/bin/env bash
# Installs the npm judges (readers/writers that are not ours) into DIR once.
set -euo pipefail
dir=$1
mkdir -p "$dir"
cd "$dir"
if [ -f node_modules/.d3p-ok ]; then exit 0; fi
[ -f package.json ] || echo '{"name":"d3p-ingest-judges","private":true}' > package.json
npm install --ignore-scripts --no-audit --no-fund --silent \
  @mcap/core@2 @foxglove/rosmsg2-serialization @foxglove/rosmsg @foxglove/rosmsg-msgs-common \
  @foxglove/wasm-zstd lz4js
touch node_modules/.d3p-ok
