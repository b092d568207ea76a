d3p_module(ingest
  SOURCES ingest.cc formats.cc sha256.cc
  PUBLIC_DEPS d3p::dataset
  PRIVATE_DEPS nlohmann_json::nlohmann_json Threads::Threads)
