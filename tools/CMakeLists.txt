add_executable(d3p main.cc cli.cc synth.cc info.cc validate.cc stats.cc split.cc merge.cc
               bench_loader.cc
               ingest.cc)
target_include_directories(d3p PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(d3p PRIVATE d3p::dataset d3p::ingest CLI11::CLI11 nlohmann_json::nlohmann_json)
if(D3P_WITH_TORCH)
  target_sources(d3p PRIVATE train.cc bench_train.cc)
  target_link_libraries(d3p PRIVATE d3p::train)
  target_compile_definitions(d3p PRIVATE D3P_WITH_TORCH=1 D3P_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endif()
