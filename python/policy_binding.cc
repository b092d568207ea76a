// d3p._d3p.Policy: export_::Policy, the runtime of `d3p infer` (Alg. 2), one query per act().
#include <pybind11/stl.h>

#include <cstring>
#include <string>
#include <utility>

#include "export/policy.h"
#include "python/arrays.h"

namespace d3p::python::internal {

using namespace pybind11::literals;

namespace {

using U8Image = py::array_t<uint8_t, py::array::c_style | py::array::forcecast>;
using Floats = py::array_t<float, py::array::c_style | py::array::forcecast>;

// What a caller needs to build observations and run queries; the bundle's bundle.json has the rest.
py::dict BundleDict(const export_::BundleInfo& b) {
  return py::dict("path"_a = b.path, "system"_a = model::Name(b.system), "cameras"_a = b.cameras,
                  "image_size"_a = b.image_size, "qpos_dim"_a = b.qpos_dim,
                  "action_dim"_a = b.action_dim, "horizon"_a = b.horizon, "chunk"_a = b.chunk,
                  "action_kind"_a = b.action_kind, "action_names"_a = b.action_names);
}

py::dict ResultDict(export_::ActResult&& r) {
  const py::ssize_t l = r.chunk, da = r.action_dim;
  const py::ssize_t sampled = static_cast<py::ssize_t>(r.sampled.size());
  const auto& t = r.timings;
  const py::dict timings("encoder_ms"_a = t.encoder_ms, "dko_ms"_a = t.dko_ms,
                         "fusion_ms"_a = t.fusion_ms, "sampling_ms"_a = t.sampling_ms,
                         "test_loss_ms"_a = t.test_loss_ms, "aggregation_ms"_a = t.aggregation_ms,
                         "total_ms"_a = t.total_ms);
  py::dict d;
  d["horizon"] = r.horizon;
  d["actions"] = Own(std::move(r.actions), {l, da});
  d["unsmoothed"] = Own(std::move(r.unsmoothed), {l, da});
  d["branch"] = Own(std::move(r.branch), {l});
  d["age"] = Own(std::move(r.age), {l});
  d["index"] = Own(std::move(r.index), {l});
  d["sampled"] = r.sampled;
  d["chunks"] = Own(std::move(r.chunks), {sampled, l, da});
  d["losses"] = Own(std::move(r.losses), {sampled});
  d["timings"] = timings;
  return d;
}

class PolicyHandle {
 public:
  PolicyHandle(const std::string& bundle, const export_::PolicyOptions& o) {
    py::gil_scoped_release release;
    policy_ = std::make_unique<export_::Policy>(bundle, o);
  }

  // images: camera name -> [H, W, 3] uint8 RGB; qpos: [Dq] raw.
  py::dict Act(const py::dict& images, const Floats& qpos) {
    export_::Observation obs;
    for (const auto& [key, value] : images) {
      const auto img = py::cast<U8Image>(value);
      export_::CameraImage c;
      c.name = py::cast<std::string>(key);
      if (img.ndim() != 3 || img.shape(2) != 3)
        throw std::invalid_argument("d3p.Policy.act: image '" + c.name +
                                    "' must be [H, W, 3] uint8 RGB");
      c.height = static_cast<int>(img.shape(0));
      c.width = static_cast<int>(img.shape(1));
      c.pixels.assign(img.data(), img.data() + img.size());
      obs.cameras.push_back(std::move(c));
    }
    obs.qpos.assign(qpos.data(), qpos.data() + qpos.size());
    export_::ActResult r;
    {
      py::gil_scoped_release release;
      r = policy_->Act(obs);
    }
    return ResultDict(std::move(r));
  }

  void Reset() { policy_->Reset(); }
  const export_::Policy& policy() const { return *policy_; }

 private:
  std::unique_ptr<export_::Policy> policy_;
};

// PolicyOptions from names, as `d3p infer`'s flags give them.
export_::PolicyOptions Options(const std::string& device, const std::string& branches,
                               const std::string& aggregation, int sampling_steps, int test_samples,
                               double eta, int horizon, int smooth_window, int smooth_order,
                               uint64_t seed, int threads) {
  export_::PolicyOptions o;
  o.device = model::ParseDevice(device);
  o.branches = export_::ParseBranchChoice(branches);
  o.aggregation = export_::ParseAggregation(aggregation);
  o.sampling_steps = sampling_steps;
  o.test_samples = test_samples;
  o.eta = eta;
  o.horizon = horizon;
  o.smooth_window = smooth_window;
  o.smooth_order = smooth_order;
  o.seed = seed;
  o.threads = threads;
  return o;
}

}  // namespace

void BindPolicy(py::module_& m) {
  py::class_<PolicyHandle>(m, "Policy", "export_::Policy: a bundle's runtime (d3p infer).")
      .def(py::init([](const std::string& bundle, const std::string& device,
                       const std::string& branches, const std::string& aggregation,
                       int sampling_steps, int test_samples, double eta, int horizon,
                       int smooth_window, int smooth_order, uint64_t seed, int threads) {
             return std::make_unique<PolicyHandle>(
                 bundle, Options(device, branches, aggregation, sampling_steps, test_samples, eta,
                                 horizon, smooth_window, smooth_order, seed, threads));
           }),
           py::arg("bundle"), py::kw_only(), py::arg("device") = "cpu",
           py::arg("branches") = "auto", py::arg("aggregation") = "authors",
           py::arg("sampling_steps") = 0, py::arg("test_samples") = 0, py::arg("eta") = 0.97,
           py::arg("horizon") = 0, py::arg("smooth_window") = -1, py::arg("smooth_order") = 2,
           py::arg("seed") = 0, py::arg("threads") = 0)
      .def("act", &PolicyHandle::Act, py::arg("images"), py::arg("qpos"),
           "One query: the plan `actions` [l, Da] (execute the first `horizon` rows), its "
           "`branch` per row, this query's `chunks` and test-time `losses`, `timings` (ms).")
      .def("reset", &PolicyHandle::Reset, "A new episode (the noise restarts at the seed).")
      .def_property_readonly("info",
                             [](const PolicyHandle& p) { return BundleDict(p.policy().info()); });
}

}  // namespace d3p::python::internal
