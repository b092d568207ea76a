#!/usr/bin/env bash
# The committed golden file (schemas/golden/tiny_v1.h5) still reads as its expected
# `d3p info --json` (schemas/golden/tiny_v1.info.json) and validates: a reader change that
# breaks format v1 fails here.
set -euo pipefail
d3p=$1 build=$2 src=$3
golden="$src/schemas/golden/tiny_v1.h5"
"$d3p" validate "$golden"
"$d3p" info "$golden" --json | /usr/bin/python3 -c "
import json, sys
got = json.load(sys.stdin); got.pop('path')
want = json.load(open('$src/schemas/golden/tiny_v1.info.json'))
if got != want:
    for k in sorted(set(got) | set(want)):
        if got.get(k) != want.get(k): print('differs:', k, got.get(k), '!=', want.get(k))
    sys.exit(1)
print('golden info: 1 passed, 0 failed')
"
