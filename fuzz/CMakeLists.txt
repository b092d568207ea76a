# libFuzzer targets (clang only): configure a separate build with
#   cmake -S . -B build-fuzz -DCMAKE_C_COMPILER=clang -DCMAKE_CXX_COMPILER=clang++ \
#         -DD3P_BUILD_FUZZERS=ON -DD3P_WITH_TORCH=OFF -DD3P_BUILD_TESTS=OFF
# The root CMakeLists adds -fsanitize=fuzzer-no-link,address to every target in that build.
# ctest there runs each target for FUZZ_SECONDS on its committed corpus (CI smoke run).
set(FUZZ_SECONDS 10 CACHE STRING "seconds each fuzz target runs under ctest")
foreach(t mcap ros1 cdr db3)
  add_executable(fuzz_${t} fuzz_${t}.cc)
  target_link_libraries(fuzz_${t} PRIVATE d3p::ingest -fsanitize=fuzzer,address)
  target_include_directories(fuzz_${t} PRIVATE ${PROJECT_SOURCE_DIR})
  # New inputs go to a scratch folder (the first one), never into the committed corpus.
  add_test(NAME fuzz_${t}
           COMMAND bash -c "mkdir -p scratch_${t} && exec $<TARGET_FILE:fuzz_${t}> -max_total_time=${FUZZ_SECONDS} -rss_limit_mb=2560 -timeout=10 scratch_${t} ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${t}"
           WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
  set_tests_properties(fuzz_${t} PROPERTIES LABELS fuzz)
endforeach()
