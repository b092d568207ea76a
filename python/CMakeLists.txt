# d3p's Python module (`import d3p`, docs/python.md): the extension d3p._d3p (pybind11) over the
# public headers of dataset/, train/ and export/, and the pure-Python package d3p/ beside it,
# both in <build>/python/d3p so that PYTHONPATH=<build>/python imports them.
set(D3P_PYTHON_DIR ${CMAKE_BINARY_DIR}/python/d3p)
pybind11_add_module(_d3p MODULE NO_EXTRAS module.cc dataset_binding.cc loader_binding.cc
                    policy_binding.cc)
target_include_directories(_d3p PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(_d3p PRIVATE d3p::dataset d3p::train d3p::export d3p::model)
set_target_properties(_d3p PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${D3P_PYTHON_DIR})
configure_file(d3p/__init__.py ${D3P_PYTHON_DIR}/__init__.py COPYONLY)
