# Included by the root CMakeLists of a normal (g++) build: builds the libFuzzer targets
# with clang as their own small project in <build>/fuzz (parsers only, ASan + libFuzzer) and
# registers one ctest per target (label fuzz) that fuzzes for D3P_FUZZ_SECONDS on a scratch copy
# of the committed corpus and fails on a crash, a leak, an input running 30 s or an
# out-of-memory. (Every corpus input runs in milliseconds; 30 s, not less, because on a loaded
# 2-core machine ASan's allocator was seen stalling 10 s returning memory to the kernel.)
find_program(D3P_FUZZ_CLANG clang)
find_program(D3P_FUZZ_CLANGXX clang++)
set(D3P_FUZZ_OK OFF)
if(D3P_FUZZ_CLANG AND D3P_FUZZ_CLANGXX)
  # clang alone is not enough: libFuzzer's runtime comes from libclang-rt-*-dev.
  set(_probe ${CMAKE_BINARY_DIR}/fuzz-probe)
  file(MAKE_DIRECTORY ${_probe})
  file(WRITE ${_probe}/probe.cc
       "#include <cstddef>\n#include <cstdint>\nextern \"C\" int LLVMFuzzerTestOneInput(const uint8_t*, size_t) { return 0; }\n")
  execute_process(COMMAND ${D3P_FUZZ_CLANGXX} -fsanitize=fuzzer,address probe.cc -o probe
                  WORKING_DIRECTORY ${_probe} RESULT_VARIABLE _rc OUTPUT_QUIET ERROR_VARIABLE _err)
  if(_rc EQUAL 0)
    set(D3P_FUZZ_OK ON)
  else()
    message(WARNING "D3P_FUZZ_IN_CI: ${D3P_FUZZ_CLANGXX} cannot link -fsanitize=fuzzer (libFuzzer "
                    "runtime missing; `make deps` installs libfuzzer-14-dev libclang-rt-14-dev): "
                    "the fuzz targets are not built and the fuzz ctests are skipped.\n${_err}")
  endif()
else()
  message(WARNING "D3P_FUZZ_IN_CI: clang/clang++ not found (`make deps` installs clang): the "
                  "fuzz targets are not built and the fuzz ctests are skipped.")
endif()

if(D3P_FUZZ_OK)
  include(ExternalProject)
  set(D3P_FUZZ_SECONDS 10 CACHE STRING "seconds each fuzz target runs under ctest (label fuzz)")
  set(_fuzz_bin ${CMAKE_BINARY_DIR}/fuzz)
  ExternalProject_Add(d3p_fuzzers
    SOURCE_DIR ${PROJECT_SOURCE_DIR}/fuzz
    BINARY_DIR ${_fuzz_bin}
    PREFIX ${CMAKE_BINARY_DIR}/fuzz-ep
    CMAKE_ARGS -DCMAKE_C_COMPILER=${D3P_FUZZ_CLANG} -DCMAKE_CXX_COMPILER=${D3P_FUZZ_CLANGXX}
               -DCMAKE_BUILD_TYPE=Release -DFUZZ_SECONDS=${D3P_FUZZ_SECONDS}
    INSTALL_COMMAND ""
    BUILD_ALWAYS ON  # the sources live in ingest/ and interop/: let the inner build decide what is stale
    USES_TERMINAL_BUILD OFF)
  if(D3P_BUILD_TESTS)
    foreach(t mcap ros1 cdr db3 pickle png zarr parquet mp4 lerobot_meta)
      add_test(NAME fuzz_${t}
               COMMAND bash -c "rm -rf scratch_${t} && mkdir -p scratch_${t} && exec ${_fuzz_bin}/bin/fuzz_${t} -max_total_time=${D3P_FUZZ_SECONDS} -rss_limit_mb=2560 -timeout=30 -artifact_prefix=crash_${t}- scratch_${t} ${PROJECT_SOURCE_DIR}/fuzz/corpus/${t}"
               WORKING_DIRECTORY ${_fuzz_bin})
      set_tests_properties(fuzz_${t} PROPERTIES LABELS fuzz TIMEOUT 120)
    endforeach()
  endif()
endif()
