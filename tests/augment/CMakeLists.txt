d3p_test(augment
  SOURCES draw_test.cc noise_test.cc warp_test.cc preview_test.cc
  DEPS d3p::augment d3p::dataset opencv_core opencv_imgproc opencv_imgcodecs)
target_include_directories(augment_test SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
