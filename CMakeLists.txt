cmake_minimum_required(VERSION 3.20)
project(d3p VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

option(D3P_WITH_TORCH "Build train/ and export/ (needs LibTorch)" ON)
option(D3P_BUILD_TESTS "Build the GoogleTest suites" ON)
option(D3P_WERROR "Treat warnings as errors" OFF)

add_compile_options(-Wall -Wextra)
if(D3P_WERROR)
  add_compile_options(-Werror)
endif()

set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
set(D3P_PLUGIN_DIR ${CMAKE_BINARY_DIR}/hdf5-plugins)

# ---- dependencies, all in one block ----
find_package(Threads REQUIRED)
find_package(HDF5 REQUIRED COMPONENTS C)
find_package(PkgConfig REQUIRED)
pkg_check_modules(ZSTD REQUIRED IMPORTED_TARGET libzstd)
find_package(nlohmann_json REQUIRED)
find_package(CLI11 REQUIRED)
if(D3P_BUILD_TESTS)
  find_package(GTest REQUIRED)
  enable_testing()
endif()

include(cmake/d3p_module.cmake)

# ---- modules, in dependency order ----
add_subdirectory(dataset)
add_subdirectory(ingest)
add_subdirectory(tools)
if(D3P_BUILD_TESTS)
  add_subdirectory(tests)
endif()
