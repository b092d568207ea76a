// d3p._d3p.BatchStream: train::BatchStream, the training loader's batches as numpy arrays that
// own the C++ buffers.
#include <pybind11/stl.h>

#include <string>
#include <utility>

#include "python/arrays.h"
#include "train/batches.h"
#include "train/config.h"

namespace d3p::python::internal {

using namespace pybind11::literals;

namespace {

class Stream {
 public:
  // `yaml`: TrainConfig keys (docs/train.md) onto the defaults, 'preset: NAME' first.
  Stream(const std::string& yaml, int64_t first_step, int64_t last_step) {
    train::TrainConfig c;
    train::ApplyYaml(yaml, "d3p.Loader", &c);
    train::ValidateConfig(c);
    py::gil_scoped_release release;
    stream_ = std::make_unique<train::BatchStream>(c, first_step, last_step);
  }

  py::dict Next() {
    train::HostBatch b;
    {
      py::gil_scoped_release release;
      b = stream_->Next();
    }
    const train::BatchShape& s = stream_->shape();
    const py::ssize_t n = b.b, v = s.views, px = s.size, l = s.chunk;
    py::dict d;
    d["step"] = b.step;
    d["cursor"] = b.cursor;
    d["windows"] = Own(std::move(b.windows), {n});
    d["images"] = Own(std::move(b.images), {n, 2, v, 3, px, px});
    if (!b.aug.empty()) d["aug"] = Own(std::move(b.aug), {n, 2, v, 3, px, px});
    if (s.history > 0) d["history"] = Own(std::move(b.history), {n, 2, s.history, v, 3, px, px});
    d["qpos"] = Own(std::move(b.qpos), {n, 2, s.qpos_dim});
    d["action"] = Own(std::move(b.action), {n, 2, l, s.action_dim});
    d["pad"] = Own(std::move(b.pad), {n, 2, l});
    return d;
  }

  const train::BatchStream& stream() const { return *stream_; }

 private:
  std::unique_ptr<train::BatchStream> stream_;
};

}  // namespace

void BindLoader(py::module_& m) {
  py::class_<Stream>(m, "BatchStream", "train::BatchStream: the training loader's batches.")
      .def(py::init<const std::string&, int64_t, int64_t>(), py::arg("config_yaml"),
           py::arg("first_step") = 0, py::arg("last_step") = 0)
      .def("next", &Stream::Next, "The next step's batch (IndexError past the last step).")
      .def_property_readonly("next_step", [](const Stream& s) { return s.stream().next_step(); })
      .def_property_readonly("last_step", [](const Stream& s) { return s.stream().last_step(); })
      .def_property_readonly("num_windows",
                             [](const Stream& s) { return s.stream().num_windows(); })
      .def_property_readonly("cameras", [](const Stream& s) { return s.stream().cameras(); })
      .def_property_readonly("shape",
                             [](const Stream& s) {
                               const train::BatchShape& b = s.stream().shape();
                               return py::dict("views"_a = b.views, "size"_a = b.size,
                                               "qpos_dim"_a = b.qpos_dim,
                                               "action_dim"_a = b.action_dim, "chunk"_a = b.chunk,
                                               "history"_a = b.history);
                             })
      .def_property_readonly("normalizer",
                             [](const Stream& s) {
                               return Normalizers(s.stream().qpos_normalizer(),
                                                  s.stream().action_normalizer());
                             })
      .def_property_readonly(
          "config_yaml", [](const Stream& s) { return train::ConfigToYaml(s.stream().config()); });
}

}  // namespace d3p::python::internal
