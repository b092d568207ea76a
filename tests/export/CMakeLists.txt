if(D3P_WITH_TORCH)
  d3p_test(export SOURCES runtime_math_test.cc bundle_test.cc policy_test.cc distill_test.cc
           DEPS d3p_export_core d3p::export d3p::train d3p::dataset ${TORCH_LIBRARIES})
  target_include_directories(export_test SYSTEM PRIVATE ${TORCH_INCLUDE_DIRS})
else()
  d3p_test(export SOURCES runtime_math_test.cc DEPS d3p_export_core)
endif()
if(D3P_WITH_TORCH)
  add_test(NAME export_cli COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli_test.sh $<TARGET_FILE:d3p>
           ${CMAKE_CURRENT_BINARY_DIR}/cli ${D3P_PLUGIN_DIR})
  set_tests_properties(export_cli PROPERTIES LABELS "export;judge")
  add_executable(export_onnx_reference onnx_reference.cc)
  target_link_libraries(export_onnx_reference PRIVATE d3p::export d3p::train ${TORCH_LIBRARIES}
                        nlohmann_json::nlohmann_json)
  target_include_directories(export_onnx_reference SYSTEM PRIVATE ${TORCH_INCLUDE_DIRS})
  add_test(NAME export_onnx_judges
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/onnx_test.sh $<TARGET_FILE:d3p>
                   $<TARGET_FILE:export_onnx_reference> ${CMAKE_CURRENT_BINARY_DIR}/onnx
                   ${PROJECT_SOURCE_DIR})
  set_tests_properties(export_onnx_judges PROPERTIES LABELS "export;judge")
endif()
