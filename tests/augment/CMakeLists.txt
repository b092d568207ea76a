d3p_test(augment
  SOURCES draw_test.cc noise_test.cc warp_test.cc preview_test.cc
  DEPS d3p::augment d3p::dataset opencv_core opencv_imgproc opencv_imgcodecs)
target_include_directories(augment_test SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
add_test(NAME augment_preview_cli
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/preview_cli_test.sh $<TARGET_FILE:d3p> ${CMAKE_BINARY_DIR})
set_tests_properties(augment_preview_cli PROPERTIES LABELS "augment;judge")
