// The extension d3p._d3p (pybind11): the module and d3p's errors as Python exceptions.
#include <pybind11/pybind11.h>

#include <stdexcept>

#include "python/arrays.h"

namespace d3p::python::internal {

// d3p throws std::runtime_error for failures (unreadable or damaged files: d3p.Error, a
// RuntimeError), std::invalid_argument for bad input (d3p.ConfigError, both a d3p.Error and a
// ValueError) and std::out_of_range for a bad index (IndexError), each with its one-line message.
void BindErrors(py::module_& m) {
  static PyObject* error = PyErr_NewExceptionWithDoc(
      "d3p.Error", "A d3p failure: the one-line message names the file and the object.",
      PyExc_RuntimeError, nullptr);
  PyObject* bases = PyTuple_Pack(2, error, PyExc_ValueError);
  static PyObject* config_error = PyErr_NewExceptionWithDoc(
      "d3p.ConfigError", "Input d3p refuses (a bad option, key, camera or shape).", bases, nullptr);
  Py_DECREF(bases);
  m.add_object("Error", py::handle(error));
  m.add_object("ConfigError", py::handle(config_error));
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const py::builtin_exception& e) {  // pybind11's own (a runtime_error)
      e.set_error();
    } catch (const std::out_of_range& e) {
      PyErr_SetString(PyExc_IndexError, e.what());
    } catch (const std::invalid_argument& e) {
      PyErr_SetString(config_error, e.what());
    } catch (const std::runtime_error& e) {
      PyErr_SetString(error, e.what());
    }
  });
}

}  // namespace d3p::python::internal

PYBIND11_MODULE(_d3p, m) {
  namespace x = d3p::python::internal;
  m.doc() = "d3p's datasets, training loader and policy runtime (the C++ library, bound)";
  x::BindErrors(m);
  x::BindDataset(m);
  x::BindLoader(m);
  x::BindPolicy(m);
}
