# d3p::ingest: recordings (MCAP, rosbag2, ROS 1) and the foreign dataset formats of d3p::interop
# (interop/foreign.h, adapted in foreign_source.cc) -> a dataset; synchronisation, sharding and
# --update. Decompression and the PNG decoder are interop's (interop/codec.h, interop/image.h).
d3p_module(ingest
  SOURCES ingest.cc defaults.cc formats.cc foreign_source.cc sha256.cc shard.cc bench.cc
          recording.cc mcap.cc rosbag2.cc rosbag1.cc messages.cc image.cc sync.cc
          recording_source.cc topics.cc mcap_writer.cc
  PUBLIC_DEPS d3p::dataset
  PRIVATE_DEPS d3p::base d3p::interop nlohmann_json::nlohmann_json Threads::Threads PkgConfig::ZSTD
               SQLite::SQLite3 yaml-cpp ${OpenCV_LIBS})
target_include_directories(d3p_ingest PRIVATE ${OpenCV_INCLUDE_DIRS})
target_sources(d3p_ingest PRIVATE mapping_file.cc)  # --map files (ApplyMapFile)
