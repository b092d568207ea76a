# import d3p (python/): test_d3p.py under pytest (python3-pytest) or else unittest, with
# Debian's Python, the built package on PYTHONPATH and d3p's filter plugin for h5py.
execute_process(COMMAND ${Python3_EXECUTABLE} -c "import pytest" RESULT_VARIABLE D3P_NO_PYTEST
                OUTPUT_QUIET ERROR_QUIET)
if(D3P_NO_PYTEST EQUAL 0)
  set(D3P_PY_RUNNER -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/test_d3p.py)
else()
  set(D3P_PY_RUNNER -m unittest -v test_d3p)
endif()
add_test(NAME python_module
         COMMAND ${CMAKE_COMMAND} -E env PYTHONPATH=${CMAKE_BINARY_DIR}/python
                 HDF5_PLUGIN_PATH=${D3P_PLUGIN_DIR} PYTHONDONTWRITEBYTECODE=1 D3P=$<TARGET_FILE:d3p>
                 D3P_TEST_DIR=${CMAKE_CURRENT_BINARY_DIR} ${Python3_EXECUTABLE} ${D3P_PY_RUNNER}
         WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR})
set_tests_properties(python_module PROPERTIES LABELS "python;judge" TIMEOUT 300)
