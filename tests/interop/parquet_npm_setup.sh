#!/usr/bin/env bash
# Installs the interop judge (DuckDB's node bindings, npm @duckdb/node-api) into DIR once.
# Idempotent: a marker file records a finished install. Other interop tests reuse DIR through
# the ctest fixture `interop_npm`.
set -euo pipefail
dir=$1
mkdir -p "$dir"
cd "$dir"
if [ -f node_modules/.d3p-duckdb-ok ] && [ -d node_modules/@duckdb/node-api ]; then exit 0; fi
[ -f package.json ] || echo '{"name":"d3p-interop-judges","private":true}' > package.json
npm install --ignore-scripts --no-audit --no-fund --silent @duckdb/node-api
node -e "require('@duckdb/node-api')"
touch node_modules/.d3p-duckdb-ok
