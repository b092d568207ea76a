# d3p record / replay-dds: unit tests (type table vs idlc's descriptors, the load benchmark on a
# small loopback stream; the MCAP writer is ingest's, tested there) and the loopback judge (two
# processes over DDS; h5py and @mcap/core judge).
d3p_test(record
  SOURCES types_test.cc bench_test.cc append_test.cc
  DEPS d3p::record d3p::ingest CycloneDDS::ddsc)
add_test(NAME record_loopback
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/loopback.sh $<TARGET_FILE:d3p>
                 ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_BINARY_DIR}/ingest-judges
                 ${CMAKE_BINARY_DIR}/record-loopback ${CMAKE_BINARY_DIR}/hdf5-plugins 171)
set_tests_properties(record_loopback PROPERTIES FIXTURES_REQUIRED ingest_npm
                     LABELS "record;judge" TIMEOUT 180)
