// What a bundle's action rows mean (export/bundle.h): the layout of a dataset's actions, the
// label reports show, and the first plan's smoothing anchor (export/runtime_math.h).
#include <algorithm>
#include <cctype>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "export/bundle.h"
#include "export/runtime_math.h"

namespace d3p::export_ {
namespace {

bool NamesGripper(std::string name) {
  for (char& ch : name) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
  for (const char* w : {"gripper", "finger", "grab"})
    if (name.find(w) != std::string::npos) return true;
  return false;
}

// The writer's provenance options.action_names when they are Da strings, else empty.
std::vector<std::string> ProvenanceNames(const std::string& provenance_json, int da) {
  const nlohmann::json p = nlohmann::json::parse(provenance_json, nullptr, false);
  if (!p.is_object() || !p.contains("options") || !p["options"].is_object()) return {};
  const nlohmann::json& n = p["options"].value("action_names", nlohmann::json());
  if (!n.is_array() || static_cast<int>(n.size()) != da) return {};
  std::vector<std::string> names;
  for (const auto& v : n) {
    if (!v.is_string()) return {};
    names.push_back(v.get<std::string>());
  }
  return names;
}

}  // namespace

ActionLayout DescribeActions(const std::string& action_kind,
                             const std::vector<std::string>& joint_names,
                             const std::string& provenance_json, int action_dim) {
  ActionLayout a;
  a.kind = action_kind.empty() ? "joint_position" : action_kind;
  const bool joints = a.kind == "joint_position";
  if (joints && static_cast<int>(joint_names.size()) == action_dim)
    a.names = joint_names;
  else
    a.names = ProvenanceNames(provenance_json, action_dim);
  for (int d = 0; d < static_cast<int>(a.names.size()); ++d)
    if (NamesGripper(a.names[d])) a.gripper_dims.push_back(d);
  if (a.names.empty() && joints && action_dim > 0) a.gripper_dims = {action_dim - 1};
  return a;
}

std::string ActionKindLabel(const BundleInfo& info) {
  return info.action_recorded ? info.action_kind
                              : info.action_kind + " (not recorded in the bundle: assumed)";
}

namespace internal {

FirstPlanStart StartOfFirstPlan(const BundleInfo& info, const std::vector<float>& qpos,
                                const std::vector<float>& plan) {
  const int da = info.action_dim;
  FirstPlanStart s;
  if (info.action_kind == "joint_position" && info.qpos_dim == da)
    s.anchor = qpos;  // targets of the joints the proprio measures
  else
    s.anchor.assign(plan.begin(), plan.begin() + da);  // no proprio in action units
  s.skip = info.gripper_dims;
  return s;
}

}  // namespace internal
}  // namespace d3p::export_
