# Parquet (interop/parquet*.cc, thrift*.cc): unit tests (round trips through the writer and the
# reader for every type and codec, hand-made hostile files), and DuckDB as the judge both ways
# (npm @duckdb/node-api, installed once by the `interop_npm` fixture that other interop tests
# may share).
d3p_test(interop_parquet
  SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/parquet_test.cc ${CMAKE_CURRENT_SOURCE_DIR}/parquet_hostile_test.cc
  DEPS d3p::interop)
add_executable(interop_parquet_tool ${CMAKE_CURRENT_SOURCE_DIR}/parquet_tool.cc)
target_link_libraries(interop_parquet_tool PRIVATE d3p::interop)

if(NOT TEST interop_npm_setup)
  add_test(NAME interop_npm_setup
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/parquet_npm_setup.sh ${INTEROP_NPM})
  set_tests_properties(interop_npm_setup PROPERTIES FIXTURES_SETUP interop_npm LABELS interop
                       TIMEOUT 600)
endif()
add_test(NAME interop_parquet_duckdb
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/parquet_judge.sh $<TARGET_FILE:interop_parquet_tool>
                 ${CMAKE_CURRENT_SOURCE_DIR} ${INTEROP_NPM} ${CMAKE_BINARY_DIR}/interop-parquet-judge)
set_tests_properties(interop_parquet_duckdb PROPERTIES FIXTURES_REQUIRED interop_npm
                     LABELS "interop;judge" TIMEOUT 300)
