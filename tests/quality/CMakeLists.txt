# d3p lint / d3p filter (issue 17): unit tests, and judges on files with planted defects written
# by h5py (planted.py) through d3p's zstd plugin.
d3p_test(quality SOURCES lint_test.cc filter_test.cc DEPS d3p::dataset)
foreach(judge lint filter)
  add_test(NAME quality_${judge}_planted
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/${judge}_test.sh $<TARGET_FILE:d3p>
                   ${CMAKE_BINARY_DIR})
  set_tests_properties(quality_${judge}_planted PROPERTIES LABELS "quality;judge" TIMEOUT 120)
endforeach()
