// Strict YAML checks shared by d3p's YAML files (base/yaml.h).
#include "base/yaml.h"

#include <stdexcept>

namespace d3p::base {
namespace {

std::optional<YamlKey> FindDuplicateKeyAt(const YAML::Node& n, const std::string& path) {
  if (n.IsSequence()) {
    for (size_t i = 0; i < n.size(); ++i)
      if (auto d = FindDuplicateKeyAt(n[i], path + "[" + std::to_string(i) + "]")) return d;
    return std::nullopt;
  }
  if (!n.IsMap()) return std::nullopt;
  std::set<std::string> seen;
  for (const auto& kv : n) {
    const std::string k = kv.first.IsScalar() ? kv.first.Scalar() : YamlText(kv.first);
    const std::string at = path.empty() ? k : path + "." + k;
    if (!seen.insert(k).second) return YamlKey{at, kv.first.Mark().line + 1};
    if (auto d = FindDuplicateKeyAt(kv.second, at)) return d;
  }
  return std::nullopt;
}

}  // namespace

YAML::Node LoadYaml(const std::string& text, const std::string& origin) {
  try {
    return YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw std::invalid_argument(origin + ": not valid YAML: " + e.msg + " (line " +
                                std::to_string(e.mark.line + 1) + ")");
  }
}

std::optional<YamlKey> FindDuplicateKey(const YAML::Node& n) { return FindDuplicateKeyAt(n, ""); }

std::optional<std::string> FindUnknownKey(const YAML::Node& map,
                                          const std::set<std::string>& known) {
  if (!map.IsMap()) return std::nullopt;
  for (const auto& kv : map) {
    const std::string k = kv.first.IsScalar() ? kv.first.Scalar() : YamlText(kv.first);
    if (!known.count(k)) return k;
  }
  return std::nullopt;
}

std::string YamlText(const YAML::Node& n) {
  if (n.IsScalar()) return n.Scalar();
  YAML::Emitter e;
  e << YAML::Flow << n;
  return e.c_str();
}

}  // namespace d3p::base
