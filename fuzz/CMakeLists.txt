# libFuzzer targets (clang only) for the recording parsers: MCAP, ROS 1 bag records, CDR
# messages, rosbag2 .db3 images; the pickle reader of RLBench demos; d3p's PNG decoder; the zarr
# replay-buffer parsers (.zarray, chunk codecs, zip central directory); the parquet reader
# (interop/: thrift footer, pages, levels, codecs); the MP4 reader (interop/video*.cc, FFmpeg);
# the LeRobot reader's meta/ files (info.json, the episode and task tables).
#
# Two ways in:
#  - `make test` / any normal build: the root CMakeLists (D3P_FUZZ_IN_CI, ON when clang with
#    libFuzzer is found) configures THIS folder as its own small project with clang in
#    <build>/fuzz, building only the parser sources it needs, and registers one ctest per target
#    (label fuzz) that runs it for D3P_FUZZ_SECONDS on its committed corpus (fuzz/ci.cmake).
#  - a whole instrumented tree, for long runs:
#      cmake -S . -B build-fuzz -DCMAKE_C_COMPILER=clang -DCMAKE_CXX_COMPILER=clang++ \
#            -DD3P_BUILD_FUZZERS=ON -DD3P_WITH_TORCH=OFF -DD3P_BUILD_TESTS=OFF
#    (the root adds -fsanitize=fuzzer-no-link,address to every target there; ctest -L fuzz).
if(CMAKE_SOURCE_DIR STREQUAL CMAKE_CURRENT_SOURCE_DIR)
  cmake_minimum_required(VERSION 3.20)
  project(d3p_fuzz LANGUAGES C CXX)
  set(CMAKE_CXX_STANDARD 17)
  set(CMAKE_CXX_STANDARD_REQUIRED ON)
  if(NOT CMAKE_BUILD_TYPE)
    set(CMAKE_BUILD_TYPE Release)
  endif()
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "fuzz/: libFuzzer needs clang (configure with CMAKE_CXX_COMPILER=clang++)")
  endif()
  set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
  enable_testing()
  find_package(Threads REQUIRED)
  find_package(PkgConfig REQUIRED)
  pkg_check_modules(ZSTD REQUIRED IMPORTED_TARGET libzstd)
  pkg_check_modules(LZ4 REQUIRED IMPORTED_TARGET liblz4)
  find_package(BZip2 REQUIRED)
  find_package(SQLite3 REQUIRED)
  find_package(yaml-cpp REQUIRED)
  find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs)
  find_package(PNG REQUIRED)
  find_package(ZLIB REQUIRED)
  find_package(nlohmann_json REQUIRED)
  pkg_check_modules(BLOSC REQUIRED IMPORTED_TARGET blosc)
  get_filename_component(D3P_ROOT ${CMAKE_CURRENT_SOURCE_DIR}/.. ABSOLUTE)
  set(D3P_FUZZ_FLAGS -fsanitize=fuzzer-no-link,address -fno-omit-frame-pointer -g)
  # The parsers only: containers, codecs, message decoders, raw-image checks.
  set(P ${D3P_ROOT}/ingest)
  set(I ${D3P_ROOT}/interop)
  add_library(d3p_fuzz_parsers STATIC ${I}/codec.cc ${P}/recording.cc ${P}/mcap.cc
              ${P}/rosbag2.cc ${P}/rosbag1.cc ${P}/messages.cc ${P}/image.cc ${I}/png.cc
              ${I}/pickle.cc ${I}/zarr_array.cc ${I}/zarr_store.cc
              ${D3P_ROOT}/base/files.cc)
  target_compile_options(d3p_fuzz_parsers PRIVATE ${D3P_FUZZ_FLAGS})
  target_include_directories(d3p_fuzz_parsers PUBLIC ${D3P_ROOT} PRIVATE ${OpenCV_INCLUDE_DIRS})
  target_link_libraries(d3p_fuzz_parsers PRIVATE Threads::Threads PkgConfig::ZSTD PkgConfig::LZ4
                        BZip2::BZip2 SQLite::SQLite3 yaml-cpp PNG::PNG ${OpenCV_LIBS}
                        PkgConfig::BLOSC ZLIB::ZLIB nlohmann_json::nlohmann_json)
  set(D3P_FUZZ_PARSERS d3p_fuzz_parsers)
  # The parquet reader (interop/parquet*.cc, thrift*.cc) and the codecs it links.
  find_library(SNAPPY_LIBRARY snappy REQUIRED)
  find_path(SNAPPY_INCLUDE_DIR snappy.h REQUIRED)
  file(GLOB _parquet ${D3P_ROOT}/interop/parquet*.cc ${D3P_ROOT}/interop/thrift*.cc)
  # interop/codec.cc: the one zlib inflate (GZIP pages) and the chunk codecs beside it.
  add_library(d3p_fuzz_parquet STATIC ${_parquet} ${I}/codec.cc ${D3P_ROOT}/base/files.cc
              ${D3P_ROOT}/base/atomic.cc)
  target_compile_options(d3p_fuzz_parquet PRIVATE ${D3P_FUZZ_FLAGS})
  target_include_directories(d3p_fuzz_parquet PUBLIC ${D3P_ROOT} PRIVATE ${SNAPPY_INCLUDE_DIR})
  target_link_libraries(d3p_fuzz_parquet PRIVATE ${SNAPPY_LIBRARY} PkgConfig::ZSTD PkgConfig::LZ4
                        BZip2::BZip2 ZLIB::ZLIB)
  set(D3P_FUZZ_PARQUET d3p_fuzz_parquet)
  # The video reader (interop/video*.cc) over FFmpeg's libraries (not instrumented).
  pkg_check_modules(FFMPEG REQUIRED IMPORTED_TARGET libavformat libavcodec libswscale libavutil)
  add_library(d3p_fuzz_video STATIC ${I}/video.cc ${I}/video_reader.cc ${D3P_ROOT}/base/files.cc
              ${D3P_ROOT}/base/atomic.cc ${D3P_ROOT}/base/timing.cc)
  target_compile_options(d3p_fuzz_video PRIVATE ${D3P_FUZZ_FLAGS})
  target_include_directories(d3p_fuzz_video PUBLIC ${D3P_ROOT})
  target_link_libraries(d3p_fuzz_video PRIVATE PkgConfig::FFMPEG Threads::Threads)
  set(D3P_FUZZ_VIDEO d3p_fuzz_video)
  # The LeRobot reader's metadata (interop/lerobot_read.cc) over the parquet and video libraries.
  add_library(d3p_fuzz_lerobot STATIC ${I}/lerobot_read.cc ${I}/lerobot_util.cc
              ${I}/natural_order.cc)
  target_compile_options(d3p_fuzz_lerobot PRIVATE ${D3P_FUZZ_FLAGS})
  target_include_directories(d3p_fuzz_lerobot PUBLIC ${D3P_ROOT})
  target_link_libraries(d3p_fuzz_lerobot PRIVATE d3p_fuzz_parquet d3p_fuzz_video
                        nlohmann_json::nlohmann_json)
  set(D3P_FUZZ_LEROBOT d3p_fuzz_lerobot d3p_fuzz_parquet d3p_fuzz_video)
