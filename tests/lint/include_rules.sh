#!/usr/bin/env bash
# docs/style.md point 2 and docs/architecture.md: heavy dependencies stay at their edges, a module is
# reached from outside only through its declared public headers, public headers include only
# the standard library and other public headers (model/model.h, dataset/hdf5.h and
# interop/image.h include their library's edge), and a module uses only the modules its row of
# the module table names.
# No exceptions. Fails listing every violation.
set -uo pipefail
cd "$1" || exit 1
fail=0
modules="base dataset interop ingest record augment model train export sim view study python"
# The declared public headers, module by module (docs/architecture.md).
public="base/base.h base/yaml.h dataset/dataset.h dataset/info.h dataset/writer.h dataset/reader.h \
dataset/validate.h dataset/lint.h dataset/synthetic.h dataset/hdf5.h interop/interop.h \
interop/foreign.h interop/codec.h interop/image.h ingest/ingest.h ingest/recording.h \
record/record.h augment/augment.h model/config.h model/model.h model/networks.h model/losses.h \
model/schedule.h model/checkpoint.h model/flops.h train/train.h train/config.h train/loop.h train/launch.h \
train/log.h train/bench.h train/batches.h export/export.h export/bundle.h export/policy.h export/replay.h \
export/bench.h sim/sim.h sim/task.h sim/demos.h sim/eval.h sim/bench.h view/view.h \
study/study.h"
is_public() { for p in $public; do [ "$p" = "$1" ] && return 0; done; return 1; }

rule() {  # rule LABEL INCLUDE_REGEX ALLOWED_DIR_REGEX
  local hits
  hits=$(grep -rnE "^\s*#\s*include\s*[<\"]($2)" --include='*.h' --include='*.cc' --include='*.cpp' \
         $modules tools 2>/dev/null | grep -vE "^($3)/" || true)
  if [ -n "$hits" ]; then echo "$1 included outside its folders:"; echo "$hits"; fail=1; fi
}
rule "LibTorch" 'torch/|ATen/|c10/' 'model|train|export'
rule "CLI11" 'CLI/' 'tools'
rule "HDF5" 'hdf5\.h|H5[A-Za-z]*\.h' 'dataset|interop'
rule "OpenCV" 'opencv2/' 'interop|ingest|augment|export|view'
rule "blosc" 'blosc\.h' 'interop'
rule "libpng" 'png\.h' 'interop'
rule "lz4/bzip2" 'lz4|bzlib\.h' 'interop'
rule "Cyclone DDS" 'dds/' 'record'
rule "MuJoCo/OSMesa" 'mujoco/|GL/osmesa' 'sim'
rule "cpp-httplib" 'httplib\.h' 'view'
rule "FFmpeg" 'libav[a-z]*/|libswscale/' 'interop'
rule "snappy" 'snappy' 'interop'
rule "pybind11/Python" 'pybind11/|Python\.h' 'python'

# Public headers: only <std> and other public d3p headers; a third-party header only where the
# header is that library's edge (model/model.h and the model headers it includes but
# model/config.h: torch; dataset/hdf5.h: HDF5; interop/image.h: OpenCV core, for cv::Mat;
# base/yaml.h: yaml-cpp, for YAML::Node).
for h in $public; do
  [ -f "$h" ] || continue
  while IFS= read -r line; do
    inc=$(sed -nE 's/^\s*#\s*include\s*"([^"]+)".*/\1/p' <<<"$line")
    if [ -n "$inc" ]; then
      is_public "$inc" || { echo "$h includes the non-public header $inc"; fail=1; }
      continue
    fi
    sys=$(sed -nE 's/^\s*#\s*include\s*<([^>]+)>.*/\1/p' <<<"$line")
    [ -z "$sys" ] && continue
    [[ "$sys" =~ ^[a-z_0-9]+$ ]] && continue            # the standard library
    [[ "$h" =~ ^model/ ]] && [ "$h" != model/config.h ] && [[ "$sys" =~ ^torch/ ]] && continue
    [ "$h" = dataset/hdf5.h ] && [ "$sys" = hdf5.h ] && continue
    [ "$h" = interop/image.h ] && [ "$sys" = opencv2/core.hpp ] && continue
    [ "$h" = base/yaml.h ] && [ "$sys" = yaml-cpp/yaml.h ] && continue
    echo "$h includes <$sys>: a public header may include only the standard library"; fail=1
  done < <(grep -E '^\s*#\s*include' "$h")
done
# model/config.h, train/train.h, export/export.h and study/study.h must stay free of torch,
# transitively.
for h in model/config.h train/train.h export/export.h study/study.h; do
  seen=" "; queue=("$h")
  while [ ${#queue[@]} -gt 0 ]; do
    cur=${queue[0]}; queue=("${queue[@]:1}")
    case "$seen" in *" $cur "*) continue;; esac
    seen="$seen$cur "
    [ -f "$cur" ] || continue
    if grep -qE '^\s*#\s*include\s*<(torch|ATen|c10)/' "$cur"; then
      echo "$h reaches LibTorch through $cur"; fail=1
    fi
    while IFS= read -r inc; do [ -n "$inc" ] && queue+=("$inc"); done \
      < <(sed -nE 's/^\s*#\s*include\s*"([^"]+)".*/\1/p' "$cur")
  done
done
# Another module's header is included only when it is declared public.
for m in $modules; do
  hits=$(grep -rnE "#\s*include\s*\"$m/[a-z_0-9/]+\.h\"" --include='*.h' --include='*.cc' \
         $modules tools 2>/dev/null | grep -vE "^$m/" || true)
  while IFS= read -r hit; do
    [ -z "$hit" ] && continue
    inc=$(sed -nE 's/.*#\s*include\s*"([^"]+)".*/\1/p' <<<"$hit")
    is_public "$inc" || { echo "internal header of $m/ included from elsewhere: $hit"; fail=1; }
  done <<<"$hits"
done
# Dependencies point down (docs/architecture.md, the "may use" column): a module includes the
# public headers of the modules it may use and no others. In particular ingest uses interop
# (interop/interop.h, foreign.h, codec.h, image.h), and interop never includes ingest.
declare -A uses=(
  [base]="" [dataset]="base" [interop]="base dataset" [ingest]="base dataset interop"
  [record]="base dataset ingest" [augment]="base dataset" [model]="base"
  [train]="base dataset augment model" [export]="base dataset augment model train"
  [sim]="base dataset interop" [view]="base dataset augment"
  [study]="base dataset model train export sim"
  [python]="base dataset model train export")
for m in $modules; do
  if [ -z "${uses[$m]+set}" ]; then
    echo "$m/ has no row in this script's 'uses' table (docs/architecture.md's may-use column)"
    fail=1; continue
  fi
  while IFS= read -r hit; do
    [ -z "$hit" ] && continue
    dep=$(sed -nE 's/.*#\s*include\s*"([a-z_0-9]+)\/.*/\1/p' <<<"$hit")
    [ "$dep" = "$m" ] && continue
    case " ${uses[$m]} " in *" $dep "*) continue;; esac
    echo "$m/ may not use $dep/ (docs/architecture.md): $hit"; fail=1
  done < <(grep -rnE '^\s*#\s*include\s*"[a-z_0-9]+/' --include='*.h' --include='*.cc' "$m" 2>/dev/null)
done
if [ $fail -eq 0 ]; then echo "include rules: 1 passed, 0 failed"; else echo "include rules: 0 passed, 1 failed"; fi
exit $fail
