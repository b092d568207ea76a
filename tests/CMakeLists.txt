include(GoogleTest)
add_subdirectory(dataset)
add_subdirectory(augment)
add_subdirectory(export)
add_subdirectory(tools)
add_test(NAME include_rules COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/lint/include_rules.sh
         ${PROJECT_SOURCE_DIR})
set_tests_properties(include_rules PROPERTIES LABELS lint)
