// d3p::base strict YAML: what d3p's own YAML files (train configs and presets, ingest map files,
// study files) share on top of yaml-cpp. yaml-cpp keeps both entries of a key given twice, and
// `node[key]` answers the first while iterating sees both (`steps: 2` then `steps: 100000000`
// would be read one way by a lookup and the other by a loop), so these files refuse it; unknown
// keys and wrongly typed values are refused too, each naming the file and the key. The messages
// are the callers' (each file kind words them its own way); the checks are here, once.
// Separate from base/base.h because it includes yaml-cpp (base.h is standard library only).
#pragma once

#include <yaml-cpp/yaml.h>

#include <optional>
#include <set>
#include <string>

namespace d3p::base {

// Parses `text`; a syntax error throws std::invalid_argument
// "ORIGIN: not valid YAML: MESSAGE (line N)".
YAML::Node LoadYaml(const std::string& text, const std::string& origin);

// A key of a mapping: its path from the root ("a.b", "a[2].b"; a non-scalar key in flow text)
// and its 1-based line in the text (0 where yaml-cpp does not know it).
struct YamlKey {
  std::string path;
  int line = 0;
};

// The first key given twice in any mapping at or below `n` (mappings inside sequences
// included), at its second occurrence; nullopt when every mapping's keys are unique.
std::optional<YamlKey> FindDuplicateKey(const YAML::Node& n);

// The first key of mapping `map` that is not in `known` (its text); nullopt when all are known
// or `map` is not a mapping.
std::optional<std::string> FindUnknownKey(const YAML::Node& map,
                                          const std::set<std::string>& known);

// One line of text for a node in an error message: a scalar as written, anything else in flow
// style ("[1, 2]", "{a: 1}").
std::string YamlText(const YAML::Node& n);

// `n` as T when it is a scalar that converts to T; nullopt otherwise (a list where a number is
// expected, "near" where an integer is).
template <typename T>
std::optional<T> YamlScalar(const YAML::Node& n) {
  if (!n.IsScalar()) return std::nullopt;
  try {
    return n.as<T>();
  } catch (const YAML::Exception&) {
    return std::nullopt;
  }
}

}  // namespace d3p::base
