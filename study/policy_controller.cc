// The exported policy as a sim::Controller (`d3p sim eval`, the study's cells).
#include <cmath>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>

#include "study/study.h"

namespace d3p::study {

PolicyController::PolicyController(const std::string& bundle, const export_::PolicyOptions& options,
                                   const sim::TaskSpec& task)
    : policy_(bundle, options), cameras_(task.cameras) {
  const export_::BundleInfo& b = policy_.info();
  if (b.qpos_dim != task.qpos_dim || b.action_dim != task.action_dim)
    throw std::invalid_argument(bundle + ": qpos/action dims " + std::to_string(b.qpos_dim) + "/" +
                                std::to_string(b.action_dim) + " differ from task " + task.name +
                                "'s " + std::to_string(task.qpos_dim) + "/" +
                                std::to_string(task.action_dim));
  if (b.action_recorded && b.action_kind != task.action_kind)
    throw std::invalid_argument(bundle + ": actions are " + b.action_kind + ", task " + task.name +
                                " takes " + task.action_kind);
}

void PolicyController::Reset() { policy_.Reset(); }

std::vector<std::vector<float>> PolicyController::Plan(const sim::Observation& obs) {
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
      chunks.push_back(
          std::vector<float>(r.chunks.begin() + b * rows, r.chunks.begin() + (b + 1) * rows));
    last_ =
        nlohmann::json{
            {"sampled", r.sampled}, {"losses", r.losses},         {"chunks", chunks},
            {"plan", r.actions},    {"unsmoothed", r.unsmoothed}, {"branch", r.branch},
            {"age", r.age},         {"index", r.index},           {"ms", r.timings.total_ms}}
            .dump();
  }
  std::vector<std::vector<float>> rows;
  for (int i = 0; i < r.horizon; ++i)
    rows.emplace_back(r.actions.begin() + size_t(i) * r.action_dim,
                      r.actions.begin() + size_t(i + 1) * r.action_dim);
  return rows;
}

}  // namespace d3p::study
