d3p_test(dataset
  SOURCES writer_test.cc reader_test.cc stats_test.cc splits_test.cc validate_test.cc
          merge_test.cc hdf5_test.cc
  DEPS d3p::dataset HDF5::HDF5)
