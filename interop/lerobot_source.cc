// LeRobot datasets (v3.0 and v2.1 folders), read through d3p::interop (interop/interop.h):
// one d3p episode per LeRobot episode, in episode_index order, at the dataset's fps.
//
// qpos: the `observation.state` feature (--joints KEY names another). Actions: the `action`
// feature (--action-topic KEY names another) by default and with `command`; observed / next
// state when asked. Cameras:
// --camera NAME=KEY (KEY a feature key, or the suffix after observation.images.); default every
// observation.images.* video feature named by its suffix. Tasks go into each episode's source
// string (" [task: ...]"), `next.success` into the episode's success, and info.json splits that
// do not cover every episode into the dataset's splits.
#include <sys/stat.h>

#include <atomic>
#include <memory>
#include <stdexcept>

#include "interop/foreign_common.h"
#include "interop/interop.h"

namespace d3p::interop::internal {
namespace {

bool Exists(const std::string& p, bool dir) {
  struct stat st;
  return ::stat(p.c_str(), &st) == 0 && (dir ? S_ISDIR(st.st_mode) : S_ISREG(st.st_mode));
}

// A folder with meta/info.json, or with the rest of a LeRobot layout (meta/episodes.jsonl or
// meta/episodes/ next to data/), so that a dataset missing its info.json gets a clear error.
bool Detect(const std::string& path) {
  if (!Exists(path, true)) return false;
  if (Exists(path + "/meta/info.json", false)) return true;
  return Exists(path + "/data", true) &&
         (Exists(path + "/meta/episodes.jsonl", false) || Exists(path + "/meta/episodes", true));
}

class LeRobotSource : public ForeignSource {
 public:
  LeRobotSource(const std::string& path, const ForeignOptions& o) : path_(path), options_(o) {
    while (path_.size() > 1 && path_.back() == '/') path_.pop_back();
    interop::LeRobotReadOptions ro;
    if (!o.joints.empty()) {
      if (o.joints.find(',') != std::string::npos)
        throw std::invalid_argument(
            path + ": --joints names one state feature for LeRobot, not a list ('" + o.joints +
            "')");
      ro.state_key = o.joints;
    }
    if (!o.action_key.empty()) ro.action_key = o.action_key;
    action_key_ = ro.action_key;
    for (const auto& [name, key] : o.cameras) ro.cameras.emplace_back(name, key);
    if (!ro.cameras.empty()) {
      // KEY may be the suffix after observation.images.
      interop::LeRobotReadOptions probe = ro;
      probe.cameras.clear();
      interop::LeRobotReader all(path, probe);
      for (auto& cam : ro.cameras) {
        bool full = false, suffix = false;
        for (const interop::LeRobotFeature& f : all.info().features) {
          full |= f.key == cam.second;
          suffix |= f.key == "observation.images." + cam.second;
        }
        if (!full && suffix) cam.second = "observation.images." + cam.second;
      }
    }
    reader_ = std::make_unique<interop::LeRobotReader>(path, ro);
    options_.action = ResolveAction(o.action, recorded_action());  // the reader requires it
  }

  std::vector<ForeignEpisodeRef> List() override {
    const interop::LeRobotInfo& info = reader_->info();
    std::vector<ForeignEpisodeRef> refs;
    for (size_t i = 0; i < info.episodes.size(); ++i)
      refs.push_back({path_,
                      std::to_string(i),
                      path_ + "#episode_" + std::to_string(info.episodes[i].index),
                      {}});
    for (const auto& [name, ids] : info.splits) {
      if (ids.size() == info.episodes.size()) continue;  // "train": "0:E" says nothing
      for (int64_t id : ids) refs[id].splits.push_back(name);
    }
    return refs;
  }

  dataset::Episode Read(const ForeignEpisodeRef& ref, std::vector<ForeignStream>* streams,
                        std::vector<ForeignIssue>* issues) override {
    dataset::Episode e = reader_->ReadEpisode(std::stoul(ref.key));
    std::vector<float> command = std::move(e.action);
    const int command_dim = e.action_dim;
    e.action.clear();
    e.action_dim = 0;
    FillActions(options_.action, command, command_dim, &e, ref.label + ": " + action_key_);
    for (dataset::CameraFrames& cam : e.cameras) {
      const int size = OutputSide(options_, cam.height, cam.width);
      if (size == 0 || (size == cam.height && size == cam.width)) continue;
      if (size > cam.height || size > cam.width)
        NoteUpscale(path_, cam.name, cam.height, cam.width, size, &noted_upscale_, issues);
      dataset::CameraFrames out;
      out.name = cam.name;
      const size_t frame = static_cast<size_t>(cam.height) * cam.width * 3;
      for (int64_t t = 0; t < e.num_frames; ++t)
        AppendFrame(cam.pixels.data() + frame * t, cam.height, cam.width, options_, &out,
                    ref.label + ": " + cam.name + ": frame " + std::to_string(t));
      cam = std::move(out);
    }
    streams->push_back({"data", e.num_frames, reader_->info().fps});
    return e;
  }

  double fps() const override { return reader_->info().fps; }
  std::vector<std::string> joint_names() const override { return reader_->info().state_names; }
  std::string action_kind() const override { return "lerobot:" + action_key_; }
  std::string recorded_action() const override { return "lerobot:" + action_key_; }

 private:
  std::string path_;
  ForeignOptions options_;
  std::string action_key_;
  std::unique_ptr<interop::LeRobotReader> reader_;
  std::atomic<bool> noted_upscale_{false};
};

}  // namespace

ForeignFormat LeRobotFormat() {
  return {"lerobot", /*action_key=*/true, Detect,
          [](const std::string& path, const ForeignOptions& o) -> std::unique_ptr<ForeignSource> {
            return std::make_unique<LeRobotSource>(path, o);
          }};
}

}  // namespace d3p::interop::internal
