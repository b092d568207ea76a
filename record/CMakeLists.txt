# ROS 2 message types from IDL (idlc at build time), compiled into d3p_record.
idlc_generate(TARGET d3p_ros2_idl FILES ros2_types.idl)
d3p_module(record
  SOURCES types.cc dds.cc recorder.cc replay.cc synthetic.cc bench.cc
  PUBLIC_DEPS d3p::ingest
  PRIVATE_DEPS d3p::base d3p_ros2_idl CycloneDDS::ddsc nlohmann_json::nlohmann_json Threads::Threads)
