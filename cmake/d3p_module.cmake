# d3p_module(NAME SOURCES ... [PUBLIC_DEPS ...] [PRIVATE_DEPS ...])
# Defines library d3p_NAME with alias d3p::NAME; the repository root is its include root, so
# users write #include "NAME/NAME.h".
function(d3p_module name)
  cmake_parse_arguments(M "" "" "SOURCES;PUBLIC_DEPS;PRIVATE_DEPS" ${ARGN})
  add_library(d3p_${name} STATIC ${M_SOURCES})
  add_library(d3p::${name} ALIAS d3p_${name})
  target_include_directories(d3p_${name} PUBLIC ${PROJECT_SOURCE_DIR})
  target_link_libraries(d3p_${name} PUBLIC ${M_PUBLIC_DEPS} PRIVATE ${M_PRIVATE_DEPS})
  target_compile_definitions(d3p_${name} PRIVATE D3P_VERSION="${PROJECT_VERSION}")
endfunction()

# d3p_test(MODULE SOURCES ... DEPS ...): one GoogleTest executable per module, labelled MODULE.
function(d3p_test module)
  cmake_parse_arguments(T "" "" "SOURCES;DEPS" ${ARGN})
  # tests/support/test_main.cc, not GTest::gtest_main: each test process gets its own
  # temporary folder, removed when its tests pass.
  add_executable(${module}_test ${T_SOURCES} ${PROJECT_SOURCE_DIR}/tests/support/test_main.cc)
  target_link_libraries(${module}_test PRIVATE ${T_DEPS} GTest::gtest)
  target_compile_definitions(${module}_test PRIVATE
    D3P_SOURCE_DIR="${PROJECT_SOURCE_DIR}" D3P_BINARY_DIR="${CMAKE_BINARY_DIR}")
  gtest_discover_tests(${module}_test PROPERTIES LABELS ${module} DISCOVERY_TIMEOUT 60)
endfunction()