else()
  set(D3P_FUZZ_FLAGS)
  set(D3P_FUZZ_PARSERS d3p::ingest)
  set(D3P_FUZZ_PARQUET d3p::interop)
  set(D3P_FUZZ_VIDEO d3p::interop)
  set(D3P_FUZZ_LEROBOT d3p::interop)
  set(D3P_ROOT ${PROJECT_SOURCE_DIR})
endif()

set(FUZZ_SECONDS 10 CACHE STRING "seconds each fuzz target runs under ctest")
foreach(t mcap ros1 cdr db3 pickle png zarr)
  add_executable(fuzz_${t} fuzz_${t}.cc)
  target_compile_options(fuzz_${t} PRIVATE ${D3P_FUZZ_FLAGS})
  target_link_libraries(fuzz_${t} PRIVATE ${D3P_FUZZ_PARSERS} -fsanitize=fuzzer,address)
  target_include_directories(fuzz_${t} PRIVATE ${D3P_ROOT} ${OpenCV_INCLUDE_DIRS})
  # New inputs go to a fresh scratch folder (the first one), never into the committed corpus.
  add_test(NAME fuzz_${t}
           COMMAND bash -c "rm -rf scratch_${t} && mkdir -p scratch_${t} && exec $<TARGET_FILE:fuzz_${t}> -max_total_time=${FUZZ_SECONDS} -rss_limit_mb=2560 -timeout=30 -artifact_prefix=crash_${t}- scratch_${t} ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${t}"
           WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
  set_tests_properties(fuzz_${t} PROPERTIES LABELS fuzz)
endforeach()

# The parquet reader, the MP4 (video) reader and the LeRobot metadata: their own libraries
# (interop/ is not among the ingest parsers).
foreach(t parquet mp4 lerobot_meta)
  add_executable(fuzz_${t} fuzz_${t}.cc)
  target_compile_options(fuzz_${t} PRIVATE ${D3P_FUZZ_FLAGS})
  target_include_directories(fuzz_${t} PRIVATE ${D3P_ROOT})
  add_test(NAME fuzz_${t}
           COMMAND bash -c "rm -rf scratch_${t} && mkdir -p scratch_${t} && exec $<TARGET_FILE:fuzz_${t}> -max_total_time=${FUZZ_SECONDS} -rss_limit_mb=2560 -timeout=30 -artifact_prefix=crash_${t}- scratch_${t} ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${t}"
           WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
  set_tests_properties(fuzz_${t} PROPERTIES LABELS fuzz)
endforeach()
target_link_libraries(fuzz_parquet PRIVATE ${D3P_FUZZ_PARQUET} -fsanitize=fuzzer,address)
target_link_libraries(fuzz_mp4 PRIVATE ${D3P_FUZZ_VIDEO} -fsanitize=fuzzer,address)
target_link_libraries(fuzz_lerobot_meta PRIVATE ${D3P_FUZZ_LEROBOT} -fsanitize=fuzzer,address)
