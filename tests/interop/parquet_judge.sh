#!/usr/bin/env bash
# DuckDB as the parquet judge, both ways.
# Usage: parquet_judge.sh PARQUET_TOOL TEST_SOURCE_DIR NPM_DIR WORK_DIR
#  1. DuckDB writes files with its own encodings (every codec, dictionaries, nulls, lists,
#     several row groups, PARQUET_VERSION v2, a struct column); d3p reads them and every value
#     must equal what DuckDB reads back; the columns d3p cannot read must be refused by name.
#  2. d3p writes files (every codec, dictionary on and off, lists, strings, nulls, four row
#     groups, key-value metadata); DuckDB reads them and every value, row group count, the
#     metadata, the statistics and codecs must equal what d3p wrote.
set -euo pipefail
tool=$1 src=$2 npm=$3 work=$4
export NODE_PATH=$npm/node_modules
py=/usr/bin/python3
rm -rf "$work"
mkdir -p "$work/duck" "$work/d3p"
node "$src/parquet_duckdb.js" write "$work/duck"
"$tool" dump "$work"/duck/*.parquet > "$work/d3p_read.json"
$py "$src/parquet_compare.py" duck "$work/duck/expected.json" "$work/d3p_read.json"
"$tool" write "$work/d3p"
node "$src/parquet_duckdb.js" read "$work"/d3p/*.parquet > "$work/duck_read.json"
$py "$src/parquet_compare.py" d3p "$work/d3p/expected.json" "$work/duck_read.json"
echo "parquet_judge: DuckDB and d3p agree both ways"
