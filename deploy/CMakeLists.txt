# d3p::deploy: `d3p serve` (a bundle as a ROS 2 node) and `d3p sim robot` (a sim task as a ROS 2
# robot), over record/dds.h.
d3p_module(deploy
  SOURCES sampler.cc serve.cc sim_robot.cc
  PUBLIC_DEPS d3p::export d3p::sim
  PRIVATE_DEPS d3p::base d3p::ingest d3p::record nlohmann_json::nlohmann_json)
