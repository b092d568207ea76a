// ingest's side of the foreign dataset formats (interop/foreign.h): each interop::ForeignFormat
// becomes a Format of the registry, its options taken from IngestOptions, its episodes, streams
// and issues given back in ingest's types. The readers themselves live in interop/.
#include <memory>
#include <stdexcept>

#include "ingest/source.h"
#include "interop/foreign.h"

namespace d3p::ingest::internal {
namespace {

// Throws std::invalid_argument when the mapping sets a recordings-only field (gripper,
// gripper_joints, action_topic, episode_topic) that `format` would silently ignore.
void RejectRecordingFields(const Mapping& m, const std::string& format) {
  auto bad = [&](const char* flag) {
    throw std::invalid_argument(std::string(flag) + " applies to recordings, not to " + format +
                                " input; sim formats pick qpos fields with --joints");
  };
  if (!m.gripper.empty()) bad("--gripper");
  if (!m.gripper_joints.empty()) bad("--gripper-joints");
  if (!m.action_topic.empty()) bad("--action-topic");
  if (!m.episode_topic.empty()) bad("--episode-topic");
}

interop::ForeignOptions ToForeign(const IngestOptions& o) {
  interop::ForeignOptions f;
  f.cameras = o.mapping.cameras;
  f.joints = o.mapping.joints;
  switch (o.mapping.action) {
    case ActionSource::kDefault:
      f.action = interop::ForeignAction::kDefault;
      break;
    case ActionSource::kObservedState:
      f.action = interop::ForeignAction::kObservedState;
      break;
    case ActionSource::kNextState:
      f.action = interop::ForeignAction::kNextState;
      break;
    case ActionSource::kCommandTopic:
      f.action = interop::ForeignAction::kCommand;
      break;
  }
  f.action_key = o.mapping.action_topic;
  f.rate_hz = o.rate_hz;
  f.image_size = o.image_size;
  f.upscale = o.upscale;
  f.depth = o.depth;
  return f;
}

class ForeignAdapter : public Source {
 public:
  explicit ForeignAdapter(std::unique_ptr<interop::ForeignSource> s) : s_(std::move(s)) {}

  std::vector<EpisodeRef> List() override {
    std::vector<EpisodeRef> refs;
    for (interop::ForeignEpisodeRef& r : s_->List())
      refs.push_back(
          {std::move(r.input), std::move(r.key), std::move(r.label), std::move(r.splits)});
    return refs;
  }

  dataset::Episode Read(const EpisodeRef& ref, EpisodeReport* report,
                        std::vector<Issue>* issues) override {
    std::vector<interop::ForeignStream> streams;
    std::vector<interop::ForeignIssue> found;
    struct Flush {  // issues reach the report even when the episode throws
      std::vector<interop::ForeignIssue>* from;
      std::vector<Issue>* to;
      ~Flush() {
        for (interop::ForeignIssue& i : *from)
          to->push_back({std::move(i.input), std::move(i.where), std::move(i.message)});
      }
    } flush{&found, issues};
    dataset::Episode e = s_->Read({ref.input, ref.key, ref.label, ref.splits}, &streams, &found);
    for (const interop::ForeignStream& s : streams) {
      StreamReport sr;
      sr.stream = s.stream;
      sr.messages = s.messages;
      sr.rate_hz = s.rate_hz;
      report->streams.push_back(sr);
    }
    return e;
  }

  double fps() const override { return s_->fps(); }
  std::vector<std::string> joint_names() const override { return s_->joint_names(); }
  std::string action_kind() const override { return s_->action_kind(); }
  std::string recorded_action() const override { return s_->recorded_action(); }
  bool default_reads_recorded() const override { return s_->default_reads_recorded(); }

 private:
  std::unique_ptr<interop::ForeignSource> s_;
};

}  // namespace

std::vector<Format> ForeignFormats() {
  std::vector<Format> out;
  for (const interop::ForeignFormat& f : interop::ForeignFormats())
    out.push_back({f.name, f.detect,
                   [f](const std::string& path, const IngestOptions& o) -> std::unique_ptr<Source> {
                     Mapping m = o.mapping;
                     if (f.action_key) m.action_topic.clear();  // names the action array there
                     RejectRecordingFields(m, f.name);
                     return std::make_unique<ForeignAdapter>(f.open(path, ToForeign(o)));
                   }});
  return out;
}

}  // namespace d3p::ingest::internal
