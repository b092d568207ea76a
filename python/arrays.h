// Internal: numpy arrays that own a C++ buffer (no copy), and the module's parts.
#pragma once

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "model/config.h"

namespace d3p::python::internal {

namespace py = pybind11;

// A C-contiguous numpy array of `shape` over the moved-in buffer, which a capsule frees when
// the array (and every view of it) is gone. `dtype` "" = T's. Throws std::logic_error when the
// shape's element count is not the buffer's.
template <typename T>
py::array Own(std::vector<T>&& values, const std::vector<py::ssize_t>& shape,
              const char* dtype = "") {
  py::ssize_t count = 1;
  for (py::ssize_t d : shape) count *= d;
  if (count != static_cast<py::ssize_t>(values.size()))
    throw std::logic_error("d3p python: buffer of " + std::to_string(values.size()) +
                           " values for a shape of " + std::to_string(count));
  auto* heap = new std::vector<T>(std::move(values));
  py::capsule owner(heap, [](void* p) { delete static_cast<std::vector<T>*>(p); });
  const py::dtype type = *dtype ? py::dtype(dtype) : py::dtype::of<T>();
  return py::array(type, shape, heap->data(), owner);
}

// {"qpos": {"center", "range"}, "action": {...}}: [D] float32 arrays.
py::dict Normalizers(const model::Normalizer& qpos, const model::Normalizer& action);

void BindErrors(py::module_& m);   // d3p.Error, d3p.ConfigError and the translator
void BindDataset(py::module_& m);  // Reader, info_json
void BindLoader(py::module_& m);   // BatchStream
void BindPolicy(py::module_& m);   // Policy

}  // namespace d3p::python::internal
