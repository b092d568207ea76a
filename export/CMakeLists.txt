# The torch-free part of the runtime (aggregation, smoothing, safetensors): built and tested
# with or without LibTorch.
add_library(d3p_export_core STATIC aggregate.cc savgol.cc safetensors.cc options.cc actions.cc)
target_include_directories(d3p_export_core PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(d3p_export_core PUBLIC d3p::model_config PRIVATE d3p::base Eigen3::Eigen nlohmann_json::nlohmann_json)

# d3p::export -- the bundle, the Policy runtime (Alg. 2), replay, bench and the ONNX writer.
# LibTorch, OpenCV and onnx/protobuf stay PRIVATE; export/export.h includes no torch.
if(D3P_WITH_TORCH)
  d3p_module(export
    SOURCES bundle.cc sampler.cc policy.cc replay.cc bench.cc onnx.cc
    PUBLIC_DEPS d3p_export_core
    PRIVATE_DEPS d3p::model d3p::train d3p::base d3p::dataset d3p::augment ${TORCH_LIBRARIES} onnx onnx_proto
                 protobuf::libprotobuf opencv_core opencv_imgproc nlohmann_json::nlohmann_json)
  target_include_directories(d3p_export SYSTEM PRIVATE ${TORCH_INCLUDE_DIRS})
endif()
