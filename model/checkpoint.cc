// Atomic run checkpoints (model/model.h) and parameter counts.
#include <filesystem>
#include <nlohmann/json.hpp>
#include <stdexcept>

#include "base/base.h"
#include "model/model.h"

namespace d3p::model {
namespace {

nlohmann::json StateJson(const RunState& s) {
  return {{"step", s.step},
          {"ema_updates", s.ema_updates},
          {"sample_cursor", s.sample_cursor},
          {"world_size", s.world_size},
          {"config_yaml", s.config_yaml},
          {"fingerprint", s.fingerprint},
          {"qpos_dim", s.qpos_dim},
          {"action_dim", s.action_dim},
          {"chunk", s.chunk},
          {"qpos_center", s.qpos_norm.center},
          {"qpos_range", s.qpos_norm.range},
          {"action_center", s.action_norm.center},
          {"action_range", s.action_norm.range}};
}

}  // namespace

void SaveCheckpoint(const std::string& path, Policy& model, Policy& ema,
                    torch::optim::Optimizer& optim, const RunState& state) {
  torch::serialize::OutputArchive root, m, e, o;
  model->save(m);
  ema->save(e);
  optim.save(o);
  root.write("model", m);
  root.write("ema", e);
  root.write("optim", o);
  root.write("state", c10::IValue(StateJson(state).dump()));
  base::ReplaceAtomic(path, [&](const std::string& partial) { root.save_to(partial); });
}

RunState ReadCheckpointState(const std::string& path) {
  if (!std::filesystem::exists(path)) throw std::runtime_error(path + ": no checkpoint");
  torch::serialize::InputArchive root;
  try {
    root.load_from(path);
  } catch (const std::exception& ex) {
    throw std::runtime_error(path + ": not a d3p checkpoint (" + std::string(ex.what()).substr(0, 200) + ")");
  }
  c10::IValue v;
  if (!root.try_read("state", v) || !v.isString())
    throw std::runtime_error(path + ": not a d3p checkpoint (no state)");
  auto j = nlohmann::json::parse(v.toStringRef());
  RunState s;
  s.step = j.at("step");
  s.ema_updates = j.at("ema_updates");
  s.sample_cursor = j.value("sample_cursor", int64_t(-1));
  s.world_size = j.value("world_size", 1);
  s.config_yaml = j.at("config_yaml");
  s.fingerprint = j.at("fingerprint");
  s.qpos_dim = j.at("qpos_dim");
  s.action_dim = j.at("action_dim");
  s.chunk = j.at("chunk");
  s.qpos_norm.center = j.at("qpos_center").get<std::vector<float>>();
  s.qpos_norm.range = j.at("qpos_range").get<std::vector<float>>();
  s.action_norm.center = j.at("action_center").get<std::vector<float>>();
  s.action_norm.range = j.at("action_range").get<std::vector<float>>();
  return s;
}

void LoadCheckpoint(const std::string& path, Policy& model, Policy& ema,
                    torch::optim::Optimizer* optim) {
  torch::serialize::InputArchive root, m, e, o;
  root.load_from(path, model->parameters().front().device());
  root.read("model", m);
  root.read("ema", e);
  model->load(m);
  ema->load(e);
  if (optim) {
    root.read("optim", o);
    optim->load(o);
  }
}

ParameterCount CountParameters(torch::nn::Module& p) {
  ParameterCount out;
  for (const auto& child : p.named_children()) {
    int64_t n = 0;
    for (const auto& t : child.value()->parameters()) {
      n += t.numel();
      if (t.requires_grad()) out.trainable += t.numel();
    }
    out.parts.emplace_back(child.key(), n);
    out.total += n;
  }
  return out;
}

}  // namespace d3p::model
