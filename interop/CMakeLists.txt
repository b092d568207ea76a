# d3p::interop: the field's dataset formats both ways (docs/interop.md). A compact parquet
# reader and writer (thrift compact protocol, PLAIN / RLE_DICTIONARY, levels, snappy / zstd /
# gzip), video through FFmpeg's libraries (libavformat, libavcodec, libswscale), and LeRobot
# v3.0 / v2.1 datasets on top of both. Each part's sources are listed in its own .cmake file
# next to this one so that the parts can be built and reviewed apart.
set(D3P_INTEROP_SOURCES "")
include(${CMAKE_CURRENT_SOURCE_DIR}/sources.cmake)
d3p_module(interop
  SOURCES ${D3P_INTEROP_SOURCES}
  PUBLIC_DEPS d3p::dataset
  PRIVATE_DEPS d3p::base nlohmann_json::nlohmann_json Threads::Threads PkgConfig::ZSTD
               PkgConfig::FFMPEG ${SNAPPY_LIBRARY} ZLIB::ZLIB)
target_include_directories(d3p_interop PRIVATE ${SNAPPY_INCLUDE_DIR})
