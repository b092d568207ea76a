// Internal: what ingest's defaults choose once the inputs are open, and how the provenance and
// the report say so. The action: --action default reads an input's own recorded actions
// (Source::recorded_action) and takes the observed state where there are none (recordings);
// the image size: a camera no larger than --image-size keeps its size unless the size was
// given explicitly (IngestOptions::upscale).
#pragma once

#include <memory>
#include <nlohmann/json.hpp>
#include <set>
#include <string>
#include <vector>

#include "ingest/ingest.h"
#include "ingest/source.h"

namespace d3p::ingest::internal {

// The action the rows follow: o.mapping.action, with kDefault resolved to kCommandTopic when
// every source records actions and to kObservedState when none does. Throws
// std::invalid_argument naming one input of each kind when both are given under kDefault.
ActionSource ResolveAction(const IngestOptions& o,
                           const std::vector<std::unique_ptr<Source>>& sources,
                           const std::vector<std::string>& inputs);

// The provenance's "action" record: {"rows": observed_state | next_state | command,
// "recorded": the inputs' own actions, "recorded_used": bool, "note": one sentence for people
// (what d3p info prints)}; null when no source records actions (recordings), so their
// provenance is what it was.
nlohmann::json ActionRecord(const IngestOptions& o, ActionSource used,
                            const std::vector<std::unique_ptr<Source>>& sources);

// Collects the cameras a run kept at their source size (image_size > 0, !upscale, a camera
// written at another size than image_size x image_size).
class KeptSizes {
 public:
  explicit KeptSizes(const IngestOptions& o) : size_(o.upscale ? 0 : o.image_size) {}
  void Add(const dataset::Episode& episode);  // its cameras' height and width
  bool empty() const { return kept_.empty(); }
  // "front 64x64 kept at its source size: smaller than --image-size 128, never upscaled by
  // default (give --image-size 128 to upscale)", one line.
  std::string Note() const;
  // The provenance's "images" record: {"kept_source_size": ["front 64x64", ...], "note"},
  // merged with an earlier one (`earlier`, null or the file's).
  nlohmann::json Record(const nlohmann::json& earlier) const;

 private:
  int size_;
  std::set<std::string> kept_;
};

}  // namespace d3p::ingest::internal
