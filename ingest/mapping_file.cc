// The map file of `d3p ingest --map` and `d3p record --map` (schemas/ingest_map.md): a strict
// YAML mapping (known keys, each once) read into IngestOptions; command-line flags win.
#include <optional>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

#include "base/base.h"
#include "base/yaml.h"
#include "ingest/ingest.h"

namespace d3p::ingest {
void ApplyMapFile(const std::string& path, const std::function<bool(const char*)>& given,
                  IngestOptions* in, std::string* action, std::string* stamps) {
  const YAML::Node m = base::LoadYaml(base::ReadFile(path), path);
  if (!m.IsMap()) throw std::invalid_argument(path + ": the map file must be a YAML mapping");
  if (const std::optional<base::YamlKey> twice = base::FindDuplicateKey(m))
    throw std::invalid_argument(
        path + ": key '" + twice->path + "' is given twice" +
        (twice->line > 0 ? " (again on line " + std::to_string(twice->line) + ")" : ""));
  static const std::set<std::string> kKeys = {
      "cameras",      "joints", "joint_names", "gripper_joints", "gripper",    "action",
      "action_topic", "rate",   "tolerance",   "stamps",         "image_size", "crop"};
  if (const std::optional<std::string> k = base::FindUnknownKey(m, kKeys))
    throw std::invalid_argument(path + ": unknown key '" + *k + "'");
  try {
    Mapping& mp = in->mapping;
    if (m["cameras"] && !given("--camera")) {
      if (!m["cameras"].IsMap())
        throw std::invalid_argument("'cameras' must map camera names to topics");
      for (const auto& kv : m["cameras"])
        mp.cameras.emplace_back(kv.first.as<std::string>(), kv.second.as<std::string>());
    }
    if (m["joints"] && !given("--joints")) mp.joints = m["joints"].as<std::string>();
    if (m["joint_names"] && !given("--joint-names"))
      mp.joint_names = m["joint_names"].as<std::vector<std::string>>();
    if (m["gripper_joints"] && !given("--gripper-joints"))
      mp.gripper_joints = m["gripper_joints"].as<std::vector<std::string>>();
    if (m["gripper"] && !given("--gripper")) mp.gripper = m["gripper"].as<std::string>();
    if (m["action"] && !given("--action")) *action = m["action"].as<std::string>();
    if (m["action_topic"] && !given("--action-topic"))
      mp.action_topic = m["action_topic"].as<std::string>();
    if (m["rate"] && !given("--rate")) in->rate_hz = m["rate"].as<double>();
    if (m["tolerance"] && !given("--tolerance")) in->tolerance_s = m["tolerance"].as<double>();
    if (m["stamps"] && !given("--stamps")) *stamps = m["stamps"].as<std::string>();
    if (m["image_size"] && !given("--image-size")) {
      in->image_size = m["image_size"].as<int>();
      in->upscale = true;  // asked for by name, as --image-size N
    }
    if (m["crop"] && !given("--crop")) {
      std::string c = m["crop"].as<std::string>();
      if (c != "center" && c != "none")
        throw std::invalid_argument("'crop' must be center or none, not '" + c + "'");
      in->center_crop = c == "center";
    }
  } catch (const YAML::Exception& e) {
    throw std::invalid_argument(path + ": " + e.what());
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(path + ": " + e.what());
  }
  if (*action != "default" && *action != "observed" && *action != "next" && *action != "command")
    throw std::invalid_argument(path + ": 'action' must be default, observed, next or command");
  if (*stamps != "header" && *stamps != "log")
    throw std::invalid_argument(path + ": 'stamps' must be header or log");
}

}  // namespace d3p::ingest
