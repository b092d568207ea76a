# The d3p command is three executables (tools/main.cc, docs/architecture.md "Start-up"): `d3p`
# runs the dataset commands and execs `d3p-io` or `d3p-all` for the rest, so the commands that
# need neither LibTorch nor FFmpeg start without loading them. Each command's object files are
# built once and linked into every executable that runs it.

# The dataset commands: HDF5, zstd, CLI11 (d3p, d3p-io for cli.cc, d3p-all).
add_library(d3p_cli_dataset OBJECT cli.cc synth.cc info.cc validate.cc stats.cc split.cc lint.cc
            filter.cc)
target_include_directories(d3p_cli_dataset PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(d3p_cli_dataset PUBLIC d3p::dataset d3p::base CLI11::CLI11
                      nlohmann_json::nlohmann_json)

# Recordings, foreign formats, DDS, the viewer (d3p-io, d3p-all).
add_library(d3p_cli_io OBJECT ingest.cc topics.cc merge.cc mapping_flags.cc record.cc
            replay_dds.cc view.cc convert.cc augment_preview.cc)
target_include_directories(d3p_cli_io PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(d3p_cli_io PUBLIC d3p::dataset d3p::ingest d3p::record d3p::view
                      d3p::interop d3p::augment d3p::base yaml-cpp CLI11::CLI11
                      nlohmann_json::nlohmann_json)

add_executable(d3p main.cc)
target_compile_definitions(d3p PRIVATE D3P_TIER=0)
target_include_directories(d3p PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(d3p PRIVATE d3p_cli_dataset)

add_executable(d3p_io main.cc)
set_target_properties(d3p_io PROPERTIES OUTPUT_NAME d3p-io)
target_compile_definitions(d3p_io PRIVATE D3P_TIER=1)
target_include_directories(d3p_io PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(d3p_io PRIVATE d3p_cli_dataset d3p_cli_io)

add_executable(d3p_all main.cc bench_loader.cc bench_augment.cc bench_ingest.cc bench_lint.cc
               bench_record.cc sim_cmd.cc bench_sim.cc bench_convert.cc bench_append.cc)
set_target_properties(d3p_all PROPERTIES OUTPUT_NAME d3p-all)
target_compile_definitions(d3p_all PRIVATE D3P_TIER=2)
target_include_directories(d3p_all PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(d3p_all PRIVATE d3p_cli_dataset d3p_cli_io d3p::sim)
set_source_files_properties(bench_augment.cc PROPERTIES COMPILE_DEFINITIONS
  D3P_AUGMENT_PEER="${PROJECT_SOURCE_DIR}/bench/peers/torchvision_augment.py")
if(D3P_WITH_TORCH)
  target_sources(d3p_all PRIVATE train.cc distill.cc bench_train.cc sim_eval.cc)
  target_sources(d3p_all PRIVATE export.cc infer.cc bench_infer.cc policy_flags.cc)
  target_sources(d3p_all PRIVATE study.cc)  # d3p study
  target_sources(d3p_all PRIVATE deploy.cc)  # d3p serve, sim robot
  target_link_libraries(d3p_all PRIVATE d3p::train d3p::export d3p::study d3p::deploy)
  target_compile_definitions(d3p_all PRIVATE D3P_WITH_TORCH=1 D3P_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endif()
# Building (or depending on) `d3p` builds the executables it hands commands to.
add_dependencies(d3p d3p_io d3p_all)
