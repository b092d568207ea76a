# The torch-free part of the runtime (aggregation, smoothing, safetensors): built and tested
# with or without LibTorch.
add_library(d3p_export_core STATIC aggregate.cc savgol.cc safetensors.cc)
target_include_directories(d3p_export_core PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(d3p_export_core PRIVATE Eigen3::Eigen nlohmann_json::nlohmann_json)
