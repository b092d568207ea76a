include(GoogleTest)
add_subdirectory(base)
add_subdirectory(dataset)
add_subdirectory(interop/foreign)  # RLBench, robomimic, ALOHA, D3P HDF5 sources
add_subdirectory(interop/zarr)
add_subdirectory(interop)  # parquet, video, LeRobot
add_subdirectory(ingest)
add_subdirectory(record)
add_subdirectory(augment)
if(D3P_WITH_TORCH)
  add_subdirectory(model)
  add_subdirectory(train)
endif()
add_subdirectory(export)
add_subdirectory(sim)
add_subdirectory(tools)
add_subdirectory(cluster)
add_subdirectory(study)
add_subdirectory(view)  # d3p view
if(D3P_WITH_PYTHON)
  add_subdirectory(python)  # import d3p
endif()
add_subdirectory(deploy)  # d3p serve, d3p sim robot
add_test(NAME include_rules COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/lint/include_rules.sh
         ${PROJECT_SOURCE_DIR})
set_tests_properties(include_rules PROPERTIES LABELS lint)
add_test(NAME format COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/lint/format.sh ${PROJECT_SOURCE_DIR})
set_tests_properties(format PROPERTIES LABELS lint)
