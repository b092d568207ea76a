# CLI tests: shell and Python judges run against build/bin/d3p.
add_test(NAME cli_contract COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli_test.sh $<TARGET_FILE:d3p>
         ${CMAKE_BINARY_DIR})
set_tests_properties(cli_contract PROPERTIES LABELS tools)
add_test(NAME h5py_reads_d3p_files
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/h5py_test.sh $<TARGET_FILE:d3p> ${CMAKE_BINARY_DIR}
                 ${PROJECT_SOURCE_DIR})
set_tests_properties(h5py_reads_d3p_files PROPERTIES LABELS "tools;judge")
add_test(NAME golden_info
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/golden_test.sh $<TARGET_FILE:d3p> ${CMAKE_BINARY_DIR}
                 ${PROJECT_SOURCE_DIR})
set_tests_properties(golden_info PROPERTIES LABELS tools)
add_executable(pattern_writer pattern_writer.cc)
target_link_libraries(pattern_writer PRIVATE d3p::dataset)
add_test(NAME startup_split COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/startup_test.sh
         $<TARGET_FILE:d3p> ${CMAKE_BINARY_DIR})
set_tests_properties(startup_split PROPERTIES LABELS tools)
