// The exported policy as a sim::Controller: sim observations become export::Policy queries (one
// every h steps); with tracing on, each query's chunks, losses and aggregation choices are kept
// as JSON for sim::EvalOptions::trace_dir. Used by `d3p sim eval` and `d3p study`.
#pragma once
#include <cmath>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "export/export.h"
#include "sim/sim.h"

namespace d3p::tools {

class PolicyController : public sim::Controller {
 public:
  PolicyController(const std::string& bundle, const export_::PolicyOptions& options,
                   std::vector<std::string> cameras)
      : policy_(bundle, options), cameras_(std::move(cameras)) {}
  void Reset() override { policy_.Reset(); }
  const export_::BundleInfo& info() const { return policy_.info(); }
  void set_trace(bool on) { trace_ = on; }
  // Queries so far and their mean wall time (ms), over every episode.
  long long queries() const { return queries_; }
  double mean_query_ms() const { return queries_ ? query_ms_ / queries_ : 0.0; }
  std::string TraceJson() const override { return last_; }
  std::vector<std::vector<float>> Plan(const sim::Observation& obs) override {
    export_::Observation in;
    for (size_t c = 0; c < cameras_.size() && c < obs.images.size(); ++c) {
      const int side = static_cast<int>(std::lround(std::sqrt(obs.images[c].size() / 3.0)));
      in.cameras.push_back({cameras_[c], side, side, obs.images[c]});
    }
    in.qpos = obs.qpos;
    export_::ActResult r = policy_.Act(in);
    ++queries_;
    query_ms_ += r.timings.total_ms;
    if (trace_) {
      const size_t rows = size_t(r.chunk) * r.action_dim;
      nlohmann::json chunks = nlohmann::json::array();
      for (size_t b = 0; b < r.losses.size(); ++b)
        chunks.push_back(std::vector<float>(r.chunks.begin() + b * rows,
                                            r.chunks.begin() + (b + 1) * rows));
      last_ = nlohmann::json{{"sampled", r.sampled},      {"losses", r.losses},
                             {"chunks", chunks},          {"plan", r.actions},
                             {"unsmoothed", r.unsmoothed}, {"branch", r.branch},
                             {"age", r.age},              {"index", r.index},
                             {"ms", r.timings.total_ms}}
                  .dump();
    }
    std::vector<std::vector<float>> rows;
    for (int i = 0; i < r.horizon; ++i)
      rows.emplace_back(r.actions.begin() + size_t(i) * r.action_dim,
                        r.actions.begin() + size_t(i + 1) * r.action_dim);
    return rows;
  }

 private:
  export_::Policy policy_;
  std::vector<std::string> cameras_;
  bool trace_ = false;
  long long queries_ = 0;
  double query_ms_ = 0;
  std::string last_;
};


}  // namespace d3p::tools
