d3p_module(augment
  SOURCES draw.cc noise.cc warp.cc preview.cc bench.cc
  PUBLIC_DEPS d3p::base
  PRIVATE_DEPS d3p::dataset nlohmann_json::nlohmann_json
               Eigen3::Eigen opencv_core opencv_imgproc opencv_imgcodecs)
target_include_directories(d3p_augment SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
