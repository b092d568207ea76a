add_executable(d3p main.cc cli.cc synth.cc info.cc validate.cc stats.cc split.cc merge.cc
               bench_loader.cc augment_preview.cc bench_augment.cc
               ingest.cc topics.cc bench_ingest.cc)
target_sources(d3p PRIVATE lint.cc filter.cc bench_lint.cc)  # d3p lint, filter, bench lint
target_sources(d3p PRIVATE mapping_flags.cc record.cc replay_dds.cc bench_record.cc)
target_link_libraries(d3p PRIVATE d3p::record)
target_include_directories(d3p PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(d3p PRIVATE d3p::augment)
set_source_files_properties(bench_augment.cc PROPERTIES COMPILE_DEFINITIONS
  D3P_AUGMENT_PEER="${PROJECT_SOURCE_DIR}/bench/peers/torchvision_augment.py")
target_link_libraries(d3p PRIVATE d3p::dataset d3p::ingest CLI11::CLI11 nlohmann_json::nlohmann_json)
target_link_libraries(d3p PRIVATE yaml-cpp d3p::base)  # ingest --map; SameFile
target_sources(d3p PRIVATE sim_cmd.cc bench_sim.cc)
target_link_libraries(d3p PRIVATE d3p::sim)
target_sources(d3p PRIVATE view.cc)  # d3p view
target_link_libraries(d3p PRIVATE d3p::view)
target_sources(d3p PRIVATE convert.cc bench_convert.cc)  # d3p convert, bench convert
target_sources(d3p PRIVATE bench_append.cc)  # d3p bench append
target_link_libraries(d3p PRIVATE d3p::interop)
if(D3P_WITH_TORCH)
  target_sources(d3p PRIVATE train.cc distill.cc bench_train.cc sim_eval.cc)
  target_sources(d3p PRIVATE deploy.cc)  # d3p serve, sim robot
  target_link_libraries(d3p PRIVATE d3p::train)
  target_sources(d3p PRIVATE export.cc infer.cc bench_infer.cc policy_flags.cc)
  target_sources(d3p PRIVATE study.cc)  # d3p study
  target_link_libraries(d3p PRIVATE d3p::export d3p::study d3p::deploy)
  target_compile_definitions(d3p PRIVATE D3P_WITH_TORCH=1 D3P_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endif()
