# Sim-demo ingest: inputs written by python3 + numpy/h5py/OpenCV (fixtures.py), outputs judged
# by h5py through d3p's zstd filter plugin.
d3p_test(ingest_sim
  SOURCES pickle_test.cc rlbench_test.cc hdf5_sources_test.cc
  DEPS d3p::ingest d3p::dataset)
target_include_directories(ingest_sim_test PRIVATE ${PROJECT_SOURCE_DIR})
target_compile_definitions(ingest_sim_test PRIVATE
  D3P_SIM_FIXTURES="${CMAKE_CURRENT_SOURCE_DIR}/fixtures.py")
add_dependencies(ingest_sim_test d3p_h5zstd)
