#!/usr/bin/env bash
# STYLE.md point 3: heavy dependencies stay at their edges, and public headers (X/X.h) include
# only the standard library and other d3p public headers. Fails listing every violation.
set -uo pipefail
cd "$1" || exit 1
fail=0
rule() {  # rule LABEL INCLUDE_REGEX ALLOWED_DIR_REGEX
  local hits
  hits=$(grep -rnE "^\s*#\s*include\s*[<\"]($2)" --include='*.h' --include='*.cc' --include='*.cpp' \
         dataset ingest record augment train export tools 2>/dev/null | grep -vE "^($3)/" || true)
  if [ -n "$hits" ]; then echo "$1 included outside its folders:"; echo "$hits"; fail=1; fi
}
rule "LibTorch" 'torch/|ATen/|c10/' 'train|export'
rule "CLI11" 'CLI/' 'tools'
rule "HDF5" 'hdf5\.h|H5[A-Za-z]*\.h' 'dataset|ingest'
rule "OpenCV" 'opencv2/' 'ingest|augment|tools|export'
rule "Cyclone DDS" 'dds/' 'ingest/record[^/]*|record'
rule "MuJoCo/OSMesa" 'mujoco/|GL/osmesa' 'tools/sim'
# Public headers: only <std> and "module/module.h" style d3p headers.
for h in dataset/dataset.h ingest/ingest.h record/record.h augment/augment.h train/train.h export/export.h tools/sim/sim.h; do
  [ -f "$h" ] || continue
  bad=$(grep -nE '^\s*#\s*include' "$h" | grep -vE '#\s*include\s*<[a-z_0-9]+>' \
        | grep -vE '#\s*include\s*"(dataset/dataset|ingest/ingest|record/record|augment/augment|train/train|export/export|tools/sim/sim)\.h"' || true)
  if [ -n "$bad" ]; then echo "$h includes more than the standard library and d3p public headers:"; echo "$bad"; fail=1; fi
done
# A module's internal headers are not included from other modules (one sanctioned exception:
# export/ builds on the trainer's torch model types in train/model.h; record/ hands its spooled
# episodes to ingest's per-recording conversion and MCAP reader, and reuses its CRC32).
for m in dataset ingest record augment train export; do
  hits=$(grep -rnE "#\s*include\s*\"$m/[a-z_0-9/]+\.h\"" --include='*.h' --include='*.cc' \
         dataset ingest record augment train export tools 2>/dev/null | grep -vE "^$m/" | grep -vE "\"$m/$m\.h\"" \
         | grep -vE '^export/[^:]+:[0-9]+:\s*#\s*include\s*"train/model\.h"' \
         | grep -vE '^record/[^:]+:[0-9]+:\s*#\s*include\s*"ingest/(recording_episode|recording|codec|messages)\.h"' || true)
  if [ -n "$hits" ]; then echo "internal headers of $m/ included from elsewhere:"; echo "$hits"; fail=1; fi
done
if [ $fail -eq 0 ]; then echo "include rules: 1 passed, 0 failed"; else echo "include rules: 0 passed, 1 failed"; fi
exit $fail
