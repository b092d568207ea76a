// What the defaults chose (ingest/defaults.h): the action convention of --action default and
// the cameras kept at their source size, for the provenance, d3p info and the report.
#include "ingest/defaults.h"

#include <stdexcept>

namespace d3p::ingest::internal {

using nlohmann::json;

ActionSource ResolveAction(const IngestOptions& o,
                           const std::vector<std::unique_ptr<Source>>& sources,
                           const std::vector<std::string>& inputs) {
  if (o.mapping.action != ActionSource::kDefault) return o.mapping.action;
  int with = -1, without = -1;
  for (size_t i = 0; i < sources.size(); ++i) {
    const bool reads =
        !sources[i]->recorded_action().empty() && sources[i]->default_reads_recorded();
    (reads ? with : without) = static_cast<int>(i);
  }
  if (with >= 0 && without >= 0)
    throw std::invalid_argument(
        inputs[with] + ": records its own actions (" + sources[with]->recorded_action() + ") and " +
        inputs[without] +
        (sources[without]->recorded_action().empty() ? " does not"
                                                     : " keeps a_t = q_t by default") +
        ": the default --action would mix the two conventions; give --action command "
        "(recorded actions only) or --action observed (a_t = q_t for every input)");
  return with >= 0 ? ActionSource::kCommandTopic : ActionSource::kObservedState;
}

json ActionRecord(const IngestOptions& o, ActionSource used,
                  const std::vector<std::unique_ptr<Source>>& sources) {
  std::string recorded;
  for (const auto& s : sources)
    if (recorded.empty()) recorded = s->recorded_action();
  if (recorded.empty()) return nullptr;
  const bool dflt = o.mapping.action == ActionSource::kDefault;
  if (used == ActionSource::kCommandTopic)
    return {{"rows", "command"},
            {"recorded", recorded},
            {"recorded_used", true},
            {"note", std::string("the source's recorded actions, ") +
                         (dflt ? "the default for a source that records them"
                               : "as --action command asked")}};
  const bool next = used == ActionSource::kNextState;
  if (dflt && !next)  // a source whose default keeps the observed state (RLBench)
    return {{"rows", "observed_state"},
            {"recorded", recorded},
            {"recorded_used", false},
            {"note",
             "a_t = q_t, the D3P convention for this source (the default); its recorded "
             "actions (" +
                 recorded + ") are read with --action command"}};
  return {
      {"rows", next ? "next_state" : "observed_state"},
      {"recorded", recorded},
      {"recorded_used", false},
      {"note", std::string(next ? "a_t = q_t+1 (--action next)" : "a_t = q_t (--action observed)") +
                   "; the source's recorded actions (" + recorded + ") were not used"}};
}

void KeptSizes::Add(const dataset::Episode& episode) {
  if (size_ <= 0) return;
  for (const dataset::CameraFrames& c : episode.cameras)
    if (c.height != size_ || c.width != size_)
      kept_.insert(c.name + " " + std::to_string(c.height) + "x" + std::to_string(c.width));
}

std::string KeptSizes::Note() const {
  std::string cams;
  for (const std::string& k : kept_) cams += (cams.empty() ? "" : ", ") + k;
  const std::string n = std::to_string(size_);
  return cams + (kept_.size() == 1 ? " kept at its" : " kept at their") +
         " source size: no larger than --image-size " + n +
         ", never upscaled by default (give --image-size " + n + " to upscale)";
}

json KeptSizes::Record(const json& earlier) const {
  std::set<std::string> all = kept_;
  if (earlier.is_object() && earlier.contains("kept_source_size") &&
      earlier["kept_source_size"].is_array())
    for (const json& k : earlier["kept_source_size"])
      if (k.is_string()) all.insert(k.get<std::string>());
  return {{"kept_source_size", std::vector<std::string>(all.begin(), all.end())}, {"note", Note()}};
}

}  // namespace d3p::ingest::internal
